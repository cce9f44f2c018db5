"""Many closed-loop runs in one compiled call, their metrics computed inside the loop (issue 10 item 2).

A sweep needs, per run, a few numbers — J_p, J_o, J_τ over each window (eq. 29-31), the peak force,
the amplitude and rate ratios of ν̄_s, the final errors and the convergence time — not the logs.
`run_metrics(scenarios, windows=..., converge_tol=...)` prepares every scenario in Python (the inputs
of `velscale.sim.simulate.loop_inputs`, a fresh controller `controller_for`, the plant record), then
runs them all in one compiled call (`run_all`, a loop over a typed list of `BatchRun` records) that
steps each closed loop with the sample of `velscale.sim._loop.run_chunk` — the same inlined
`measure`, `cascade_step`, `plant_step_rk4` and `diverged` (the divergence checks) — and
accumulates the metrics sample by sample instead of writing logs. Nothing of size N is written; a
task of ≈100 runs is one call.

The metrics equal those computed from `simulate()`'s logs (`velscale.sweep.run` documents them) to
rounding (the sums run in another order; ``tests/unit/test_sim_batch.py`` pins them to 1e-9):

- the window means are the trapezoid rule on the piecewise-linear interpolant of the samples, a window
  edge between samples interpolated there (`velscale.sim.metrics.mean_over_window`), accumulated one
  sample interval at a time;
- e = η_d − η (eq. 28), angle differences wrapped to (−π, π] (spec §7); J_o is read against the tangent
  angles of eq. 25-27 (``J_o``) and against the VFO's aim direction [0, θ_a, ψ_a] (``J_o_aim``, the
  inferred reading of `velscale.sim.metrics`, taken from the VFO of the same sample);
- a diverged run (`velscale.sim._loop.run_chunk`'s failure index) keeps the peak, the ratios and the
  final errors of its samples up to the last good one; its window means are NaN.

`eligible` and `windows_inside` say which runs this path takes: no limit schedule (the controller's
limits would have to change between chunks) and every window inside the samples (otherwise the
metrics raise, which the caller reports through the logged path). The compiled call releases the GIL
(`velscale._jit.njit` compiles ``nogil``), so threads of one process can run batches side by side.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba.typed import List
from numpy.typing import NDArray

from velscale._jit import njit, refresh_stale_cache
from velscale.control._kernels import cascade_step_inline
from velscale.sim import _loop
from velscale.sim.scenario import Scenario
from velscale.vehicle._kernels import plant_step_rk4

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "BatchRun",
    "MetricSettings",
    "RunMetrics",
    "RunOutcome",
    "eligible",
    "input_bytes",
    "prepare",
    "run_all",
    "run_metrics",
    "windows_inside",
]


class MetricSettings(NamedTuple):
    """What the compiled loop needs to reduce one run to its metrics."""

    windows: FloatArray  #: (W, 2) [T1, T2] of eq. 29-31, s (inside [t_0, t_N−1])
    t_start: float  #: T_start: samples t_k ≥ T_start are active, s
    bumpless: bool  #: skip the first active step of the rate ratio (its memory is not logged)
    nu_max: FloatArray  #: (4,) ν_im of the amplitude ratio, m/s and rad/s
    a_max: FloatArray  #: (4,) a_im of the rate ratio, m/s² and rad/s²
    converge_tol: float  #: ‖e_p‖ threshold of the convergence time, m


class RunMetrics(NamedTuple):
    """The metrics of one run, written by the compiled loop (NaN where undefined)."""

    J_p: FloatArray  #: (W,) eq. 29, m
    J_o: FloatArray  #: (W,) eq. 30 against the tangent angles of eq. 25-27, rad
    J_o_aim: FloatArray  #: (W,) eq. 30 against the VFO's aim [0, θ_a, ψ_a] (inferred reading), rad
    J_tau: FloatArray  #: (W,) eq. 31, (N or N m)²
    tau_peak: FloatArray  #: (1,) max_k ‖τ_k‖, N
    amp_ratio: FloatArray  #: (1,) max over active samples and axes of |ν̄_s| / ν_im
    rate_ratio: FloatArray  #: (1,) max over active steps and axes of |Δν̄_s| / (a_im τ_s,k)
    e_p_final: FloatArray  #: (1,) ‖e_p‖ at the last sample, m
    e_o_final: FloatArray  #: (1,) ‖e_o‖ (tangent) at the last sample, rad
    t_converge: FloatArray  #: (1,) first t_k from which ‖e_p‖ ≤ converge_tol to the end, s
    status: IntArray  #: (1,) `velscale.sim._loop.OK`, or the first sample that failed


class BatchRun(NamedTuple):
    """One run of a batch: its inputs, plant, controller, metric settings and metric outputs."""

    inputs: _loop.LoopInputs  #: what the loop reads per sample
    eta_od: FloatArray  #: (N, 3) tangent angles of eq. 25-27 (spec §7) at the samples, rad
    plant: Any  #: `velscale.vehicle._kernels.PlantModel`
    state: _loop.PlantState  #: the vehicle's state, advanced in place
    ctrl: Any  #: `velscale.control._records.CascadeState` (reset at t = 0, η₀)
    settings: MetricSettings
    metrics: RunMetrics


@njit(inline="always")
def _wrap(a: float) -> float:
    """`velscale.sim.trajectories.wrap_angle` of one angle: into (−π, π], rad (spec §7)."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


@njit(inline="always")
def _max(m: float, v: float) -> float:
    """max(m, v) that keeps a NaN once one was seen, as numpy's ``max`` does."""
    if m != m or v != v:
        return math.nan
    return v if v > m else m


@njit(inline="always")
def _interp(x: float, a: float, b: float, fa: float, fb: float) -> float:
    """The linear interpolant through (a, fa), (b, fb) at x, as `numpy.interp` evaluates it."""
    return (fb - fa) / (b - a) * (x - a) + fa


@njit
def run_one(run: BatchRun) -> None:
    """Run one `BatchRun` to its end (or its divergence) and write its `RunMetrics`.

    Per sample k (spec §3), as in `velscale.sim._loop.run_chunk`: `measure` (η_m = η_k + noise_k),
    `cascade_step`; then the integrands of eq. 29-31 at t_k — ‖e_p‖, ‖e_o‖ (tangent and aim), ‖τ‖²
    — added over the interval [t_k−1, t_k] ∩ [T1, T2] of each window by the trapezoid rule, the peak
    and ratio maxima; then the plant step over [t_k, t_k+1) and `diverged` (the checks).
    """
    inp = run.inputs
    t = inp.t
    n = t.shape[0]
    eta, nu, eta_m = run.state.eta, run.state.nu, run.state.eta_m
    out = run.ctrl.out
    st = run.settings
    m = run.metrics
    win = st.windows
    nw = win.shape[0]
    lo = np.empty(nw)
    hi = np.empty(nw)
    for j in range(nw):
        lo[j] = max(win[j, 0], t[0])
        hi[j] = min(win[j, 1], t[n - 1])
    sums = np.zeros((nw, 4))
    f = np.zeros(4)  # ‖e_p‖, ‖e_o‖ tangent, ‖e_o‖ aim, ‖τ‖² at t_k
    f_prev = np.zeros(4)
    nbs_prev = np.zeros(4)  # ν̄_s of the previous sample (0 before the first: the dormant output)
    tau_peak = -math.inf
    amp = -math.inf
    rate = -math.inf
    n_active = 0
    n_steps = 0
    n_rated = 0
    last_above = -1
    status = _loop.OK
    for k in range(n):
        ref = _loop.measure(k, inp, eta, eta_m)  # spec §3 step 1, as in `run_chunk`
        r = cascade_step_inline(t[k], eta_m, ref, run.ctrl)  # steps 2-5, 7
        # e = η_d − η (eq. 28), angle differences wrapped (spec §7)
        ex = inp.p_d[k, 0] - eta[0]
        ey = inp.p_d[k, 1] - eta[1]
        ez = inp.p_d[k, 2] - eta[2]
        f[0] = math.sqrt(ex * ex + ey * ey + ez * ez)
        o0 = _wrap(run.eta_od[k, 0] - eta[3])
        o1 = _wrap(run.eta_od[k, 1] - eta[4])
        o2 = _wrap(run.eta_od[k, 2] - eta[5])
        f[1] = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
        a0 = _wrap(0.0 - eta[3])  # the aim of φ is 0 (the roll loop, spec §4.4)
        a1 = _wrap(r.theta_a - eta[4])
        a2 = _wrap(r.psi_a - eta[5])
        f[2] = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        tau2 = 0.0
        for i in range(6):
            tau2 += out.tau[i] * out.tau[i]
        f[3] = tau2
        tau_peak = _max(tau_peak, math.sqrt(tau2))
        if k >= 1:  # the interval [t_k−1, t_k] inside each window (eq. 29-31, trapezoid rule)
            a, b = t[k - 1], t[k]
            for j in range(nw):
                x0 = max(a, lo[j])
                x1 = min(b, hi[j])
                if x1 > x0:
                    for q in range(4):
                        y0 = f_prev[q] if x0 == a else _interp(x0, a, b, f_prev[q], f[q])
                        y1 = f[q] if x1 == b else _interp(x1, a, b, f_prev[q], f[q])
                        sums[j, q] += (x1 - x0) * (y1 + y0) / 2.0
        if not (f[0] <= st.converge_tol):
            last_above = k
        if t[k] >= st.t_start:
            n_active += 1
            for i in range(4):
                amp = _max(amp, abs(out.nubar_s[i]) / st.nu_max[i])
            if k >= 1:
                n_steps += 1
                if not (st.bumpless and n_steps == 1):
                    n_rated += 1
                    dt = t[k] - t[k - 1]
                    for i in range(4):
                        rate = _max(rate, abs(out.nubar_s[i] - nbs_prev[i]) / (st.a_max[i] * dt))
        for q in range(4):
            f_prev[q] = f[q]
        for i in range(4):
            nbs_prev[i] = out.nubar_s[i]
        if k + 1 < n:  # spec §3 step 6 and the checks, as in `run_chunk`
            plant_step_rk4(eta, nu, out.tau, inp.tau_dist[k], t[k + 1] - t[k], inp.n_sub, run.plant)
            if _loop.diverged(eta, nu, out.tau, inp.theta_guard):
                status = k + 1
                break
    m.status[0] = status
    m.tau_peak[0] = tau_peak
    m.amp_ratio[0] = amp if n_active > 0 else math.nan
    m.rate_ratio[0] = rate if n_rated > 0 else math.nan
    m.e_p_final[0] = f[0]
    m.e_o_final[0] = f[1]
    if status == _loop.OK:
        for j in range(nw):
            span = win[j, 1] - win[j, 0]
            m.J_p[j] = sums[j, 0] / span
            m.J_o[j] = sums[j, 1] / span
            m.J_o_aim[j] = sums[j, 2] / span
            m.J_tau[j] = sums[j, 3] / span
        if last_above < 0:
            m.t_converge[0] = t[0]
        elif last_above + 1 < n:
            m.t_converge[0] = t[last_above + 1]


@njit
def run_all(runs: Any) -> None:
    """Run every `BatchRun` of the typed list `runs`, one after the other (`run_one`)."""
    for i in range(len(runs)):
        run_one(runs[i])


@njit
def new_list(run: BatchRun) -> Any:
    """A typed list holding `run` (built in compiled code, whose machine code is cached on disk:
    building it from Python compiles the list's methods in every process)."""
    out = List()
    out.append(run)
    return out


@njit
def append(runs: Any, run: BatchRun) -> None:
    """Append `run` to the typed list `runs` (of the same record type)."""
    runs.append(run)


# Numba's on-disk cache of a function is keyed on its own source file only: the cached code of these
# loops also holds the kernels they call, so a change of those files drops them (`_jit`).
_DEPENDENCIES = (*_loop._DEPENDENCIES, "velscale.sim._loop")  # (its records and OK)
refresh_stale_cache([run_one, run_all, new_list, append], _DEPENDENCIES)


# ---------------------------------------------------------------------------------------- Python side
def eligible(sc: Scenario) -> bool:
    """True when the compiled batch can run `sc`: it has no limit schedule (the limits would change
    between compiled calls, as `velscale.sim.simulate` does it)."""
    return not sc.limit_schedule


def windows_inside(t: FloatArray, windows: Sequence[Sequence[float]]) -> bool:
    """True when every window [T1, T2] has T2 > T1 and lies inside the samples `t` (s), with the
    tolerance of `velscale.sim.metrics.mean_over_window` (which raises otherwise)."""
    for lo, hi in windows:
        eps = 1e-9 * max(1.0, abs(hi))
        if not (hi > lo and t.size >= 2 and t[0] - eps <= lo and t[-1] + eps >= hi):
            return False
    return True


def prepare(sc: Scenario, windows: Sequence[Sequence[float]], converge_tol: float) -> BatchRun:
    """The `BatchRun` of `sc`: its pre-generated inputs, plant, a fresh controller and NaN metrics.

    Raises what `velscale.sim.simulate` raises before its loop (an invalid setting of the
    controller, a non-finite reference).
    """
    from velscale.sim.simulate import controller_for, loop_inputs

    inputs, eta_d, _ = loop_inputs(sc)
    controller = controller_for(sc)
    state = _loop.PlantState(
        np.array(sc.eta0, dtype=np.float64), np.array(sc.nu0, dtype=np.float64), np.empty(6)
    )
    w = np.array([[float(a), float(b)] for a, b in windows], dtype=np.float64).reshape(-1, 2)
    nw = w.shape[0]

    def nan(size: int) -> FloatArray:
        return np.full(size, np.nan)

    lim = sc.limits
    return BatchRun(
        inputs=inputs,
        eta_od=np.ascontiguousarray(eta_d[:, 3:]),
        plant=sc.vehicle.kernel_record(),
        state=state,
        ctrl=controller.kernel_record(),
        settings=MetricSettings(
            windows=w,
            t_start=float(sc.t_start),
            bumpless=bool(sc.bumpless),
            nu_max=np.array(lim.nu_max, dtype=np.float64),
            a_max=np.array(lim.a_max, dtype=np.float64),
            converge_tol=float(converge_tol),
        ),
        metrics=RunMetrics(
            J_p=nan(nw),
            J_o=nan(nw),
            J_o_aim=nan(nw),
            J_tau=nan(nw),
            tau_peak=nan(1),
            amp_ratio=nan(1),
            rate_ratio=nan(1),
            e_p_final=nan(1),
            e_o_final=nan(1),
            t_converge=nan(1),
            status=np.full(1, _loop.OK, dtype=np.int64),
        ),
    )


def input_bytes(run: BatchRun) -> int:
    """Bytes of the pre-generated per-sample arrays of `run` (its inputs and tangent angles)."""
    return sum(a.nbytes for a in run.inputs if isinstance(a, np.ndarray)) + run.eta_od.nbytes


@dataclass(frozen=True, slots=True, kw_only=True)
class RunOutcome:
    """How one run of `run_metrics` ended and its metrics.

    ``status`` is ``"ok"`` or ``"diverged"`` (then ``t_diverged``, s, and ``message`` as
    `velscale.errors.DivergenceError` says them); ``metrics`` is the run's `RunMetrics`.
    """

    status: str
    t_diverged: float
    message: str
    metrics: RunMetrics
    n_samples: int


def _layout(x: Any) -> Any:
    """What Numba's type of `x` depends on (dtype, rank, layout, writability of every array; the
    class of every record and scalar): runs with equal layouts share one typed list."""
    if isinstance(x, np.ndarray):
        return (x.dtype.char, x.ndim, x.flags.c_contiguous, x.flags.writeable)
    if isinstance(x, tuple):
        return (type(x), *(_layout(v) for v in x))
    return type(x)


def _typed_lists(runs: Sequence[BatchRun]) -> list[Any]:
    """`runs` as Numba typed lists, one per record layout (one list for the runs of a sweep); plain
    lists when the JIT is disabled."""
    import numba

    if getattr(numba.config, "DISABLE_JIT", 0):
        return [list(runs)]
    groups: dict[Any, Any] = {}
    for r in runs:
        key = _layout(r)
        if key in groups:
            append(groups[key], r)
        else:
            groups[key] = new_list(r)
    return list(groups.values())


def run_metrics(runs: Sequence[tuple[Scenario, BatchRun]]) -> list[RunOutcome]:
    """Run prepared runs in one compiled call (`run_all`) and return their outcomes, in order.

    Parameters
    ----------
    runs : sequence of (Scenario, BatchRun)
        Each scenario with its `prepare`-d run (all with the same windows).

    Returns
    -------
    list of RunOutcome
    """
    from velscale.sim.simulate import divergence_message

    for group in _typed_lists([r for _, r in runs]):
        run_all(group)
    outcomes = []
    for sc, r in runs:
        k = int(r.metrics.status[0])
        t = r.inputs.t
        if k == _loop.OK:
            outcome = RunOutcome(
                status="ok", t_diverged=math.nan, message="", metrics=r.metrics, n_samples=t.size
            )
        else:
            message = divergence_message(sc, t, r.state, k)
            outcome = RunOutcome(
                status="diverged",
                t_diverged=float(t[k]),
                message=message,
                metrics=r.metrics,
                n_samples=k,
            )
        outcomes.append(outcome)
    return outcomes
