"""Ruckig as an oracle for the time "I-jerk" takes to reach a constant target from rest.

Ruckig (community edition, velocity interface, jerk and acceleration limits) computes the time-optimal
jerk-limited profile from the same start velocity and zero acceleration to the target velocity with
zero acceleration. With ``Synchronization.Phase`` its profile keeps the direction of the step; the
community edition falls back to time synchronisation when it cannot phase-synchronise, so each case
first checks (by sampling Ruckig's trajectory) that the profile really is phase-synchronised and
compares only those. The law's continuous-time optimum is the same problem (docstring (J2) of
`velscale.scaling.jerk`), so the sampled law must reach the target within 10 % of Ruckig's duration
(issue 11) and, being sampled, not earlier than Ruckig minus one interval (Ruckig is optimal).
"""

from __future__ import annotations

import numpy as np
import pytest

from velscale.scaling import ScalingLimits, VelocityScaler
from velscale.scaling.jerk import JerkLimits

ruckig = pytest.importorskip("ruckig")

REACHED = 1e-6  # max_i |ν_is − ν*_ic| / ν_im at which the target counts as reached


def ruckig_profile(nu0, target, lim):  # type: ignore[no-untyped-def]
    """(duration, phase_synchronised) of Ruckig's velocity-interface profile from rest."""
    inp = ruckig.InputParameter(4)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.synchronization = ruckig.Synchronization.Phase
    inp.current_position = [0.0] * 4
    inp.current_velocity = list(nu0)
    inp.current_acceleration = [0.0] * 4
    inp.target_velocity = list(target)
    inp.target_acceleration = [0.0] * 4
    inp.max_velocity = list(lim.nu_max)
    inp.max_acceleration = list(lim.a_max)
    inp.max_jerk = list(lim.j_max)
    traj = ruckig.Trajectory(4)
    result = ruckig.Ruckig(4).calculate(inp, traj)
    assert result in (ruckig.Result.Working, ruckig.Result.Finished)
    d = (np.asarray(target) - nu0) / lim.nu_max
    phase = True
    for s in np.linspace(0.05, 0.95, 7) * traj.duration:
        _, v, _ = traj.at_time(float(s))
        x = (np.asarray(v) - nu0) / lim.nu_max
        sigma = float(x @ d / (d @ d))
        phase &= bool(np.max(np.abs(x - sigma * d)) <= 1e-6 * np.max(np.abs(d)))
    return float(traj.duration), phase


def velscale_time(nu0, target, lim, dts):  # type: ignore[no-untyped-def]
    """Time of the first sample at which the block has reached `target` from rest at `nu0`."""
    block = VelocityScaler(ScalingLimits(lim.nu_max, lim.a_max, j_max=lim.j_max), "I-jerk",
                           nubar_s0=nu0)  # fmt: skip
    t = np.cumsum(dts)
    r = block.run(t, np.tile(target, (len(t), 1)))
    err = np.max(np.abs(r.nu_s - target) / lim.nu_max, axis=1)
    hit = np.flatnonzero(err <= REACHED)
    assert hit.size, "target not reached within the horizon"
    return float(t[hit[0]])


def _cases(n, seed, *, from_zero):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    for _ in range(n):
        lim = JerkLimits(
            nu_max=rng.uniform(0.3, 3.0, 4),
            a_max=rng.uniform(0.2, 3.0, 4),
            j_max=rng.uniform(0.5, 10.0, 4),
        )
        nu0 = np.zeros(4) if from_zero else rng.uniform(-0.9, 0.9, 4) * lim.nu_max
        target = rng.uniform(-0.9, 0.9, 4) * lim.nu_max
        yield lim, nu0, target


def phase_optimum(nu0, target, lim):  # type: ignore[no-untyped-def]
    """Closed-form time of the s-curve of (J2) on σ ∈ [0, 1] with A_σ, J_σ (continuous time)."""
    d = np.abs(np.asarray(target) - nu0)
    a_sig = float(np.min(lim.a_max / d))
    j_sig = float(np.min(lim.j_max / d))
    return 1.0 / a_sig + a_sig / j_sig if a_sig**2 / j_sig <= 1.0 else 2.0 * np.sqrt(1.0 / j_sig)


@pytest.mark.parametrize("jitter", [0.0, 0.5])
def test_time_to_target_within_10_percent_of_ruckig_phase_synchronised(jitter) -> None:  # type: ignore[no-untyped-def]
    """From rest at ν = 0 (where the community edition phase-synchronises) to random targets."""
    dt = 1e-3
    rng = np.random.default_rng(7)
    compared = 0
    ratios = []
    for lim, nu0, target in _cases(60, seed=11, from_zero=True):
        t_ruckig, phase = ruckig_profile(nu0, target, lim)
        if not phase or t_ruckig < 50 * dt:
            continue
        assert t_ruckig == pytest.approx(phase_optimum(nu0, target, lim), rel=1e-6)
        n = int(2.0 * t_ruckig / dt) + 200
        dts = dt * (1.0 + jitter * rng.uniform(-1.0, 1.0, n))
        t_ours = velscale_time(nu0, target, lim, dts)
        ratios.append(t_ours / t_ruckig)
        assert t_ours <= 1.1 * t_ruckig
        assert t_ours >= t_ruckig - 2.0 * dt * (1.0 + jitter)  # Ruckig is time-optimal
        compared += 1
    assert compared >= 20, f"only {compared} phase-synchronised cases"
    assert max(ratios) <= 1.1


def test_single_axis_matches_the_closed_form_s_curve() -> None:
    """One axis, Δν = 0.8, a = 0.5, j = 1: A²/J < Δν, so T = Δν/A + A/J = 2.1 s (Ruckig agrees)."""
    lim = JerkLimits(nu_max=1.0, a_max=[0.5, 1.0, 1.0, 1.0], j_max=[1.0, 2.0, 2.0, 2.0])
    target = np.array([0.8, 0.0, 0.0, 0.0])
    t_ruckig, _ = ruckig_profile(np.zeros(4), target, lim)
    assert t_ruckig == pytest.approx(2.1, abs=1e-9)
    t_ours = velscale_time(np.zeros(4), target, lim, np.full(3000, 1e-3))
    assert 2.1 - 1e-3 <= t_ours <= 2.1 + 5e-3


@pytest.mark.parametrize("jitter", [0.0, 0.5])
def test_from_a_moving_start_ruckig_falls_back_and_the_law_meets_the_phase_optimum(jitter) -> None:  # type: ignore[no-untyped-def]
    """From ν0 ≠ 0 with a_s = 0 the community edition does not phase-synchronise (ruckig #73,
    #245): its time-synchronised profile leaves the segment and is a lower bound. The law's time is
    within 10 % of the closed-form phase-synchronised optimum and never below Ruckig's bound."""
    dt = 1e-3
    rng = np.random.default_rng(5)
    fell_back = 0
    for lim, nu0, target in _cases(30, seed=12, from_zero=False):
        t_ruckig, phase = ruckig_profile(nu0, target, lim)
        fell_back += not phase
        t_opt = phase_optimum(nu0, target, lim)
        assert t_opt >= t_ruckig * (1 - 1e-9)
        if t_opt < 50 * dt:
            continue
        n = int(2.0 * t_opt / dt) + 200
        dts = dt * (1.0 + jitter * rng.uniform(-1.0, 1.0, n))
        t_ours = velscale_time(nu0, target, lim, dts)
        assert t_opt - 2.0 * dt * (1.0 + jitter) <= t_ours <= 1.1 * t_opt
        assert t_ours >= t_ruckig - 2.0 * dt * (1.0 + jitter)
    assert fell_back >= 20  # the limitation this test documents
