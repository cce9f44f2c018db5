"""Control-loop benchmark (paper §5, Table 3): the whole controller step per method, side by side.

Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_control_loop.py [--quick]``.

Times, in one process, the contenders taken in turn in blocks (these machines are shared and noisy):
- ``CascadeController.step`` (VFO + scaling + ADR, Python entry point with input checks) for method I,
  method II in closed form, method II through DAQP (``scaler=`` hook) and saturation, on the airship
  scenario after the dormant phase, the plant advanced between steps and not timed;
- the compiled ``cascade_step`` kernel alone (what a compiled loop such as ``simulate`` pays);
then runs ``velscale loop`` logic at 165 Hz in wall-clock time and reports jitter and overruns.

Targets (issue 4): step ≥ 20 kHz (≤ 50 µs) for method I; f(II)/f(I) ≥ 0.95; the loop at 165 Hz with
jitter σ ≤ 0.5 ms and no overruns on an idle machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _base import machine
from velscale.control._kernels import cascade_step_plain
from velscale.control._records import plain
from velscale.sim.airship_loop import Bench, measure_table3, run_loop

VARIANTS = ("I", "II", "II-qp", "saturation")


def kernel_timing(n: int) -> np.ndarray:
    """Per-call times (s) of the compiled cascade step for method I, plant advanced untimed.

    Called the way `CascadeController.step` calls it (`cascade_step_plain` on the plain nested tuple
    of the controller's `CascadeState`), without the input checks and the result record.
    """
    b = Bench("I")
    dt = b.scenario.dt
    warm = int(np.ceil(b.scenario.t_start / dt)) + 10
    t = np.arange(1, warm + n + 1) * dt
    ref = b.scenario.trajectory(t)
    rec = plain(b.ctrl.kernel_record())
    tau = b.ctrl.outputs.tau
    out = np.empty(n)
    for k in range(warm + n):
        eta_m = b.measure()
        t0 = time.perf_counter()
        cascade_step_plain(t[k], eta_m, ref.p[k], ref.dp[k], ref.ddp[k], rec)
        t1 = time.perf_counter()
        if k >= warm:
            out[k - warm] = t1 - t0
        b.tau = tau
        b.advance(dt)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer iterations, short loop (CI smoke)")
    ap.add_argument("--iterations", type=int, default=None)
    ap.add_argument("--block", type=int, default=250, help="steps per turn (interleaving)")
    ap.add_argument("--loop-seconds", type=float, default=None)
    args = ap.parse_args()
    n = args.iterations or (500 if args.quick else 20000)
    block = args.block
    loop_s = args.loop_seconds if args.loop_seconds is not None else (1.0 if args.quick else 10.0)

    print(f"# control-loop benchmark — {machine()}")
    print(f"{n} timed steps per method, the methods taken in turn in blocks of {block}\n")
    timings = measure_table3(n, variants=VARIANTS, block=block)
    kern = kernel_timing(n)

    f_i = timings["I"].f_hz
    print("| controller step | median µs | mean µs | p99 µs | f = 1/mean [Hz] | f / f(I) |")
    print("|---|---|---|---|---|---|")
    for v in VARIANTS:
        tm = timings[v]
        print(
            f"| CascadeController.step, {v} | {tm.median_s * 1e6:.1f} | {tm.mean_s * 1e6:.1f} | "
            f"{tm.p99_s * 1e6:.1f} | {tm.f_hz:.0f} | {tm.f_hz / f_i:.2f} |"
        )
    print(
        f"| compiled cascade_step, I | {np.median(kern) * 1e6:.1f} | {kern.mean() * 1e6:.1f} | "
        f"{np.percentile(kern, 99) * 1e6:.1f} | {1 / kern.mean():.0f} | "
        f"{(1 / kern.mean()) / f_i:.2f} |"
    )
    print("\npaper Table 3: method I 164.52 Hz, method II (MATLAB quadprog) 84.57 Hz, ratio 0.51")
    ok_f = f_i >= 20000
    ok_r = timings["II"].f_hz / f_i >= 0.95
    print(
        f"target step ≥ 20 kHz for I: {'met' if ok_f else 'MISSED'} ({f_i:.0f} Hz); "
        f"f(II)/f(I) ≥ 0.95: {'met' if ok_r else 'MISSED'}"
    )

    if loop_s > 0:
        rep, _ = run_loop("I", rate=165.0, duration=loop_s)
        print(
            f"\nreal-time loop, method I, 165 Hz for {loop_s:g} s: achieved {rep.achieved_hz:.2f} Hz, "
            f"jitter σ = {rep.jitter_s * 1e3:.3f} ms, max release delay "
            f"{rep.max_release_delay_s * 1e3:.3f} ms, step mean {rep.step_mean_s * 1e6:.0f} µs, "
            f"max {rep.step_max_s * 1e6:.0f} µs, overruns {rep.overruns}"
        )
        ok_j = rep.jitter_s <= 5e-4 and rep.overruns == 0
        print(f"target jitter ≤ 0.5 ms and no overruns: {'met' if ok_j else 'MISSED'}")


if __name__ == "__main__":
    main()
