"""ESO and error-based ADR controllers [reconstructed, spec §6] on the SIM plant (spec §2)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from velscale.control import (
    ADR_SIM,
    ADRController,
    ADRGains,
    ExtendedStateObserver,
    StateFeedbackADR,
)
from velscale.errors import ValidationError
from velscale.vehicle import AIRSHIP, SIM, RigidBody
from velscale.vehicle import _kernels as VK

DT = 0.01
W_C = ADR_SIM.omega_c


# ----------------------------------------------------------------------------- ESO
def test_eso_tracks_a_known_signal_and_its_derivatives() -> None:
    # ÿ = −b + F with b = 2 known: the extended state is F = ÿ + b (spec §6)
    eso = ExtendedStateObserver(omega_o=50.0, dt=1e-3)
    eso.reset(0.0)
    errs = []
    for k in range(3001):
        t = k * 1e-3
        y = np.full(6, math.sin(t))
        out = eso.step(t, y, np.full(6, 2.0))
        if t >= 1.0:
            true = np.array([math.sin(t), math.cos(t), -math.sin(t) + 2.0])
            errs.append(np.abs(out.z - true[:, None]).max(axis=1))
    e = np.max(errs, axis=0)
    # steady-state lag for a ramping F is 3Ḟ/ω_o = 0.06 (triple pole at −ω_o)
    np.testing.assert_array_less(e, [1e-4, 5e-3, 0.07])
    assert out.z.shape == (3, 6)
    assert not out.z.flags.writeable


def test_eso_constant_extended_state_is_found_exactly() -> None:
    # y = t², F = 2 constant, b = 0: z₃ → 2, z₂ → 2t (to the Euler discretisation error O(dt))
    eso = ExtendedStateObserver(omega_o=20.0, dt=0.01, n=1)
    eso.reset(0.0)
    for k in range(301):
        out = eso.step(k * 0.01, [(k * 0.01) ** 2])
    assert out.z[2, 0] == pytest.approx(2.0, abs=1e-6)
    assert out.z[1, 0] == pytest.approx(2 * 3.0, abs=0.03)


def test_eso_second_order_variant() -> None:
    eso = ExtendedStateObserver(omega_o=100.0, dt=1e-3, order=2, n=2)
    eso.reset(0.0)
    for k in range(2001):
        t = k * 1e-3
        out = eso.step(t, [math.sin(t), 3.0 * t], [0.0, 1.0])  # ẏ = −b + F → F = ẏ + b
    # lag for a ramping F: ≈ 2Ḟ/ω_o = 0.018
    assert out.z[1, 0] == pytest.approx(math.cos(2.0), abs=0.025)
    assert out.z[1, 1] == pytest.approx(4.0, abs=1e-6)


def test_eso_step_size_checks() -> None:
    with pytest.raises(ValidationError, match=r"omega_o \* dt .* must be < 2"):
        ExtendedStateObserver(omega_o=35.0, dt=0.06)
    with pytest.warns(UserWarning, match="0.35"):
        ExtendedStateObserver(omega_o=35.0, dt=0.02)
    ExtendedStateObserver(omega_o=35.0, dt=0.01)  # exactly 0.35: no warning (filterwarnings=error)
    eso = ExtendedStateObserver(omega_o=35.0, dt=0.01)
    eso.step(0.0, np.zeros(6))
    with pytest.raises(ValidationError, match="unstable"):
        eso.step(0.1, np.zeros(6))  # a measured interval of 0.1 s: ω_o dt = 3.5
    with pytest.raises(ValidationError, match="time must increase"):
        eso.step(0.0, np.zeros(6))


# ----------------------------------------------------------------------------- ADR loops
def _loop(kind: str, body: RigidBody, cmd, nu0, T: float, T_start: float, **kw):  # type: ignore[no-untyped-def]
    """SIM plant (RK4, 5 substeps, τ held) driven by an ADR with a constant command ν_s."""
    if kind == "sf":
        ctrl = StateFeedbackADR(body, ADR_SIM, dt=DT, T_start=T_start, **kw)
        ctrl.reset(0.0)
    else:
        ctrl = ADRController(body, ADR_SIM, dt=DT, T_start=T_start, **kw)
        ctrl.reset(0.0, np.zeros(6))
    eta, nu = np.zeros(6), np.array(nu0, dtype=float)
    args, dist = body.kernel_record(), np.zeros(6)
    ts, nus, steps = [], [], []
    for k in range(round(T / DT) + 1):
        t = k * DT
        out = ctrl.step(t, nu if kind == "sf" else eta, np.asarray(cmd, dtype=float))
        ts.append(t)
        nus.append(nu.copy())
        steps.append(out)
        VK.plant_step_rk4(eta, nu, np.array(out.tau), dist, DT, 5, args)
    return np.array(ts), np.array(nus), steps


def _t63_decay(ts, x):  # type: ignore[no-untyped-def]
    """Time for |x| to fall to e⁻¹ of its first value (linear interpolation)."""
    r = x / x[0]
    i = int(np.argmax(r <= math.exp(-1)))
    return ts[i - 1] + (math.exp(-1) - r[i - 1]) / (r[i] - r[i - 1]) * (ts[i] - ts[i - 1]) - ts[0]


@pytest.mark.parametrize("kind", ["sf", "of"])
def test_velocity_error_loop_has_bandwidth_omega_c(kind: str) -> None:
    # The vehicle coasts at ν(0) ≠ 0 while dormant (the ESO converges); at T_start the ADR drives
    # e = ν_s − ν = −ν to 0 with ė ≈ −ω_c e: the 63 % time is 1/ω_c (spec §6).
    T_s = 0.5
    ts, nus, _ = _loop(kind, SIM, np.zeros(6), [0.5, 0, 0, 0, 0, 0.3], 2.5, T_s)
    i0 = int(np.searchsorted(ts, T_s))
    for ax in (0, 5):
        t63 = _t63_decay(ts[i0:], nus[i0:, ax])
        assert t63 == pytest.approx(1.0 / W_C, rel=0.15), (ax, t63)
        assert abs(nus[-1, ax]) < 1e-4


@pytest.mark.parametrize("kind", ["sf", "of"])
def test_adr_tracks_a_velocity_step(kind: str) -> None:
    # A command step at T_start: ν̇_s (an impulse) falls into the total disturbance, which the ESO
    # compensates, so the rise is faster than 1/ω_c (there is a zero at −ω_cω_o/(ω_o + 2ω_c)) and the
    # slowest mode of the approach is e^{−ω_c t} (error-based ADR, spec §6).
    T_s = 1.0
    cmd = np.array([0.5, 0, 0, 0, 0, 0.3])
    ts, nus, steps = _loop(kind, SIM, cmd, np.zeros(6), 3.0, T_s)
    # output feedback: the body-fixed centripetal sway force rotates in {G}, so the ESO lags it a
    # little (practical stability): a few mm/s of sideslip remain
    np.testing.assert_allclose(nus[-1], cmd, atol=1e-5 if kind == "sf" else 5e-3)
    i1, i2 = np.searchsorted(ts, [T_s + 0.3, T_s + 0.8])
    for ax in (0, 5):
        err = np.abs(nus[:, ax] - cmd[ax])
        slope = (math.log(err[i2]) - math.log(err[i1])) / (ts[i2] - ts[i1])
        assert slope == pytest.approx(-W_C, rel=0.15), (ax, slope)
        i63 = int(np.argmax(nus[:, ax] >= (1 - math.exp(-1)) * cmd[ax]))
        assert 0.0 < ts[i63] - T_s <= 1.0 / W_C
    # unused command axes: w, p, q stay at rest; v has a small transient sideslip while turning
    assert np.abs(nus[:, 2:5]).max() < 1e-9
    assert np.abs(nus[:, 1]).max() < 0.02
    assert steps[-1].active
    assert not steps[0].active


@pytest.mark.parametrize("kind", ["sf", "of"])
def test_dormant_phase_gives_zero_force_and_zero_command(kind: str) -> None:
    heavy = SIM.replace(B_f=0.8 * SIM.W)  # it sinks while dormant: the ESO has something to learn
    _ts, nus, steps = _loop(kind, heavy, [0.5, 0, 0, 0, 0, 0.3], np.zeros(6), 1.0, 0.7)
    dormant = [s for s in steps if s.t < 0.7]
    assert all(not s.active for s in dormant)
    assert all(not s.tau.any() and not s.nu_s.any() for s in dormant)
    assert np.abs(steps[int(0.6 / DT)].z).max() > 0.0  # the observer ran
    assert np.abs(steps[-1].tau).max() > 0.0
    assert steps[-1].active
    if kind == "of":
        # ν̂ = ν_s − J⁻¹ẑ₂ has learned the sinking velocity before T_start
        k = int(0.69 / DT)
        assert steps[k].nu_hat[2] == pytest.approx(nus[k, 2], abs=0.02)


def test_output_feedback_on_the_airship_never_commands_sway_or_roll() -> None:
    ctrl = ADRController(AIRSHIP, ADRGains(omega_c=2.0, omega_o=10.0), dt=0.006, T_start=0.0)
    ctrl.reset(0.0, np.zeros(6))
    eta, nu = np.zeros(6), np.zeros(6)
    args = AIRSHIP.kernel_record()
    for k in range(300):
        out = ctrl.step(k * 0.006, eta, [0.2, 0, 0, 0.1, 0.05, 0.1])
        assert out.tau[1] == 0.0
        assert out.tau[3] == 0.0
        VK.plant_step_rk4(eta, nu, np.array(out.tau), np.zeros(6), 0.006, 5, args)
    assert nu[0] == pytest.approx(0.2, abs=0.02)


def test_estimate_is_idempotent_and_step_reuses_it() -> None:
    a = ADRController(SIM, T_start=0.0)
    b = ADRController(SIM, T_start=0.0)
    for c in (a, b):
        c.reset(0.0, np.zeros(6))
    eta = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.02])
    for k in range(5):
        t = k * DT
        n1 = a.estimate(t, eta * k)
        n2 = a.estimate(t, eta * k)
        np.testing.assert_array_equal(n1, n2)
        sa = a.step(t, eta * k, [0.1, 0, 0, 0.2])
        sb = b.step(t, eta * k, [0.1, 0, 0, 0.0, 0.0, 0.2])
        np.testing.assert_array_equal(sa.tau, sb.tau)
        np.testing.assert_array_equal(sa.nu_hat, n1)
    with pytest.raises(ValidationError, match="time must increase"):
        a.step(0.0, eta, np.zeros(6))
    a.estimate(0.05, eta)
    with pytest.raises(ValidationError, match="time must increase"):
        a.estimate(0.045, eta)  # between the last step and a pending estimate


def test_mass_scale_changes_only_the_nominal_input_matrix() -> None:
    c = ADRController(SIM, mass_scale=1.3)
    np.testing.assert_allclose(c.B_hat, np.diag(1 / (1.3 * np.diag(SIM.M))))
    np.testing.assert_allclose(c.B_pinv @ c.B_hat, np.eye(6), atol=1e-12)
    a = ADRController(AIRSHIP, dt=0.006)
    np.testing.assert_allclose(np.diag(a.B_pinv), np.diag(AIRSHIP.M) * [1, 0, 1, 0, 1, 1])


def test_state_feedback_reacts_at_the_first_active_sample() -> None:
    # Notes of StateFeedbackADR: τ_k = B̂⁺(ω_c e_k + ẑ₂) with the measured e_k, so a new command (or a
    # velocity error present at the first sample) reaches τ at once; ν̂ is the measured ν
    c = StateFeedbackADR(SIM, T_start=0.5)
    c.reset(0.0)
    eta, nu, args = np.zeros(6), np.zeros(6), SIM.kernel_record()
    cmd = np.array([0.5, 0, 0, 0.0, 0.0, 0.3])
    first = None
    for k in range(80):
        t = k * DT
        s = c.step(t, nu, cmd)
        np.testing.assert_array_equal(s.nu_hat, nu)
        if s.active and first is None:
            first = s
            # at rest and undisturbed the ESO has ẑ = 0: τ = diag(M) ω_c (ν_s − ν) by hand
            np.testing.assert_allclose(s.z, 0.0, atol=1e-15)
            np.testing.assert_allclose(s.tau, np.diag(SIM.M) * W_C * cmd, rtol=1e-14)
        VK.plant_step_rk4(eta, nu, np.array(s.tau), np.zeros(6), DT, 5, args)
    assert first is not None
    assert first.t == pytest.approx(0.5)
    # an error at the very first sample (coasting vehicle, T_start = 0) gives τ ≠ 0 at once
    c0 = StateFeedbackADR(SIM)
    c0.reset(0.0)
    s0 = c0.step(0.0, [0.4, 0, 0, 0, 0, 0], np.zeros(6))
    assert s0.active
    assert s0.tau[0] == pytest.approx(-SIM.M[0, 0] * W_C * 0.4, rel=1e-14)


def test_dormant_virtual_configuration_stays_at_eta0() -> None:
    # while dormant ν_s = 0, so η_ν = η(0) and ξ = η(0) − η records the passive drift (module docs)
    heavy = SIM.replace(B_f=0.8 * SIM.W)
    eta0 = np.array([0.5, -0.2, 1.0, 0.0, 0.0, 0.4])
    ctrl = ADRController(heavy, T_start=1.0)
    ctrl.reset(0.0, eta0)
    eta, nu, args = eta0.copy(), np.zeros(6), heavy.kernel_record()
    for k in range(60):
        s = ctrl.step(k * DT, eta, [0.5, 0.1, 0.1, 0.1])
        np.testing.assert_array_equal(s.xi, eta0 - eta)
        VK.plant_step_rk4(eta, nu, np.array(s.tau), np.zeros(6), DT, 5, args)
    assert eta[2] - eta0[2] > 0.01  # it really sank


@pytest.mark.parametrize("n", [float("nan"), 2.5, True, 0, "6"])
def test_eso_rejects_a_bad_channel_count(n: object) -> None:
    with pytest.raises(ValidationError, match=r"^n = .* must be .*integer >= 1"):
        ExtendedStateObserver(35.0, 0.01, n=n)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="order"):
        ExtendedStateObserver(35.0, 0.01, order=True)
    assert ExtendedStateObserver(35.0, 0.01, n=np.int64(2)).n == 2  # type: ignore[arg-type]


@pytest.mark.parametrize("t", ["x", None, float("nan"), [0.0]])
def test_adr_time_is_checked_first(t: object) -> None:
    a = ADRController(SIM)
    a.reset(0.0, np.zeros(6))
    bad_eta = np.zeros((2, 6))  # also bad: the time is reported
    for call in (lambda: a.estimate(t, bad_eta), lambda: a.step(t, bad_eta, np.zeros(6))):  # type: ignore[arg-type]
        with pytest.raises(ValidationError, match=r"^t = .*(not a number|must be finite) \(s\)"):
            call()
    sf = StateFeedbackADR(SIM)
    with pytest.raises(ValidationError, match=r"^t = "):
        sf.step(t, np.zeros(6), np.zeros(6))  # type: ignore[arg-type]


def test_adr_refuses_theta_at_the_guard() -> None:
    from velscale.errors import SingularityError

    eta = np.array([0, 0, 0, 0.0, math.pi / 2 - 1e-9, 0.0])
    a = ADRController(SIM, T_start=0.0)
    with pytest.raises(SingularityError, match=r"eta0\[4\]: theta = .*THETA_GUARD"):
        a.reset(0.0, eta)
    a.reset(0.0, np.zeros(6))
    with pytest.raises(
        SingularityError, match=r"eta_meas\[4\]: theta = 1\.57.* THETA_GUARD = 1\.55"
    ):
        a.estimate(0.0, eta)
    with pytest.raises(SingularityError, match=r"eta_meas\[4\]"):
        a.step(0.0, -eta, [0.1, 0, 0, 0.2])
    # the refused sample left no trace: the controller still starts at t0 = 0
    assert np.isfinite(a.step(0.0, np.zeros(6), [0.1, 0, 0, 0.2]).z).all()


def test_command_shape_messages() -> None:
    a = ADRController(SIM)
    a.reset(0.0, np.zeros(6))
    for shape in ((5,), (2, 6), (1, 4)):
        with pytest.raises(
            ValidationError,
            match=rf"^nu_s must have shape \(6,\) .* or \(4,\) .*, got {re.escape(str(shape))}",
        ):
            a.step(0.0, np.zeros(6), np.zeros(shape))
    with pytest.raises(ValidationError, match=r"^eta_meas must have shape \(6,\), got \(1, 6\)"):
        a.step(0.0, np.zeros((1, 6)), np.zeros(6))
