"""`simulate(scenario)`: the closed loop of the paper's Fig. 2 with the timing of spec §3.

Before the loop, vectorised: the sample times t_k (nominal k·τ_s, or jittered intervals drawn from a
seeded `numpy.random.Generator`), the reference p_d, ṗ_d, p̈_d at t_k (eq. 24 / 32), the measurement
noise, the disturbance and the desired angles used only for e_o (eq. 25-27 corrected, spec §7). Then
the compiled loop (`velscale.sim._loop.run_chunk`, a function of records) runs, per sample, the
controller kernel `velscale.control._kernels.cascade_step` and the plant kernel
`velscale.vehicle._kernels.plant_step_rk4` (RK4, `n_sub` substeps, τ held), writing preallocated
logs. A limit schedule (`Scenario.limit_schedule`) splits the loop at the samples where the limits
change; there the controller's packed limits are replaced (`CascadeController.set_limits`) and the
next compiled call runs with them. A non-finite state or |θ| at the guard (paper Remark 1) raises
`velscale.errors.DivergenceError` with the partial result.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from velscale._memory import check_fits
from velscale.control import CascadeController
from velscale.errors import DivergenceError
from velscale.scaling import ScalingLimits
from velscale.sim import _loop
from velscale.sim.results import SimResult
from velscale.sim.scenario import BYTES_PER_SAMPLE, Scenario
from velscale.sim.trajectories import desired_attitude
from velscale.vehicle import THETA_GUARD

FloatArray = NDArray[np.float64]

__all__ = [
    "ProgressCallback",
    "controller_for",
    "disturbance_at",
    "divergence_message",
    "sample_times",
    "schedule_samples",
    "simulate",
]

#: ``progress(done_samples, total_samples)``, called between chunks of about one simulated second.
ProgressCallback = Callable[[int, int], None]


def sample_times(scenario: Scenario, rng: np.random.Generator) -> FloatArray:
    """Control sample times t_0 = 0 < t_1 < … ≤ t_end (s).

    Without jitter t_k = k·τ_s exactly. With jitter the intervals are τ_s + δ_k, δ_k drawn from
    `scenario.jitter` (normal or uniform) and clipped below at ``min_fraction``·τ_s; t_k = Σ intervals,
    and the last sample is placed exactly at t_end (appended, or the last one moved there when the gap
    is shorter than ``min_fraction``·τ_s).
    """
    sc = scenario
    if not sc.jitter.enabled:
        return np.arange(sc.n_samples_nominal, dtype=np.float64) * sc.dt
    j = sc.jitter
    n_guess = int(sc.t_end / (sc.dt * j.min_fraction)) + 2
    chunks: list[FloatArray] = []
    total = 0.0
    n_draw = sc.n_samples_nominal + 64
    while total <= sc.t_end and sum(c.size for c in chunks) < n_guess:
        if j.kind == "normal":
            d = sc.dt + j.scale * rng.standard_normal(n_draw)
        else:
            d = sc.dt + rng.uniform(-j.scale, j.scale, n_draw)
        d = np.maximum(d, j.min_fraction * sc.dt)
        chunks.append(d)
        total += float(d.sum())
    t = np.concatenate([[0.0], np.cumsum(np.concatenate(chunks))])
    t = t[t < sc.t_end]
    # end exactly at t_end (so that windows [T1, t_end] are covered): append it, or move the last
    # sample there when the gap is shorter than the smallest admissible interval
    if sc.t_end - t[-1] < j.min_fraction * sc.dt and t.size > 1:
        t[-1] = sc.t_end
    else:
        t = np.append(t, sc.t_end)
    return t


def disturbance_at(scenario: Scenario, t: FloatArray) -> FloatArray:
    """τ_dist at the sample times `t` (N,), shape (N, 6), N and N m (spec §2; held per period).

    The constant part plus the sinusoidal part: τ_dist + A sin(2π f t).
    """
    sc = scenario
    out = np.empty((t.shape[0], 6))
    out[:] = sc.tau_dist
    if sc.dist_frequency > 0.0:  # (a zero frequency leaves only the constant part: sin 0 = 0)
        out += np.sin(2.0 * np.pi * sc.dist_frequency * t)[:, None] * sc.dist_amplitude
    return out


def controller_for(sc: Scenario) -> CascadeController:
    """The cascade controller of the scenario, reset to t = 0 at η₀ (spec §3, §9).

    Its nominal model is `nominal_vehicle` (default: the simulated vehicle) with
    M̂ = nominal_mass_scale · diag(M) (spec §6).
    """
    ctrl = CascadeController(
        sc.vehicle if sc.nominal_vehicle is None else sc.nominal_vehicle,
        sc.vfo_gains,
        sc.adr_gains,
        limits=sc.limits,
        method=sc.method,
        dt=sc.dt,
        T_start=sc.t_start,
        sigma=sc.sigma,
        bumpless=sc.bumpless,
        mass_scale=sc.nominal_mass_scale,
    )
    ctrl.reset(0.0, sc.eta0)
    return ctrl


def simulate(scenario: Scenario, progress: ProgressCallback | None = None) -> SimResult:
    """Run the closed loop of `scenario` and return its logs (spec §3, paper Fig. 2).

    Parameters
    ----------
    scenario : Scenario
        What to run (e.g. `paper_simulation("II")`).
    progress : callable, optional
        ``progress(done, total)`` in samples, called between chunks of ≈1 s of simulated time and once
        at the end. Without it the whole horizon runs in one compiled call.

    Returns
    -------
    SimResult
        Time-major logs at the control samples.

    Raises
    ------
    velscale.errors.DivergenceError
        The state became non-finite or |θ| reached `velscale.vehicle.THETA_GUARD`; ``.t`` is the time
        and ``.partial`` the `SimResult` up to the last good sample.
    """
    if not isinstance(scenario, Scenario):
        from velscale.errors import ValidationError

        raise ValidationError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    sc = scenario
    check_fits(  # the logs below are preallocated: refuse before allocating them
        sc.n_samples_nominal * BYTES_PER_SAMPLE,
        f"simulation '{sc.name}' ({sc.n_samples_nominal} control samples)",
        hint="shorten t_end or lengthen dt",
    )
    inputs, eta_d, dt_log = loop_inputs(sc)
    n = inputs.t.size
    logs = empty_logs(n)
    state = _loop.PlantState(
        np.array(sc.eta0, dtype=np.float64), np.array(sc.nu0, dtype=np.float64), np.empty(6)
    )
    plant = sc.vehicle.kernel_record()
    controller = controller_for(sc)
    ctrl = controller.kernel_record()
    changes = schedule_samples(sc, inputs.t)

    chunk = n if progress is None else max(1, round(1.0 / sc.dt))
    bounds = sorted({*range(0, n, chunk), *changes, n})
    status = _loop.OK
    for k0, k1 in itertools.pairwise(bounds):
        for lim in changes.get(k0, ()):  # limits changed in flight: from sample k0 on
            controller.set_limits(lim)
        status = _loop.run_chunk(k0, k1, inputs, plant, state, ctrl, logs)
        if progress is not None and (k1 == n or k1 % chunk == 0 or status != _loop.OK):
            progress(k1 if status == _loop.OK else status, n)
        if status != _loop.OK:
            break
    return finish(sc, inputs.t, dt_log, eta_d, logs, state, status)


def schedule_samples(sc: Scenario, t: FloatArray) -> dict[int, list[ScalingLimits]]:
    """Where `Scenario.limit_schedule` acts: the index of the first sample with t_k ≥ t_i, mapped to
    the limits that take effect there, in schedule order (an entry after the last sample is
    dropped)."""
    out: dict[int, list[ScalingLimits]] = {}
    for ti, lim in sc.limit_schedule:
        k = int(np.searchsorted(t, ti, side="left"))
        if k < t.size:
            out.setdefault(k, []).append(lim)
    return out


def loop_inputs(sc: Scenario) -> tuple[_loop.LoopInputs, FloatArray, FloatArray]:
    """Everything the loop reads, generated before it: (`LoopInputs`, η_d (N, 6), dt log (N,)).

    Sample times, then (from the same seeded generator) the measurement noise; the reference at
    t_k (spec §7), the disturbance and the desired angles used only for e_o (eq. 25-27 corrected).
    """
    rng = np.random.default_rng(sc.seed)
    t = sample_times(sc, rng)
    n = t.size
    ref = sc.trajectory(t)
    p_d = np.ascontiguousarray(ref.p)
    dp_d = np.ascontiguousarray(ref.dp)
    ddp_d = np.ascontiguousarray(ref.ddp)
    noise = np.zeros((n, 6))
    if sc.noise.enabled:
        noise[:, :3] = sc.noise.position_std * rng.standard_normal((n, 3))
        noise[:, 3:] = sc.noise.angle_std * rng.standard_normal((n, 3))
    tau_dist = disturbance_at(sc, t)
    eta_d = np.empty((n, 6))
    eta_d[:, :3] = p_d
    eta_d[:, 3:] = desired_attitude(dp_d, sigma=sc.sigma, psi0=float(sc.eta0[5]))
    dt_log = np.empty(n)
    dt_log[0] = sc.dt
    dt_log[1:] = np.diff(t)
    inputs = _loop.LoopInputs(t, p_d, dp_d, ddp_d, noise, tau_dist, int(sc.n_sub), THETA_GUARD)
    return inputs, eta_d, dt_log


def empty_logs(n: int) -> _loop.Logs:
    """Logs for `n` samples, not initialised: the loops write rows 0, 1, … in order, every row of a
    finished run, and `finish` truncates a failed run before its first unwritten row (filling them
    with NaN first cost ≈2 % of a paper run)."""
    return _loop.Logs(
        eta=np.empty((n, 6)),
        nu=np.empty((n, 6)),
        eta_meas=np.empty((n, 6)),
        nubar_c=np.empty((n, 4)),
        nubar_s=np.empty((n, 4)),
        tau=np.empty((n, 6)),
        nu_hat=np.empty((n, 6)),
        s_v=np.empty(n),
        s_a=np.empty(n),
        amp_mask=np.empty(n, dtype=np.int64),
        rate_mask=np.empty(n, dtype=np.int64),
    )


def finish(
    sc: Scenario,
    t: FloatArray,
    dt_log: FloatArray,
    eta_d: FloatArray,
    logs: _loop.Logs,
    state: _loop.PlantState,
    status: int,
) -> SimResult:
    """The `SimResult` of a run, or `DivergenceError` with the partial result when `status` is a
    failure index (see `velscale.sim._loop.run_chunk`)."""
    result = SimResult(t=t, dt=dt_log, eta_d=eta_d, scenario=sc, **logs._asdict())
    if status != _loop.OK:
        k = int(status)
        msg = divergence_message(sc, t, state, k)
        partial = result.truncated(k, status="diverged", message=msg)
        raise DivergenceError(msg, t=float(t[k]), partial=partial)
    return result


def divergence_message(sc: Scenario, t: FloatArray, state: _loop.PlantState, k: int) -> str:
    """What a divergence at sample `k` (the failure index of `velscale.sim._loop.run_chunk`) says:
    when, why (non-finite state, or |θ| at the guard of paper Remark 1) and the state reached."""
    eta, nu = state.eta, state.nu
    state_s = ", ".join(f"{v:.4g}" for v in eta)
    vel = ", ".join(f"{v:.4g}" for v in nu)
    why = (
        "non-finite state"
        if not (np.isfinite(eta).all() and np.isfinite(nu).all())
        else (
            f"|theta| = {abs(eta[4]):.4f} rad reached the guard {THETA_GUARD:.4f} rad (paper Remark 1)"
        )
    )
    return (
        f"simulation '{sc.name}' (method {sc.method}) diverged at t = {t[k]:.4f} s: {why}; "
        f"eta = [{state_s}], nu = [{vel}]; last good sample t = {t[k - 1]:.4f} s"
    )
