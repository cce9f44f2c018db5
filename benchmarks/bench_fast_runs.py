"""Issue 10 item 2 ("fast runs") side by side: this checkout against a base commit.

Run: ``.venv/bin/python benchmarks/bench_fast_runs.py --base /tmp/base-perf [--rounds R] [--quick]
[--cpu] [--repeats N] [--only simulate,row,task]``
(``git worktree add /tmp/base-perf <commit>`` makes the base checkout).

Two versions of the package cannot live in one process, so every figure is measured by a short child
process per checkout (``PYTHONPATH=<checkout>/src``, the same interpreter), the two checkouts taken in
turn for several rounds (the machine is shared: the ratios of figures taken side by side are what
counts). Per checkout it prints the best and the median over the rounds, and the ratio new/base:

- ``simulate()`` of the paper run (`paper_simulation("I")`, 50 s, 5001 samples), ms, best of 5 per child
  (``--repeats``);
- the plant alone: `plant_step_rk4` over the 5000 control periods with the run's logged τ, µs per RK4
  substep (5 per period), best of 5;
- the controller alone: the cascade sample on the run's logged measurements as the loops call it
  (``cascade_step_inline``, inlined; `cascade_step` before it existed), µs per control sample;
- one sweep row: ``run_batch([scenario], windows=((5, 50), (25, 50)))`` (simulation and metrics), ms;
- a task: ``run_batch`` of 21 paper runs (7 each of I, II, saturation), ms per run (best of 3; from
  the sweep2 branch on one compiled call for them all, the metrics in the loop);
- the cold JIT: ``velscale table1`` as a process with an empty ``NUMBA_CACHE_DIR`` (compiles every
  kernel it uses), minus the same command with the cache filled, s (one per round).

On a loaded machine ``--cpu`` times with the process's CPU clock (`time.process_time`; the loops
run on the calling thread), which leaves out the time a child waits for a core: its best-of figures
are stable where the wall clock's are not. Target (issue 10): one 50-s paper run ≤ 15 ms. ``--quick`` without ``--base`` (the CI smoke, a few
seconds) times this checkout alone (the run and the controller sample). Timings only; nothing here
gates CI.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]

CHILD = r"""
import sys, time
import numba, numpy as np
what = sys.argv[1]
clock = time.process_time if sys.argv[2] == "cpu" else time.perf_counter
REPEATS = int(sys.argv[3])
from velscale.sim import paper_simulation, simulate

def best(fn, n=None):
    n = REPEATS if n is None else n
    b = 1e9
    for _ in range(n):
        t0 = clock(); fn(); b = min(b, clock() - t0)
    return b

sc = paper_simulation("I")
res = simulate(sc)
if what == "simulate":
    print(best(lambda: simulate(sc)) * 1e3)
elif what == "row":
    from velscale.sweep.run import run_batch
    w = ((5.0, 50.0), (25.0, 50.0))
    run_batch([sc], windows=w)
    print(best(lambda: run_batch([sc], windows=w)) * 1e3)
elif what == "task":
    from velscale.sweep.run import run_batch
    w = ((5.0, 50.0), (25.0, 50.0))
    scs = [paper_simulation(m) for m in ("I", "II", "saturation") for _ in range(7)]
    run_batch(scs[:3], windows=w)
    print(best(lambda: run_batch(scs, windows=w), max(3, REPEATS // 5)) * 1e3 / len(scs))
elif what in ("plant", "controller"):
    from velscale.control import _kernels as CK
    from velscale.control._records import Reference
    cascade_step = getattr(CK, "cascade_step_inline", CK.cascade_step)  # as the loops call it
    from velscale.sim import controller_for
    from velscale.sim.simulate import loop_inputs
    from velscale.vehicle._kernels import plant_step_rk4
    inp, _, _ = loop_inputs(sc)
    if what == "plant":
        @numba.njit
        def loop(inp, plant, eta, nu, tau_log):
            t = inp.t
            for k in range(t.shape[0] - 1):
                plant_step_rk4(eta, nu, tau_log[k], inp.tau_dist[k], t[k + 1] - t[k], inp.n_sub,
                               plant)
        def one():
            loop(inp, sc.vehicle.kernel_record(), np.array(sc.eta0, float), np.array(sc.nu0, float),
                 res.tau)
        one()
        print(best(one) * 1e6 / ((inp.t.size - 1) * inp.n_sub))
    else:
        @numba.njit
        def loop(inp, ctrl, eta_meas):
            acc = 0.0
            for k in range(inp.t.shape[0]):
                r = cascade_step(inp.t[k], eta_meas[k],
                                 Reference(inp.p_d[k], inp.dp_d[k], inp.ddp_d[k]), ctrl)
                acc += r.s_v
            return acc
        recs = []
        def one():
            loop(inp, recs.pop(), res.eta_meas)
        for _ in range(REPEATS + 1):  # a fresh controller per timed call
            recs.append(controller_for(sc).kernel_record())
        one()
        print(best(one) * 1e6 / inp.t.size)
"""


CLOCK = "wall"  #: the child's clock: "wall" (perf_counter) or "cpu" (process_time, `--cpu`)
REPEATS = 5  #: timed calls per child, the best is kept (`--repeats`)


def _child(tree: Path, what: str, cache_dir: str | None = None) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    if what == "table1":
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "velscale", "table1"], env=env, check=True,
                       capture_output=True, cwd=tree)  # fmt: skip
        return time.perf_counter() - t0
    out = subprocess.run([sys.executable, "-c", CHILD, what, CLOCK, str(REPEATS)], env=env, check=True,
                         capture_output=True, text=True, cwd=tree)  # fmt: skip
    return float(out.stdout.split()[-1])


def _cold(tree: Path) -> float:
    """Seconds of compilation of ``velscale table1``: empty cache minus filled cache."""
    with tempfile.TemporaryDirectory(prefix="velscale-cold-") as d:
        cold = _child(tree, "table1", d)
        warm = _child(tree, "table1", d)
    return cold - warm


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, default=None,
                    help="checkout of the base commit (default with --quick: this checkout)")  # fmt: skip
    ap.add_argument("--quick", action="store_true", help="one round, no cold JIT (CI smoke)")
    ap.add_argument("--rounds", type=int, default=None)
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-JIT figure")
    ap.add_argument("--cpu", action="store_true",
                    help="time with the process's CPU clock (process_time), not the wall clock: on "
                         "a shared machine the time the process waits for a core is left out")  # fmt: skip
    ap.add_argument("--repeats", type=int, default=5, help="timed calls per child (best kept)")
    ap.add_argument("--only", default="", help="comma-separated figures (simulate,plant,...)")
    args = ap.parse_args()
    global CLOCK, REPEATS
    CLOCK, REPEATS = ("cpu" if args.cpu else "wall"), max(1, args.repeats)
    if args.base is None:
        if not args.quick:
            ap.error("--base is required (a checkout of the base commit)")
        args.base = HERE
    rounds = args.rounds or (1 if args.quick else 5)
    trees = {"base": args.base.resolve(), "new": HERE}
    whats = ["simulate", "plant", "controller", "row", "task"]
    if args.quick and trees["base"] == HERE:  # a smoke run of this checkout alone
        whats = ["simulate", "controller"]
    if not (args.quick or args.no_cold):
        whats.append("cold")
    if args.only:
        whats = [w for w in whats if w in args.only.split(",")]
    units = {"simulate": "ms per 50-s run", "plant": "µs per RK4 substep",
             "controller": "µs per control sample", "row": "ms per sweep row (run + metrics)",
             "task": "ms per run in a task of 21 rows",
             "cold": "s of JIT compile in `velscale table1`"}  # fmt: skip
    print(f"# fast runs side by side — {platform.machine()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}; base = {trees['base']}, {rounds} rounds, {CLOCK} clock, best of "
          f"{REPEATS} per child; load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}")  # fmt: skip
    if trees["base"] == HERE:
        del trees["base"]
    for tree in trees.values():  # fill both Numba caches before timing
        _child(tree, "simulate")
    res: dict[tuple[str, str], list[float]] = {}
    for r in range(rounds):
        for what in whats:
            for name, tree in trees.items():
                v = _cold(tree) if what == "cold" else _child(tree, what)
                res.setdefault((what, name), []).append(v)
        print(f"  round {r + 1} done", file=sys.stderr)
    print(f"- load average at end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print("\n| figure | base best | base median | new best | new median | new / base (medians) "
          "| new / base (best) |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|")
    for what in whats:
        n = np.array(res[(what, "new")])
        b = np.array(res.get((what, "base"), n))
        print(f"| {what} ({units[what]}) | {b.min():.3f} | {np.median(b):.3f} | {n.min():.3f} | "
              f"{np.median(n):.3f} | {np.median(n) / np.median(b):.3f} | {n.min() / b.min():.3f} |")  # fmt: skip
    if ("simulate", "new") in res:
        sim = float(np.median(res[("simulate", "new")]))
        best = float(np.min(res[("simulate", "new")]))
        print(f"\n- one 50-s paper run: {sim:.2f} ms median, {best:.2f} ms best (target ≤ 15 ms: "
              f"{'met' if sim <= 15.0 else 'not met'} on the median; on a loaded machine compare the "
              "ratios)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
