"""Where the time of one 50-s paper run goes (issue 10 asks; issue 7 keeps the loop a function of records).

Run: ``.venv/bin/python benchmarks/profile_simulation.py [--quick]``.

Splits `simulate(paper_simulation("I"))` (5001 samples, RK4 with 5 substeps) into: the work before the
loop (sample times, reference, noise, desired angles, logs, controller set-up), the compiled loop
`run_chunk`, and inside it the plant alone (`plant_step_rk4` 5000 times with the logged τ, no
controller) and the controller alone (`cascade_step` on the logged measurements, no plant); the rest
of the loop is logging and checks. Each figure is the best of several repeats (ms), printed with the
share of the whole run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from velscale._jit import njit, refresh_stale_cache
from velscale.control._kernels import cascade_step
from velscale.control._records import Reference
from velscale.sim import _loop, controller_for, paper_simulation, simulate
from velscale.sim.simulate import empty_logs, loop_inputs
from velscale.vehicle._kernels import plant_step_rk4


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
        r = cascade_step(inp.t[k], eta_meas[k], Reference(inp.p_d[k], inp.dp_d[k], inp.ddp_d[k]),
                         ctrl)  # fmt: skip
        acc += r.s_v
    return acc


# These cached loops contain the kernels of other files: without this their on-disk cache would keep
# the machine code of the kernels as they were when first compiled (a stale, wrong profile).
refresh_stale_cache(
    [_plant_only, _controller_only],
    ("velscale.control._kernels", "velscale.control._records", "velscale.vehicle._kernels",
     "velscale.scaling._kernels", "velscale._jit"),
)  # fmt: skip


def _best(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 10-s run, 3 repeats (CI smoke)")
    args = ap.parse_args()
    repeats = 3 if args.quick else 15
    sc = paper_simulation("I", t_end=10.0 if args.quick else 50.0)
    ref = simulate(sc)  # warm every kernel
    n = ref.t.size

    def whole() -> None:
        simulate(sc)

    def before() -> None:
        loop_inputs(sc)
        empty_logs(n)
        controller_for(sc).kernel_record()
        sc.vehicle.kernel_record()

    inp, _, _ = loop_inputs(sc)

    def loop() -> None:
        state = _loop.PlantState(np.array(sc.eta0), np.array(sc.nu0), np.empty(6))
        _loop.run_chunk(0, n, inp, sc.vehicle.kernel_record(), state,
                        controller_for(sc).kernel_record(), empty_logs(n))  # fmt: skip

    def plant() -> None:
        state = _loop.PlantState(np.array(sc.eta0), np.array(sc.nu0), np.empty(6))
        _plant_only(inp, sc.vehicle.kernel_record(), state, np.ascontiguousarray(ref.tau))

    def controller() -> None:
        _controller_only(
            inp, controller_for(sc).kernel_record(), np.ascontiguousarray(ref.eta_meas)
        )

    for f in (loop, plant, controller):
        f()
    t_whole, t_before, t_loop = _best(whole, repeats), _best(before, repeats), _best(loop, repeats)
    t_plant, t_ctrl = _best(plant, repeats), _best(controller, repeats)
    # set-up inside loop()/plant()/controller() (records, logs) is timed with them: subtract it
    t_setup = _best(lambda: (controller_for(sc).kernel_record(), empty_logs(n)), repeats)
    rows = [
        ("whole simulate()", t_whole),
        ("before the loop (times, reference, noise, angles, logs, set-up)", t_before),
        ("compiled loop run_chunk", t_loop - t_setup),
        ("  plant alone: RK4, 5 substeps per sample", t_plant),
        ("  controller alone: cascade_step (observe, VFO, scale, ADR)", t_ctrl - t_setup),
        ("  rest of the loop: logging, checks", t_loop - t_setup - t_plant - (t_ctrl - t_setup)),
    ]
    print(f"# one {sc.t_end:g}-s paper run, {n} samples, best of {repeats} (ms)\n")
    print("| part | ms | share | µs per sample |")
    print("|---|---|---|---|")
    for name, ms in rows:
        print(f"| {name} | {ms:.2f} | {ms / t_whole:.0%} | {ms * 1e3 / n:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
