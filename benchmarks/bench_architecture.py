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
elif what == "step":
    from velscale.control import CascadeController
    from velscale.vehicle import SIM
    ctrl = CascadeController(SIM, T_start=0.0)
    eta = np.array([-1.0, -1.0, -0.5, 0.0, 0.0, 0.3]); ctrl.reset(0.0, eta)
    p, dp, ddp = np.ones(3), np.zeros(3), np.zeros(3)
    t = 0.0
    for _ in range(2000):
        t += 0.01; ctrl.step(t, eta, p, dp, ddp)
    best = 1e9
    for _ in range(5):
        n = 2000; t0 = time.perf_counter()
        for _ in range(n):
            t += 0.01; ctrl.step(t, eta, p, dp, ddp)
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
    return (f"{np.median(a):.3f} | {a.mean():.3f} | {a.std():.3f} | {np.percentile(a, 99):.3f} | "
            f"{a.max():.3f}")  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, required=True, help="checkout of the base commit")
    ap.add_argument("--quick", action="store_true", help="one round (CI smoke)")
    ap.add_argument("--rounds", type=int, default=None)
    args = ap.parse_args()
    rounds = args.rounds or (1 if args.quick else 7)
    trees = {"base": args.base.resolve(), "new": HERE}
    whats = ("simulate", "step") if args.quick else ("simulate", "step", "table1")
    units = {"simulate": "ms per 50-s run", "step": "µs per call", "table1": "s wall"}
    print(f"# issue 7 side by side — {platform.machine()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}; base = {trees['base']}, {rounds} rounds")  # fmt: skip
    for tree in trees.values():  # fill both Numba caches before timing
        _child(tree, "simulate")
    res: dict[tuple[str, str], list[float]] = {}
    for _ in range(rounds):
        for what in whats:
            for name, tree in trees.items():
                res.setdefault((what, name), []).append(_child(tree, what))
    print("\n| figure | checkout | median | mean | std | p99 | worst |")
    print("|---|---|---|---|---|---|---|")
    for what in whats:
        for name in trees:
            print(f"| {what} ({units[what]}) | {name} | {_stats(res[(what, name)])} |")
    print("\n| figure | new / base (medians) | target |")
    print("|---|---|---|")
    targets = {"simulate": 1.05, "step": 1.10, "table1": None}
    for what in whats:
        r = float(np.median(res[(what, "new")]) / np.median(res[(what, "base")]))
        tgt = targets[what]
        verdict = "—" if tgt is None else (f"≤ {tgt:.2f}: " + ("met" if r <= tgt else "MISSED"))
        print(f"| {what} | {r:.3f} | {verdict} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
