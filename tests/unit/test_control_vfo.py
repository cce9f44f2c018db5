"""The 3D VFO kinematic controller [reconstructed, spec §4]: hand values, guards, Atan2c, convergence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from velscale.control import VFO_SIM, VFOController, VFOGains
from velscale.control import _kernels as K
from velscale.control._records import Reference, VFOState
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


def _vfo_raw(eta, nu_hat, pd, dpd, ddpd, sigma: int, prev=None):  # type: ignore[no-untyped-def]
    """One `vfo_core` call with k_p = 1.3 (not 1, so that k_p errors show) and optional (ψ_a, θ_a)."""
    mem = (0.0, 0.0, 0.0) if prev is None else (prev[0], prev[1], 1.0)
    vfo = VFOState(1.3, 2.0, 2.0, float(sigma), 1.3, 1e-6, *(np.array([m]) for m in mem))
    nu_c = np.zeros(6)
    g = K.vfo_core(eta, nu_hat, Reference(pd, dpd, ddpd), vfo, nu_c)
    # aux = [θ_a, ψ_a, θ̇_a, ψ̇_a, ‖h‖, ρ, u_c, flags]
    aux = np.array([g.theta_a, g.psi_a, g.dtheta_a, g.dpsi_a, g.h_norm, g.rho, g.u_c, g.flags])
    return nu_c, aux


def _along(case, t: float, prev=None):  # type: ignore[no-untyped-def]
    """`vfo_core` at time t of a case: p(t) = p₀ + t·v, p_d(t) = A sin(wt + φ) + Bt."""
    eta, nu_hat, v, A, B, w, ph, sigma = case
    e = eta.copy()
    e[:3] += t * v
    pd = A * np.sin(w * t + ph) + B * t
    dpd = A * w * np.cos(w * t + ph) + B
    ddpd = -A * w * w * np.sin(w * t + ph)
    return _vfo_raw(e, nu_hat, pd, dpd, ddpd, sigma, prev)


@pytest.mark.parametrize("sigma", [1, -1])
def test_closed_form_rates_match_central_differences(sigma: int) -> None:
    # h(t) = k_p(p_d(t) − p(t)) + ṗ_d(t) along a smooth random reference, with p(t) = p₀ + t·Rν̂₁
    # (so ṗ = R(η)ν̂₁ exactly as in ḣ): θ̇_a, ψ̇_a of spec §4.2 against d/dt of θ_a(t), ψ_a(t)
    rng = np.random.default_rng(7 if sigma == 1 else 8)
    checked = 0
    for _ in range(40):
        eta = np.concatenate([rng.normal(size=3), rng.uniform(-1, 1, 2), rng.uniform(-4, 4, 1)])
        nu_hat = rng.normal(size=6)
        v = jacobian(eta)[:3, :3] @ nu_hat[:3]
        A, B = rng.normal(size=3), rng.normal(size=3)
        w, ph = rng.uniform(0.2, 2.0, 3), rng.uniform(0.0, 6.0, 3)
        case = (eta, nu_hat, v, A, B, w, ph, sigma)
        _, aux = _along(case, 0.0)
        if aux[7] != 0.0:  # a guard is active: no closed-form rates to check
            continue
        prev = (aux[1], aux[0])
        d = 1e-5
        _, ap = _along(case, d, prev)
        _, am = _along(case, -d, prev)
        assert (ap[1] - am[1]) / (2 * d) == pytest.approx(aux[3], rel=1e-6, abs=1e-9)
        assert (ap[0] - am[0]) / (2 * d) == pytest.approx(aux[2], rel=1e-6, abs=1e-9)
        # x^B(θ_a, ψ_a) points along σh (spec §4.2)
        h = 1.3 * (A * np.sin(ph) - eta[:3]) + A * w * np.cos(ph) + B
        xb = [math.cos(aux[1]) * math.cos(aux[0]), math.sin(aux[1]) * math.cos(aux[0]),
              -math.sin(aux[0])]  # fmt: skip
        np.testing.assert_allclose(xb, sigma * h / np.linalg.norm(h), atol=1e-12)
        checked += 1
    assert checked >= 30


def test_vertical_h_branch_zeroes_both_rates_below_the_clamp() -> None:
    # Notes of velscale.control.vfo: a small, almost vertical h (ρ < ε_ρ ≈ 1e-6) with |θ_a| < θ_max:
    # ψ_a is held and θ̇_a = 0 too (the spec names only ψ̇_a); θ_a itself is exact
    h = np.array([0.6e-6, 0.0, -2e-6])  # ‖h‖ ≈ 2.1e-6 > ε_h, ρ = 0.6e-6 < 1e-6 + 1e-3‖h‖
    _, aux = _vfo_raw(Z6, Z6, h / 1.3, Z3, np.array([0.3, -0.2, 0.5]), 1, prev=(0.4, 0.0))
    assert int(aux[7]) == K.FLAG_PSI_HELD  # not clamped
    assert aux[0] == pytest.approx(math.atan2(2e-6, 0.6e-6), rel=1e-6)
    assert abs(aux[0]) < 1.3
    assert aux[1] == 0.4
    assert aux[2] == 0.0
    assert aux[3] == 0.0


def test_theta_at_the_guard_is_a_singularity_error_and_sigma_must_be_a_scalar() -> None:
    from velscale.errors import SingularityError

    v = _vfo()
    with pytest.raises(SingularityError, match=r"eta\[4\]: theta = 1\.56 rad"):
        v.step(0.0, [0, 0, 0, 0, 1.56, 0], Z6, Z3, Z3, Z3)
    with pytest.raises(ValidationError, match="sigma"):
        VFOController(sigma=np.array([1]))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="sigma"):
        VFOController(sigma=True)
    assert VFOController(sigma=np.int64(-1)).sigma == -1  # type: ignore[arg-type]
