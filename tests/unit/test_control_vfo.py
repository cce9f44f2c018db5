"""The 3D VFO kinematic controller [reconstructed, spec §4]: hand values, guards, Atan2c, convergence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from velscale.control import VFO_SIM, VFOController, VFOGains
from velscale.control import _kernels as K
from velscale.errors import ValidationError
from velscale.vehicle import jacobian

Z3 = np.zeros(3)
Z6 = np.zeros(6)


def _vfo(**kw):  # type: ignore[no-untyped-def]
    v = VFOController(**kw)
    v.reset(0.0)
    return v


def test_hand_value_straight_ahead() -> None:
    # η = 0, target 1 m ahead: h = k_p e_p = [1, 0, 0], aligned → ν_c = [1, 0, 0, 0, 0, 0]
    out = _vfo().step(0.0, Z6, Z6, [1.0, 0, 0], Z3, Z3)
    np.testing.assert_allclose(out.nu_c, [1, 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(out.nubar_c, [1, 0, 0, 0])
    assert out.theta_a == 0.0
    assert out.psi_a == 0.0
    assert out.flags == 0


def test_hand_value_target_to_the_side() -> None:
    # h = [0, 2, 0] ⊥ x^B: u_c = 0, ψ_a = π/2, r_c = k_a(π/2 − 0) (T⁻¹ = I at φ = θ = 0)
    out = _vfo().step(0.0, Z6, Z6, [0, 2.0, 0], Z3, Z3)
    assert out.nu_c[0] == pytest.approx(0.0, abs=1e-15)
    assert out.psi_a == pytest.approx(math.pi / 2)
    assert out.nu_c[5] == pytest.approx(2.0 * math.pi / 2)
    assert out.nu_c[3] == 0.0
    assert out.nu_c[4] == 0.0


def test_hand_value_target_below_and_rates() -> None:
    # NED: target below-ahead, h = [1, 0, 1] → θ_a = atan(−h_z/ρ) = −π/4 (nose down is θ < 0)
    out = _vfo().step(0.0, Z6, Z6, [1.0, 0, 1.0], Z3, Z3)
    assert out.theta_a == pytest.approx(-math.pi / 4)
    assert out.nu_c[4] == pytest.approx(2.0 * (-math.pi / 4))
    # closed-form rates against a finite difference of the angles along a moving h
    v = _vfo()
    eta = np.array([0.0, 0, 0, 0.1, 0.2, 0.3])
    nu_hat = np.array([0.5, 0.1, -0.1, 0, 0, 0])
    pd, dpd, ddpd = (
        np.array([1.0, 2.0, -0.5]),
        np.array([0.3, -0.2, 0.1]),
        np.array([0.05, 0.1, -0.2]),
    )
    o = v.step(0.0, eta, nu_hat, pd, dpd, ddpd)
    # ḣ = k_p(ṗ_d − ṗ) + p̈_d; move h along ḣ by dt with the kinematics ṗ = Rν̂ fixed
    dt = 1e-6
    pdot = jacobian(eta)[:3, :3] @ nu_hat[:3]
    eta2 = eta.copy()
    eta2[:3] += dt * pdot
    o2 = _vfo().step(0.0, eta2, nu_hat, pd + dt * dpd, dpd + dt * ddpd, ddpd)
    assert (o2.psi_a - o.psi_a) / dt == pytest.approx(o.dpsi_a, rel=1e-4)
    assert (o2.theta_a - o.theta_a) / dt == pytest.approx(o.dtheta_a, rel=1e-4)


def test_sigma_minus_one_points_the_tail_along_h() -> None:
    # h = [1, 0, 0] with σ = −1: the tail must point along h, so ψ_a = ±π (a half turn)
    out = _vfo(sigma=-1).step(0.0, Z6, Z6, [1.0, 0, 0], Z3, Z3)
    assert abs(out.psi_a) == pytest.approx(math.pi)
    assert out.theta_a == pytest.approx(0.0, abs=1e-15)
    out = _vfo(sigma=-1).step(0.0, Z6, Z6, [-1.0, 0, 0], Z3, Z3)
    # ψ = 0, x^B = +x = −h/‖h‖: aligned for backward motion, u_c = −1 < 0, no turning
    np.testing.assert_allclose(out.nu_c, [-1, 0, 0, 0, 0, 0], atol=1e-15)
    with pytest.raises(ValidationError, match="sigma"):
        VFOController(sigma=0)


def test_atan2c_is_continuous_across_pi() -> None:
    angles = np.linspace(0.0, 6 * math.pi, 301) + 0.05  # three turns, crossing ±π six times
    prev = 0.0
    out = []
    for a in angles:
        prev = K.atan2c(math.sin(a), math.cos(a), prev)
        out.append(prev)
    np.testing.assert_allclose(out, angles, atol=1e-12)
    # the branch nearest the previous value, downward as well
    assert K.atan2c(math.sin(-3.1), math.cos(-3.1), 3.1) == pytest.approx(2 * math.pi - 3.1)
    assert K.wrap_pi(math.pi) == math.pi
    assert K.wrap_pi(-math.pi) == math.pi
    assert K.wrap_pi(7.0) == pytest.approx(7.0 - 2 * math.pi)


def test_psi_a_starts_on_the_branch_nearest_psi0_and_stays_continuous() -> None:
    v = VFOController()
    eta0 = np.array([0, 0, 0, 0, 0, 2 * math.pi + 0.1])
    v.reset(0.0, eta0)
    out = v.step(0.0, eta0, Z6, [1.0, 0, 0], Z3, Z3)
    assert out.psi_a == pytest.approx(2 * math.pi)  # not 0
    # h turning around the vehicle several times: ψ_a increases continuously past ±π
    psis = []
    for k in range(1, 400):
        a = 0.05 * k
        psis.append(v.step(0.01 * k, eta0, Z6, [math.cos(a), math.sin(a), 0.0], Z3, Z3).psi_a)
    assert np.max(np.abs(np.diff(psis))) < 0.051
    assert psis[-1] == pytest.approx(2 * math.pi + 0.05 * 399, abs=1e-9)


def test_guards_small_h_and_vertical_h() -> None:
    v = VFOController()
    eta0 = np.array([0, 0, 0, 0, 0.2, 0.5])
    v.reset(0.0, eta0)
    # ‖h‖ = 0: both angles held at the initial (θ, ψ), rates 0, u_c = 0
    out = v.step(0.0, eta0, Z6, [0, 0, 0], Z3, Z3)
    assert out.flags & K.FLAG_BOTH_HELD
    assert (out.theta_a, out.psi_a, out.dtheta_a, out.dpsi_a) == (0.2, 0.5, 0.0, 0.0)
    assert out.nu_c[0] == 0.0
    # h vertical (down): ψ_a held, θ_a clamped to −θ_max, θ̇_a = 0
    out = v.step(0.01, eta0, Z6, [0, 0, 3.0], Z3, [1.0, 0, 0])
    assert out.flags & K.FLAG_PSI_HELD
    assert out.flags & K.FLAG_THETA_CLAMPED
    assert out.psi_a == 0.5
    assert out.theta_a == -VFO_SIM.theta_max
    assert out.dtheta_a == 0.0
    assert out.dpsi_a == 0.0
    # |θ| > θ_max is flagged and warned about once
    big = np.array([0, 0, 0, 0, 1.4, 0])
    with pytest.warns(UserWarning, match="theta_max"):
        out = v.step(0.02, big, Z6, [1.0, 0, 0], Z3, Z3)
    assert out.flags & K.FLAG_THETA_LARGE


def test_time_must_increase() -> None:
    v = VFOController()
    v.reset(1.0)
    v.step(1.0, Z6, Z6, Z3, Z3, Z3)
    with pytest.raises(ValidationError, match="time must increase"):
        v.step(1.0, Z6, Z6, Z3, Z3, Z3)
    with pytest.raises(ValidationError, match="time must increase"):
        v.step(0.5, Z6, Z6, Z3, Z3, Z3)
    with pytest.raises(ValidationError, match=r"p_d.*finite"):
        v.step(2.0, Z6, Z6, [0, np.inf, 0], Z3, Z3)


def _kinematic_run(sigma: int, eta0, T: float = 10.0, dt: float = 1e-3, gains: VFOGains = VFO_SIM):  # type: ignore[no-untyped-def]
    """Ideal kinematic model η̇ = J(η)ν with ν = ν_c (perfect velocity tracking), Euler at 1 kHz."""
    w = 0.2
    vfo = VFOController(gains, sigma=sigma)
    eta = np.array(eta0, dtype=float)
    vfo.reset(0.0, eta)
    nu = np.zeros(6)
    n = round(T / dt)
    ts, ep, eth, eps = [], [], [], []
    for k in range(n + 1):
        t = k * dt
        pd = np.array([3 * math.cos(w * t), 3 * math.sin(w * t), 0.5 * t])
        dpd = np.array([-3 * w * math.sin(w * t), 3 * w * math.cos(w * t), 0.5])
        ddpd = np.array([-3 * w * w * math.cos(w * t), -3 * w * w * math.sin(w * t), 0.0])
        out = vfo.step(t, eta, nu, pd, dpd, ddpd)
        ts.append(t)
        ep.append(np.linalg.norm(pd - eta[:3]))
        eth.append(out.theta_a - eta[4])
        eps.append(out.psi_a - eta[5])
        nu = np.array(out.nu_c)
        eta = eta + dt * (jacobian(eta) @ nu)
    return np.array(ts), np.array(ep), np.array(eth), np.array(eps), out


@pytest.mark.parametrize("sigma", [1, -1])
def test_vfo_aligns_and_position_error_decays_like_exp_minus_kp_t(sigma: int) -> None:
    eta0 = [-2.0, -1.0, 1.0, 0.3, 0.2, 1.0 if sigma == 1 else 1.0 + math.pi]
    ts, ep, eth, eps, _ = _kinematic_run(sigma, eta0)
    # orientation errors vanish (like e^{−k_a t})
    late = ts >= 5.0
    assert np.abs(eth[late]).max() < 5e-4
    assert np.abs(eps[late]).max() < 5e-4
    # once aligned, ė_p = −k_p e_p: the log-slope of ‖e_p‖ is −k_p
    i1, i2 = np.searchsorted(ts, [5.0, 9.0])
    rate = (math.log(ep[i2]) - math.log(ep[i1])) / (ts[i2] - ts[i1])
    assert rate == pytest.approx(-VFO_SIM.k_p, rel=0.02)
