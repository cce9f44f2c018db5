"""Where the time of one 50-s paper run goes (issue 10 asks; issue 7 keeps the loop a function of records).

Run: ``.venv/bin/python benchmarks/profile_simulation.py [--quick] [--wall] [--repeats N]``; the same
script profiles another checkout with ``PYTHONPATH=<checkout>/src`` (it falls back to the names of
older commits), which gives a before/after table side by side.

Splits `simulate(paper_simulation("I"))` (5001 samples, RK4 with 5 substeps) into the Python work
before the loop (the memory check, the inputs of `loop_inputs` — sample times, reference, noise,
disturbance, desired angles —, the logs, the controller and the plant records), the compiled loop
`run_chunk`, and inside it the plant alone (`plant_step_rk4` 5000 times with the logged τ, no
controller) and the controller alone (the cascade sample on the logged measurements, as the loop
calls it, no plant); the rest of the loop is logging and checks; then `finish` (the `SimResult`). The
sweep's batch path (`velscale.sim._batch`) is split into `prepare` and the compiled `run_all`.

Each figure is the best of several repeats (ms), printed with the share of the whole run and per
sample. By default the clock is the process's CPU time (`time.process_time`), which on a shared
machine leaves out the time spent waiting for a core (``--wall`` for the wall clock).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from velscale._jit import njit, refresh_stale_cache
from velscale.control import _kernels as CK
from velscale.control._records import Reference
from velscale.sim import _loop, controller_for, paper_simulation, simulate
from velscale.sim.simulate import empty_logs, finish, loop_inputs
from velscale.vehicle._kernels import plant_step_rk4

# the loops inline the cascade sample (older commits call `cascade_step`)
_cascade = getattr(CK, "cascade_step_inline", CK.cascade_step)


@njit
def _plant_only(inp, plant, state, tau_log):  # type: ignore[no-untyped-def]
    t = inp.t
    for k in range(t.shape[0] - 1):
        plant_step_rk4(state.eta, state.nu, tau_log[k], inp.tau_dist[k], t[k + 1] - t[k],
                       inp.n_sub, plant)  # fmt: skip


@njit
def _controller_only(inp, ctrl, eta_meas):  # type: ignore[no-untyped-def]
    acc = 0.0
    for k in range(inp.t.shape[0]):
        r = _cascade(inp.t[k], eta_meas[k], Reference(inp.p_d[k], inp.dp_d[k], inp.ddp_d[k]), ctrl)
        acc += r.s_v
    return acc


# These cached loops contain the kernels of other files: without this their on-disk cache would keep
# the machine code of the kernels as they were when first compiled (a stale, wrong profile).
refresh_stale_cache(
    [_plant_only, _controller_only],
    ("velscale.control._kernels", "velscale.control._records", "velscale.vehicle._kernels",
     "velscale.scaling._kernels", "velscale.scaling._jerk", "velscale._jit"),
)  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 10-s run, 3 repeats (CI smoke)")
    ap.add_argument("--wall", action="store_true", help="wall clock instead of CPU time")
    ap.add_argument("--repeats", type=int, default=None, help="repeats per figure (best kept)")
    args = ap.parse_args()
    repeats = args.repeats or (3 if args.quick else 25)
    clock = time.perf_counter if args.wall else time.process_time
    sc = paper_simulation("I", t_end=10.0 if args.quick else 50.0)
    ref = simulate(sc)  # warm every kernel
    n = ref.t.size
    inp, eta_d, dt_log = loop_inputs(sc)
    tau_log = np.ascontiguousarray(ref.tau)
    eta_meas = np.ascontiguousarray(ref.eta_meas)

    def timed(fn, setup=None):  # type: ignore[no-untyped-def]
        """Best time of `fn(*setup())` over the repeats, ms (the set-up is not timed)."""
        best = np.inf
        for _ in range(repeats):
            a = setup() if setup is not None else ()
            t0 = clock()
            fn(*a)
            best = min(best, clock() - t0)
        return best * 1e3

    def state() -> _loop.PlantState:
        return _loop.PlantState(np.array(sc.eta0), np.array(sc.nu0), np.empty(6))

    def loop_args():  # type: ignore[no-untyped-def]
        return (0, n, inp, sc.vehicle.kernel_record(), state(),
                controller_for(sc).kernel_record(), empty_logs(n))  # fmt: skip

    from velscale._memory import check_fits
    from velscale.sim.scenario import BYTES_PER_SAMPLE

    before = {
        "memory check (check_fits)": lambda: check_fits(n * BYTES_PER_SAMPLE, "profile"),
        "loop_inputs: times, reference, noise, disturbance, desired angles": lambda: loop_inputs(
            sc
        ),
        "empty logs": lambda: empty_logs(n),
        "controller (controller_for, kernel_record)": lambda: controller_for(sc).kernel_record(),
        "plant record (kernel_record)": lambda: sc.vehicle.kernel_record(),
    }
    for _ in range(3):  # warm the loops of this script
        _loop.run_chunk(*loop_args())
        _plant_only(inp, sc.vehicle.kernel_record(), state(), tau_log)
        _controller_only(inp, controller_for(sc).kernel_record(), eta_meas)
    t_whole = timed(lambda: simulate(sc))
    t_before = {k: timed(f) for k, f in before.items()}
    t_loop = timed(_loop.run_chunk, loop_args)
    t_plant = timed(_plant_only, lambda: (inp, sc.vehicle.kernel_record(), state(), tau_log))
    t_ctrl = timed(_controller_only, lambda: (inp, controller_for(sc).kernel_record(), eta_meas))
    logs = empty_logs(n)
    _loop.run_chunk(0, n, inp, sc.vehicle.kernel_record(), state(),
                    controller_for(sc).kernel_record(), logs)  # fmt: skip
    t_finish = timed(lambda: finish(sc, inp.t, dt_log, eta_d, logs, state(), _loop.OK))
    t_py = sum(t_before.values()) + t_finish
    rows = [("whole simulate()", t_whole)]
    rows += [(f"  before the loop: {k}", v) for k, v in t_before.items()]
    rows += [
        ("  compiled loop run_chunk", t_loop),
        ("    plant alone: RK4, 5 substeps per sample", t_plant),
        ("    controller alone: the cascade sample (observe, VFO, scale, ADR)", t_ctrl),
        ("    rest of the loop: logging, checks", t_loop - t_plant - t_ctrl),
        ("  after the loop: finish (SimResult)", t_finish),
        ("  Python in all (before + after)", t_py),
        ("  unaccounted (whole − Python − loop)", t_whole - t_py - t_loop),
    ]
    batch = _batch_rows(sc, timed)
    src = os.path.dirname(os.path.dirname(os.path.abspath(CK.__file__)))
    what = "CPU" if not args.wall else "wall"
    print(f"# one {sc.t_end:g}-s paper run, {n} samples, best of {repeats} ({what} ms); {src}; "
          f"load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}\n")  # fmt: skip
    print("| part | ms | share | µs per sample |")
    print("|---|---:|---:|---:|")
    for name, ms in rows + batch:
        print(f"| {name} | {ms:.2f} | {ms / t_whole:.0%} | {ms * 1e3 / n:.2f} |")
    return 0


def _batch_rows(sc, timed):  # type: ignore[no-untyped-def]
    """The batch path of a sweep row: `prepare` and the compiled `run_all` of one run, ms."""
    from velscale.sim import _batch

    w = ((5.0, 50.0), (25.0, 50.0)) if sc.t_end >= 50.0 else ((5.0, sc.t_end),)

    def run(*runs):  # type: ignore[no-untyped-def]
        _batch.run_metrics(list(runs))

    def prep():  # type: ignore[no-untyped-def]
        return ((sc, _batch.prepare(sc, w, 0.05)),)

    run(*prep())
    t_prep = timed(lambda: _batch.prepare(sc, w, 0.05))
    t_run = timed(run, prep)
    return [
        ("batch path (sweep row): prepare + run_metrics", t_prep + t_run),
        ("  prepare (inputs, controller, records)", t_prep),
        ("  run_metrics of one run (compiled loop, metrics in it)", t_run),
    ]


if __name__ == "__main__":
    raise SystemExit(main())
