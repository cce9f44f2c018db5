"""Issue 7 side by side: this checkout against a base commit, for the refactor's speed targets.

Run: ``.venv/bin/python benchmarks/bench_architecture.py --base /tmp/base-cascade [--quick]``
(``git worktree add /tmp/base-cascade 4b737ff`` makes the base checkout).

Two versions of the package cannot live in one process, so each figure is measured by a short child
process per checkout (``PYTHONPATH=<checkout>/src``, the same interpreter), the two checkouts taken in
turn for several rounds (these machines are shared and noisy); every child warms the JIT first. Per
contender it prints the median, mean, std, p99 and worst case over the rounds and the ratio new/base:

- ``simulate()`` of the paper run (`paper_simulation("I")`, 50 s, 5001 samples), best of 5 per child;
- ``CascadeController.step`` on the SIM vehicle after the dormant phase (µs per call, best of 5
  blocks of 2000 calls);
- ``CascadeController.step(..., scaler=f)`` with f the public `scale_method_two` (the hooked path of
  Table 3's QP variant; since issue 7 it runs the composition of the public blocks);
- ``velscale table1`` as a whole process (wall s; includes imports and the Numba cache load).

Targets (issue 7): simulate within 5 %, CascadeController.step within 10 % of the base.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]

CHILD = r"""
import sys, time, numpy as np
what = sys.argv[1]
if what == "simulate":
    from velscale.sim import paper_simulation, simulate
    sc = paper_simulation("I")
    simulate(sc)
    best = min((lambda t0: (simulate(sc), time.perf_counter() - t0)[1])(time.perf_counter())
               for _ in range(5))
    print(best * 1e3)
elif what in ("step", "step_scaler"):
    from velscale.control import CascadeController
    from velscale.scaling import ScalingLimits, scale_method_two
    from velscale.vehicle import SIM
    lim = ScalingLimits(nu_max=1.0, a_max=1.0)
    kw = {"scaler": lambda c, prev, dt: scale_method_two(c, prev, lim, dt)} if what != "step" else {}
    ctrl = CascadeController(SIM, T_start=0.0, method="II")
    eta = np.array([-1.0, -1.0, -0.5, 0.0, 0.0, 0.3]); ctrl.reset(0.0, eta)
    p, dp, ddp = np.ones(3), np.zeros(3), np.zeros(3)
    t = 0.0
    for _ in range(2000):
        t += 0.01; ctrl.step(t, eta, p, dp, ddp, **kw)
    best = 1e9
    for _ in range(5):
        n = 2000; t0 = time.perf_counter()
        for _ in range(n):
            t += 0.01; ctrl.step(t, eta, p, dp, ddp, **kw)
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    print(best)
"""


def _child(tree: Path, what: str) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    if what == "table1":
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "velscale", "table1"], env=env, check=True,
                       capture_output=True, cwd=tree)  # fmt: skip
        return time.perf_counter() - t0
    out = subprocess.run([sys.executable, "-c", CHILD, what], env=env, check=True,
                         capture_output=True, text=True, cwd=tree)  # fmt: skip
    return float(out.stdout.split()[-1])


def _stats(x: list[float]) -> str:
    a = np.array(x)
    return (f"{a.min():.3f} | {np.median(a):.3f} | {a.mean():.3f} | {a.std():.3f} | "
            f"{np.percentile(a, 99):.3f} | {a.max():.3f}")  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--base",
        type=Path,
        default=None,
        help="checkout of the base commit (default with --quick: this checkout, a smoke run)",
    )
    ap.add_argument("--quick", action="store_true", help="one round (CI smoke)")
    ap.add_argument("--rounds", type=int, default=None)
    args = ap.parse_args()
    if args.base is None:
        if not args.quick:
            ap.error("--base is required (a checkout of the base commit)")
        args.base = HERE
    rounds = args.rounds or (1 if args.quick else 7)
    trees = {"base": args.base.resolve(), "new": HERE}
    whats = ("simulate", "step") if args.quick else ("simulate", "step", "step_scaler", "table1")
    units = {"simulate": "ms per 50-s run", "step": "µs per call", "step_scaler": "µs per call",
             "table1": "s wall"}  # fmt: skip
    print(f"# issue 7 side by side — {platform.machine()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}; base = {trees['base']}, {rounds} rounds")  # fmt: skip
    for tree in trees.values():  # fill both Numba caches before timing
        _child(tree, "simulate")
    res: dict[tuple[str, str], list[float]] = {}
    for _ in range(rounds):
        for what in whats:
            for name, tree in trees.items():
                res.setdefault((what, name), []).append(_child(tree, what))
    print("\n| figure | checkout | best | median | mean | std | p99 | worst |")
    print("|---|---|---|---|---|---|---|---|")
    for what in whats:
        for name in trees:
            print(f"| {what} ({units[what]}) | {name} | {_stats(res[(what, name)])} |")
    print("\n| figure | new / base (medians) | new / base (best) | target (on the medians) |")
    print("|---|---|---|---|")
    targets = {"simulate": 1.05, "step": 1.10, "step_scaler": None, "table1": None}
    for what in whats:
        r = float(np.median(res[(what, "new")]) / np.median(res[(what, "base")]))
        rb = float(np.min(res[(what, "new")]) / np.min(res[(what, "base")]))
        tgt = targets[what]
        verdict = "—" if tgt is None else (f"≤ {tgt:.2f}: " + ("met" if r <= tgt else "MISSED"))
        print(f"| {what} | {r:.3f} | {rb:.3f} | {verdict} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
