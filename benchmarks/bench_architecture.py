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
import time
from pathlib import Path

import numpy as np

from _base import HERE, add_base_option, base_tree, machine, run_in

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
    if what == "table1":
        t0 = time.perf_counter()
        run_in(tree, ["-m", "velscale", "table1"])
        return time.perf_counter() - t0
    return float(run_in(tree, ["-c", CHILD, what]).split()[-1])


def _stats(x: list[float]) -> str:
    a = np.array(x)
    cols = (a.min(), np.median(a), a.mean(), a.std(), np.percentile(a, 99), a.max())
    return " | ".join(f"{v:.3f}" for v in cols)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_base_option(ap)
    ap.add_argument("--quick", action="store_true", help="one round (CI smoke)")
    ap.add_argument("--rounds", type=int, default=None)
    args = ap.parse_args()
    rounds = args.rounds or (1 if args.quick else 7)
    trees = {"base": base_tree(ap, args), "new": HERE}
    whats = ("simulate", "step") if args.quick else ("simulate", "step", "step_scaler", "table1")
    per_call = "µs per call"
    units = {"simulate": "ms per 50-s run", "step": per_call, "step_scaler": per_call}
    units["table1"] = "s wall"
    print(f"# issue 7 side by side — {machine()}; base = {trees['base']}, {rounds} rounds")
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
