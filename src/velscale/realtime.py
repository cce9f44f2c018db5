"""Wall-clock harnesses for the control-loop studies (paper §5, Table 3): the only clock readers besides
the benchmarks (the CLI commands `table3` and `loop` call them).

- `time_steps` runs a controller step as fast as it can and records how long each call takes (the
  plant is advanced between calls, outside the timed region): the achievable loop frequency
  f = 1/mean(step time) and the standard deviation σ of the step time, as in Table 3.
- `run_fixed_rate` runs a step at a fixed rate against wall-clock time, the way a lab controller runs:
  deadline scheduling on an absolute grid t_k = t_0 + k/rate (no drift), a coarse sleep followed by a
  short spin for precise release, the measured time passed to the step (so the scaler sees the real
  sampling interval, eq. 13). A step that ends after the next deadline is an *overrun*; missed ticks
  are skipped (never bunched up) and every overrun is counted and reported.

Both take the clock and sleep functions as arguments so tests drive them with a fake clock.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from velscale._validate import finite_scalar
from velscale.errors import ValidationError


@dataclass(frozen=True, slots=True, kw_only=True)
class StepTiming:
    """Per-call timing of a step run back to back (Table 3 columns)."""

    n: int
    mean_s: float
    std_s: float
    median_s: float
    p99_s: float
    max_s: float

    @property
    def f_hz(self) -> float:
        """Achievable loop frequency 1/mean step time, Hz."""
        return 1.0 / self.mean_s if self.mean_s > 0 else float("inf")


def time_steps(
    step: Callable[[int], object],
    n: int,
    *,
    between: Callable[[int], object] | None = None,
    warmup: int = 50,
    clock: Callable[[], float] | None = None,
) -> StepTiming:
    """Time `n` calls ``step(k)``; ``between(k)`` (e.g. the plant update) runs untimed after each.

    Parameters
    ----------
    step : callable
        The controller step; receives the iteration index.
    n : int
        Number of timed iterations (>= 2).
    between : callable, optional
        Work done between steps and excluded from the timing.
    warmup : int
        Untimed iterations first (JIT dispatch, caches).
    clock : callable, optional
        Monotonic clock in seconds (default `time.perf_counter`).
    """
    for k in range(warmup):
        step(k)
        if between is not None:
            between(k)
    shifted = (
        lambda k: step(warmup + k),
        None if between is None else lambda k: between(warmup + k),
    )
    return time_interleaved({"step": shifted}, n, block=n, clock=clock)["step"]


def time_interleaved(
    contenders: Mapping[str, tuple[Callable[[int], object], Callable[[int], object] | None]],
    n: int,
    *,
    block: int = 500,
    clock: Callable[[], float] | None = None,
) -> dict[str, StepTiming]:
    """Time `n` calls of each contender's ``step(k)``, in blocks of `block` calls taken in turn.

    Taking the contenders in turn, block by block, spreads the load of a shared machine evenly over
    them, so that their ratios are fair. ``between(k)`` runs untimed after each step. Each contender
    keeps its own iteration index k = 0 … n−1.

    Parameters
    ----------
    contenders : mapping
        name → (step, between or None).
    n : int
        Timed calls per contender (>= 2).
    block : int
        Calls per turn (>= 1).
    clock : callable, optional
        Monotonic clock in seconds (default `time.perf_counter`).
    """
    clock = time.perf_counter if clock is None else clock
    if n < 2:
        raise ValidationError(f"n = {n} must be >= 2 iterations")
    if block < 1:
        raise ValidationError(f"block = {block} must be >= 1 iteration")
    times = {name: np.empty(n) for name in contenders}
    for k0 in range(0, n, block):
        for name, (step, between) in contenders.items():
            out = times[name]
            for k in range(k0, min(k0 + block, n)):
                t0 = clock()
                step(k)
                out[k] = clock() - t0
                if between is not None:
                    between(k)
    return {
        name: StepTiming(
            n=n,
            mean_s=float(x.mean()),
            std_s=float(x.std()),
            median_s=float(np.median(x)),
            p99_s=float(np.percentile(x, 99)),
            max_s=float(x.max()),
        )
        for name, x in times.items()
    }


@dataclass(frozen=True, slots=True, kw_only=True)
class LoopReport:
    """What `run_fixed_rate` measured. Periods are between consecutive step releases."""

    rate_hz: float
    duration_s: float
    steps: int
    achieved_hz: float
    period_mean_s: float
    jitter_s: float
    max_release_delay_s: float
    step_mean_s: float
    step_max_s: float
    overruns: int
    skipped_ticks: int
    #: True when SIGINT/SIGTERM (KeyboardInterrupt) stopped the loop early: the figures cover the
    #: steps completed until then.
    interrupted: bool = False

    @property
    def ok(self) -> bool:
        """True when no step overran its period."""
        return self.overruns == 0


def run_fixed_rate(
    step: Callable[[float], object],
    *,
    rate: float,
    duration: float,
    clock: Callable[[], float] | None = None,
    sleep: Callable[[float], object] | None = None,
    spin: float = 1e-3,
    pause_gc: bool = True,
    on_start: Callable[[], object] | None = None,
) -> LoopReport:
    """Call ``step(t)`` at `rate` Hz for `duration` s of wall-clock time, `t` the measured time since start.

    Parameters
    ----------
    step : callable
        One control sample; receives the measured time since the loop started, s.
    rate : float
        Target loop frequency, Hz (> 0).
    duration : float
        Wall-clock duration, s (> 0).
    clock, sleep : callable, optional
        Monotonic clock (s) and sleep function (default `time.perf_counter`, `time.sleep`).
    spin : float
        The last `spin` seconds before a release are busy-waited instead of slept, s (the OS may
        oversleep by a fraction of a millisecond on a busy machine).
    pause_gc : bool
        Collect garbage before the loop and pause the cyclic collector during it (its pauses would
        show up as jitter); it is restored afterwards.
    on_start : callable, optional
        Called once just before the first release (e.g. to say on stderr that the loop runs).

    Returns
    -------
    LoopReport
        Achieved rate, jitter (std of release periods), step times, overruns and skipped ticks.
        A `KeyboardInterrupt` (Ctrl-C, or SIGTERM in the CLI) ends the loop early: the report of
        the steps completed so far is returned with ``interrupted=True`` (NaN figures when none).
    """
    clock = time.perf_counter if clock is None else clock
    sleep = time.sleep if sleep is None else sleep
    f = finite_scalar("rate", rate, unit="Hz", positive=True)
    T = finite_scalar("duration", duration, unit="s", positive=True)
    period = 1.0 / f
    n_ticks = max(int(T * f), 1)
    releases: list[float] = []
    step_times: list[float] = []
    gc_was_enabled = gc.isenabled()
    if pause_gc:
        gc.collect()
        gc.disable()
    try:
        start = clock()
        overruns, skipped, interrupted = _ticks(
            step, clock, sleep, spin, start, period, n_ticks, releases, step_times, on_start
        )
    finally:
        if pause_gc and gc_was_enabled:
            gc.enable()

    rel = np.asarray(releases[: len(step_times)])  # an interrupted step does not count
    if rel.size == 0:  # interrupted before the first step ended
        nan = float("nan")
        return LoopReport(
            rate_hz=f,
            duration_s=T,
            steps=0,
            achieved_hz=nan,
            period_mean_s=nan,
            jitter_s=nan,
            max_release_delay_s=nan,
            step_mean_s=nan,
            step_max_s=nan,
            overruns=overruns,
            skipped_ticks=skipped,
            interrupted=True,
        )
    periods = np.diff(rel) if rel.size > 1 else np.array([period])
    delays = rel - (start + period * np.round((rel - start) / period))
    st = np.asarray(step_times)
    return LoopReport(
        interrupted=interrupted,
        rate_hz=f,
        duration_s=T,
        steps=int(rel.size),
        achieved_hz=float(1.0 / periods.mean()),
        period_mean_s=float(periods.mean()),
        jitter_s=float(periods.std()),
        max_release_delay_s=float(np.max(np.abs(delays))),
        step_mean_s=float(st.mean()),
        step_max_s=float(st.max()),
        overruns=overruns,
        skipped_ticks=skipped,
    )


def _ticks(
    step: Callable[[float], object],
    clock: Callable[[], float],
    sleep: Callable[[float], object],
    spin: float,
    start: float,
    period: float,
    n_ticks: int,
    releases: list[float],
    step_times: list[float],
    on_start: Callable[[], object] | None = None,
) -> tuple[int, int, bool]:
    """The release loop of `run_fixed_rate`; returns (overruns, skipped ticks, interrupted)."""
    overruns = 0
    skipped = 0
    k = 0
    try:
        if on_start is not None:
            on_start()
        while k < n_ticks:
            deadline = start + k * period
            remaining = deadline - clock()
            if remaining > spin:
                sleep(remaining - spin)
            while clock() < deadline:
                pass
            released = clock()
            releases.append(released)
            step(released - start)
            done = clock()
            step_times.append(done - released)
            if done > start + (k + 1) * period:
                overruns += 1
                # skip the ticks whose release time has already passed: never bunch steps up
                k_next = int((done - start) / period) + 1
                skipped += k_next - (k + 1)
                k = k_next
            else:
                k += 1
    except KeyboardInterrupt:  # Ctrl-C / SIGTERM: keep what was measured
        return overruns, skipped, True
    return overruns, skipped, False
