"""The 6-DOF plant of spec §2, the presets and the RK4 integrator."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from velscale.errors import SingularityError, ValidationError
from velscale.vehicle import AIRSHIP, SIM, THETA_GUARD, RigidBody, airship, lamb_factors
from velscale.vehicle import _kernels as VK


def _run(body: RigidBody, eta0, nu0, T: float, dt: float = 0.01, n_sub: int = 5, tau=None):  # type: ignore[no-untyped-def]
    """Integrate with the compiled RK4, τ held; returns the states at the control samples."""
    eta = np.array(eta0, dtype=float)
    nu = np.array(nu0, dtype=float)
    tau = np.zeros(6) if tau is None else np.asarray(tau, dtype=float)
    args = body.kernel_record()
    n = round(T / dt)
    out_eta = np.empty((n + 1, 6))
    out_nu = np.empty((n + 1, 6))
    out_eta[0], out_nu[0] = eta, nu
    d = np.zeros(6)
    for k in range(n):
        VK.plant_step_rk4(eta, nu, tau, d, dt, n_sub, args)
        out_eta[k + 1], out_nu[k + 1] = eta, nu
    return out_eta, out_nu


# ----------------------------------------------------------------------------- presets
def test_lamb_factors_match_the_spec_numbers() -> None:
    k1, k2, kp = lamb_factors(1.1, 0.45)  # L = 2.2 m, D = 0.9 m (spec §2 AIR)
    assert k1 == pytest.approx(0.161, abs=5e-4)
    assert k2 == pytest.approx(0.756, abs=5e-4)
    assert kp == pytest.approx(0.353, abs=5e-4)


def test_lamb_factors_sphere_and_slender_limits() -> None:
    # sphere: k1 = k2 = 1/2, k' = 0; slender body: k1 → 0, k2 → 1
    k1, k2, kp = lamb_factors(1.0, 1.0 - 1e-4)
    assert k1 == pytest.approx(0.5, abs=1e-3)
    assert k2 == pytest.approx(0.5, abs=1e-3)
    assert kp == pytest.approx(0.0, abs=1e-3)
    k1, k2, _ = lamb_factors(1.0, 0.01)
    assert k1 < 0.01
    assert k2 > 0.99
    with pytest.raises(ValidationError, match="prolate"):
        lamb_factors(1.0, 2.0)


def test_airship_preset_matches_the_spec() -> None:
    vol = math.pi / 6 * 2.2 * 0.9**2
    assert vol == pytest.approx(0.933, abs=1e-3)
    assert AIRSHIP.m == pytest.approx(1.12, abs=5e-3)
    assert AIRSHIP.B_f == pytest.approx(10.98, abs=0.02)
    assert AIRSHIP.neutrally_buoyant
    np.testing.assert_allclose(
        np.diag(AIRSHIP.M_A), [0.180, 0.847, 0.847, 0.0, 0.112, 0.112], atol=1.5e-3
    )
    np.testing.assert_array_equal(np.diag(AIRSHIP.S_act), [1, 0, 1, 0, 1, 1])
    np.testing.assert_array_equal(np.diag(airship(actuate_roll=True).S_act), [1, 0, 1, 1, 1, 1])
    assert AIRSHIP.BG == 0.15


def test_sim_preset_and_derived_matrices() -> None:
    assert SIM.m == 5.0
    assert SIM.neutrally_buoyant
    assert math.isclose(SIM.W, 49.05)
    np.testing.assert_allclose(np.diag(SIM.M), [5.5, 9, 9, 0.4, 3, 3])
    np.testing.assert_allclose(SIM.M @ SIM.M_inv, np.eye(6), atol=1e-14)
    np.testing.assert_allclose(SIM.nominal_input_matrix(), np.diag(1 / np.diag(SIM.M)))
    np.testing.assert_allclose(SIM.nominal_input_matrix(0.7), np.diag(1 / (0.7 * np.diag(SIM.M))))
    # the presets' arrays are read-only, the record frozen
    assert not SIM.M_A.flags.writeable
    assert not SIM.M.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        SIM.d_l[0] = 1.0
    with pytest.raises(AttributeError):
        SIM.m = 3.0  # type: ignore[misc]


def test_validation_names_field_index_and_unit() -> None:
    with pytest.raises(ValidationError, match=r"m = -1.0 must be > 0 \(kg\)"):
        SIM.replace(m=-1.0)
    with pytest.raises(ValidationError, match=r"d_q\[2\] = -3.0 must be finite and >= 0"):
        SIM.replace(d_q=[3, 10, -3, 0.5, 3, 3])
    with pytest.raises(ValidationError, match="I_b"):
        SIM.replace(I_b=[0.4, 0.0, 2.0])
    with pytest.raises(ValidationError, match="no parameter"):
        SIM.replace(mass=3.0)
    heavy = SIM.replace(B_f=0.8 * SIM.W)
    assert not heavy.neutrally_buoyant
    assert heavy.m == SIM.m


def test_kernel_record_layout() -> None:
    rec = SIM.kernel_record()
    assert len(rec) == 10
    assert rec.diagonal  # diagonal M, M⁻¹, S_act: the kernels skip the zero products
    np.testing.assert_array_equal(rec.M, SIM.M)
    np.testing.assert_array_equal(rec.M_inv, SIM.M_inv)
    np.testing.assert_array_equal(rec.S_act, SIM.S_act)
    np.testing.assert_array_equal(rec.d_l, SIM.d_l)
    np.testing.assert_array_equal(rec.d_q, SIM.d_q)
    assert rec.W == SIM.W
    assert rec.B_f == SIM.B_f
    assert rec.BG == SIM.BG
    assert rec.work.shape == (8, 6)
    assert rec.work.flags.writeable
    assert rec.M is not SIM.M  # fresh copies


# ----------------------------------------------------------------------------- dynamics
def test_dynamics_hand_cases() -> None:
    # pure surge: u̇ = −(d_l + d_q|u|)u / (m + m_u)  (no Coriolis for a pure translation)
    _, dnu = SIM.dynamics(np.zeros(6), [1.0, 0, 0, 0, 0, 0], np.zeros(6))
    np.testing.assert_allclose(dnu, [-(2 + 3) / 5.5, 0, 0, 0, 0, 0], atol=1e-15)
    # τ_u = 11 N at rest: u̇ = 11/5.5 = 2 m/s²
    _, dnu = SIM.dynamics(np.zeros(6), np.zeros(6), [11.0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(dnu, [2, 0, 0, 0, 0, 0], atol=1e-15)
    # heavier than water, at rest: sinks (z down): ẇ = (W − B)/(m + m_w)
    heavy = SIM.replace(B_f=0.8 * SIM.W)
    _, dnu = heavy.dynamics(np.zeros(6), np.zeros(6), np.zeros(6))
    np.testing.assert_allclose(dnu, [0, 0, 0.2 * SIM.W / 9.0, 0, 0, 0], atol=1e-14)
    # rolled by φ: the righting moment −BG·B·sφ acts on roll
    _, dnu = SIM.dynamics([0, 0, 0, 0.3, 0, 0], np.zeros(6), np.zeros(6))
    assert dnu[3] == pytest.approx(-0.05 * SIM.B_f * math.sin(0.3) / 0.4)
    # unactuated axes of the airship ignore τ
    _, dnu = AIRSHIP.dynamics(np.zeros(6), np.zeros(6), [0, 5.0, 0, 5.0, 0, 0])
    np.testing.assert_allclose(dnu, 0.0, atol=1e-15)
    # the disturbance enters unmapped
    _, dnu = AIRSHIP.dynamics(np.zeros(6), np.zeros(6), np.zeros(6), tau_dist=[0, 1.0, 0, 0, 0, 0])
    assert dnu[1] == pytest.approx(1.0 / AIRSHIP.M[1, 1])


def test_coriolis_does_no_work() -> None:
    # without damping and restoring forces ½νᵀMν is conserved: νᵀ M ν̇ = 0 (C skew, spec §2)
    body = SIM.replace(d_l=np.zeros(6), d_q=np.zeros(6), BG=0.0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        nu = rng.normal(size=6)
        _, dnu = body.dynamics(np.zeros(6), nu, np.zeros(6))
        assert nu @ body.M @ dnu == pytest.approx(0.0, abs=1e-12)


def test_dynamics_checks_theta() -> None:
    with pytest.raises(SingularityError):
        SIM.dynamics([0, 0, 0, 0, math.pi / 2, 0], np.zeros(6), np.zeros(6))


@pytest.mark.parametrize("body", [SIM, AIRSHIP], ids=["SIM", "AIRSHIP"])
def test_at_rest_and_neutral_stays_at_rest(body: RigidBody) -> None:
    eta0 = [1.0, -2.0, 3.0, 0.0, 0.0, 0.7]
    eta, nu = _run(body, eta0, np.zeros(6), T=10.0)
    np.testing.assert_array_equal(eta[-1], eta0)
    np.testing.assert_array_equal(nu[-1], np.zeros(6))


def test_unforced_plant_loses_kinetic_energy_monotonically() -> None:
    body = SIM.replace(BG=0.0)  # g(η) = 0: only damping changes ½νᵀMν
    _, nu = _run(body, np.zeros(6), [1.0, 0.3, -0.2, 0.5, -0.4, 0.8], T=5.0)
    ke = 0.5 * np.einsum("ki,ij,kj->k", nu, body.M, nu)
    assert np.all(np.diff(ke) < 0.0)
    assert ke[-1] < 0.05 * ke[0]


def test_unforced_plant_loses_mechanical_energy_with_righting_moment() -> None:
    # with BG > 0 kinetic energy oscillates with roll/pitch; ½νᵀMν + U(η) still decreases
    eta, nu = _run(SIM, [0, 0, 0, 0.4, -0.3, 0], [0.5, 0.2, 0.1, 1.0, -0.5, 0.3], T=5.0)
    E = np.array(
        [SIM.kinetic_energy(n) + SIM.potential_energy(e) for e, n in zip(eta, nu, strict=True)]
    )
    assert np.all(np.diff(E) <= 1e-12)
    assert E[-1] < 0.5 * E[0]


def test_rk4_converges_at_fourth_order() -> None:
    body = SIM.replace(B_f=0.9 * SIM.W)
    eta0 = [0, 0, 0, 0.3, -0.2, 0.5]
    nu0 = [1.0, 0.2, -0.3, 0.8, -0.6, 1.2]
    tau = [3.0, -1.0, 2.0, 0.2, -0.4, 0.3]

    def final(n_sub: int) -> np.ndarray:
        e, n = body.step_rk4(eta0, nu0, tau, 1.0, n_sub=n_sub)
        return np.concatenate([e, n])

    ref = final(640)
    errs = [np.abs(final(n) - ref).max() for n in (10, 20, 40)]
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(12.0 < r < 20.0 for r in ratios), (errs, ratios)


def test_step_rk4_wrapper_matches_kernel_and_checks_input() -> None:
    e1, n1 = SIM.step_rk4(np.zeros(6), [1, 0, 0, 0, 0, 0.2], np.ones(6), 0.01)
    eta, nu = _run(SIM, np.zeros(6), [1, 0, 0, 0, 0, 0.2], T=0.01, tau=np.ones(6))
    np.testing.assert_array_equal(e1, eta[-1])
    np.testing.assert_array_equal(n1, nu[-1])
    with pytest.raises(ValidationError, match="n_sub"):
        SIM.step_rk4(np.zeros(6), np.zeros(6), np.zeros(6), 0.01, n_sub=0)
    with pytest.raises(ValidationError, match="dt"):
        SIM.step_rk4(np.zeros(6), np.zeros(6), np.zeros(6), -0.01)


def _full_body() -> RigidBody:
    """A body with a full symmetric M_A and I_b (off-diagonal terms), no damping or restoring."""
    rng = np.random.default_rng(11)
    A = rng.normal(size=(6, 6))
    return RigidBody(
        m=5.0,
        I_b=np.array([[0.4, 0.05, -0.02], [0.05, 2.0, 0.1], [-0.02, 0.1, 2.0]]),
        M_A=0.3 * A @ A.T,
        d_l=np.zeros(6),
        d_q=np.zeros(6),
        B_f=5.0 * 9.81,
        BG=0.0,
        S_act=np.ones(6),
    )


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def test_coriolis_with_a_full_mass_matrix_matches_the_explicit_formula() -> None:
    # M ν̇ = −(C(ν) + D(ν))ν − g(η) + S_act τ with C = [[0, −S(a₁)], [−S(a₁), −S(a₂)]] (spec §2),
    # built here from scratch for a full symmetric M, with damping, restoring forces and τ
    base = _full_body()
    body = base.replace(
        d_l=[2.0, 8.0, 8.0, 0.5, 2.0, 2.0], d_q=[3.0, 10.0, 10.0, 0.5, 3.0, 3.0],
        B_f=0.8 * base.W, BG=0.07,
    )  # fmt: skip
    M = body.M
    assert np.abs(M - np.diag(np.diag(M))).max() > 0.1  # really off-diagonal
    rng = np.random.default_rng(12)
    for _ in range(30):
        nu = rng.normal(size=6)
        tau = rng.normal(size=6)
        eta = np.concatenate([rng.normal(size=3), rng.uniform(-1, 1, 3)])
        a1 = M[:3, :3] @ nu[:3] + M[:3, 3:] @ nu[3:]
        a2 = M[3:, :3] @ nu[:3] + M[3:, 3:] @ nu[3:]
        C = np.zeros((6, 6))
        C[:3, 3:] = -_skew(a1)
        C[3:, :3] = -_skew(a1)
        C[3:, 3:] = -_skew(a2)
        D = np.diag(body.d_l) + np.diag(body.d_q * np.abs(nu))
        sf, cf, st, ct = math.sin(eta[3]), math.cos(eta[3]), math.sin(eta[4]), math.cos(eta[4])
        wb, bgb = body.W - body.B_f, body.BG * body.B_f
        g = np.array([wb * st, -wb * ct * sf, -wb * ct * cf, bgb * ct * sf, bgb * st, 0.0])
        _, dnu = body.dynamics(eta, nu, tau)
        np.testing.assert_allclose(M @ dnu, -(C + D) @ nu - g + tau, rtol=1e-12, atol=1e-12)
        assert abs(nu @ C @ nu) < 1e-12  # C does no work
        np.testing.assert_allclose(C + C.T, 0.0, atol=1e-12)  # skew


def test_pitch_restoring_moment_by_hand() -> None:
    # pitched by θ = 0.2 at rest: q̇ = −BG·B_f·sθ / (I_y + I_Aq) = −0.05·49.05·sin 0.2 / 3
    _, dnu = SIM.dynamics([0, 0, 0, 0, 0.2, 0], np.zeros(6), np.zeros(6))
    assert dnu[4] == pytest.approx(-0.05 * 49.05 * math.sin(0.2) / 3.0, rel=1e-14)
    np.testing.assert_allclose(dnu[[0, 1, 2, 3, 5]], 0.0, atol=1e-15)  # neutral: no force


@pytest.mark.parametrize("shape", [(2, 6), (1, 6), (6, 1), (5,)])
def test_plant_inputs_must_be_exactly_6_vectors(shape: tuple[int, ...]) -> None:
    bad, z = np.zeros(shape), np.zeros(6)
    pretty = re.escape(str(shape))
    for name, args in (("eta", (bad, z, z)), ("nu", (z, bad, z)), ("tau", (z, z, bad))):
        with pytest.raises(ValidationError, match=rf"^{name} must have shape \(6,\), got {pretty}"):
            SIM.dynamics(*args)
        with pytest.raises(ValidationError, match=rf"^{name} must have shape \(6,\), got {pretty}"):
            SIM.step_rk4(args[0], args[1], args[2], 0.01)
    with pytest.raises(ValidationError, match=rf"^tau_dist must have shape \(6,\), got {pretty}"):
        SIM.dynamics(z, z, z, tau_dist=bad)
    with pytest.raises(ValidationError, match=rf"^nu must have shape \(6,\), got {pretty}"):
        SIM.kinetic_energy(bad)
    with pytest.raises(ValidationError, match=rf"^eta must have shape \(6,\), got {pretty}"):
        SIM.potential_energy(bad)


@pytest.mark.parametrize("n_sub", [float("nan"), float("inf"), 2.5, True, np.True_, 0, -3, "5"])
def test_step_rk4_rejects_bad_n_sub(n_sub: object) -> None:
    with pytest.raises(ValidationError, match=r"n_sub = .* must be .*integer >= 1"):
        SIM.step_rk4(np.zeros(6), np.zeros(6), np.zeros(6), 0.01, n_sub=n_sub)  # type: ignore[arg-type]


def test_step_rk4_accepts_integral_n_sub() -> None:
    a = SIM.step_rk4(np.zeros(6), [1, 0, 0, 0, 0, 0], np.zeros(6), 0.01, n_sub=5)
    for n in (5.0, np.int64(5)):
        b = SIM.step_rk4(np.zeros(6), [1, 0, 0, 0, 0, 0], np.zeros(6), 0.01, n_sub=n)  # type: ignore[arg-type]
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])


@pytest.mark.parametrize("theta", [math.pi / 2, 1.56, -THETA_GUARD])
def test_step_rk4_checks_theta(theta: float) -> None:
    with pytest.raises(SingularityError, match=r"eta\[4\]: theta = .*THETA_GUARD"):
        SIM.step_rk4([0, 0, 0, 0, theta, 0], [0, 0, 0, 0, 3, 0], np.zeros(6), 1.0)


def test_bg_must_be_nonnegative_and_symmetry_error_names_the_entry() -> None:
    with pytest.raises(ValidationError, match=r"BG = -1\.0 must be >= 0 \(m\)"):
        SIM.replace(BG=-1.0)
    assert SIM.replace(BG=0.0).BG == 0.0
    I_b = [[0.4, 0.05, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]]
    with pytest.raises(ValidationError, match=r"I_b\[0, 1\] = 0\.05 must equal I_b\[1, 0\] = 0\.0"):
        SIM.replace(I_b=I_b)


def test_checked_wrappers_match_the_kernel_called_with_kernel_record() -> None:
    # the wrappers use parameters cached at construction; kernel_record hands out fresh copies
    body = _full_body()
    a, b = body.kernel_record(), body.kernel_record()
    assert a.M is not b.M
    assert a.work is not b.work
    e1 = body.dynamics(np.zeros(6), np.ones(6), np.zeros(6))
    e2 = body.dynamics(np.zeros(6), np.ones(6), np.zeros(6))
    np.testing.assert_array_equal(e1[1], e2[1])
    _, dnu = _kernel_rhs(body, np.ones(6))
    np.testing.assert_array_equal(dnu, e1[1])


def _kernel_rhs(body: RigidBody, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    deta, dnu = np.empty(6), np.empty(6)
    VK.plant_rhs(np.zeros(6), nu, np.zeros(6), np.zeros(6), deta, dnu, body.kernel_record())
    return deta, dnu
