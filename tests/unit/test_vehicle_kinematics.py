"""Kinematics J(η) (paper eq. 2-4) and its inverse (spec §1): hand values, identities, singularity guard."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from velscale.errors import SingularityError, ValidationError
from velscale.vehicle import (
    THETA_GUARD,
    body_axis,
    euler_rate_matrix,
    euler_rate_matrix_inv,
    jacobian,
    jacobian_inv,
    rotation_matrix,
)
from velscale.vehicle import _kernels as VK

S2 = math.sqrt(2.0) / 2.0
S3 = math.sqrt(3.0)


def test_rotation_yaw_quarter_turn_by_hand() -> None:
    # ψ = π/2: body x points along global y, body y along global −x (eq. 3)
    R = rotation_matrix(0.0, 0.0, math.pi / 2)
    np.testing.assert_allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


def test_rotation_pitch_45_by_hand() -> None:
    R = rotation_matrix(0.0, math.pi / 4, 0.0)
    np.testing.assert_allclose(R, [[S2, 0, S2], [0, 1, 0], [-S2, 0, S2]], atol=1e-15)


def test_euler_rate_matrix_by_hand() -> None:
    # φ = π/6, θ = π/3: sφ = 1/2, cφ = √3/2, tθ = √3, cθ = 1/2 (eq. 4)
    T = euler_rate_matrix(math.pi / 6, math.pi / 3)
    np.testing.assert_allclose(
        T, [[1, S3 / 2, 1.5], [0, S3 / 2, -0.5], [0, 1.0, S3]], rtol=1e-14, atol=1e-15
    )
    Ti = euler_rate_matrix_inv(math.pi / 6, math.pi / 3)
    # T⁻¹ = [[1, 0, −sθ], [0, cφ, sφcθ], [0, −sφ, cφcθ]] (spec §1)
    np.testing.assert_allclose(
        Ti, [[1, 0, -S3 / 2], [0, S3 / 2, 0.25], [0, -0.5, S3 / 4]], rtol=1e-14, atol=1e-15
    )
    np.testing.assert_allclose(T @ Ti, np.eye(3), atol=1e-14)


def test_jacobian_blocks_by_hand() -> None:
    eta = [1.0, 2.0, 3.0, 0.0, math.pi / 4, 0.0]
    J = jacobian(eta)
    np.testing.assert_allclose(J[:3, :3], [[S2, 0, S2], [0, 1, 0], [-S2, 0, S2]], atol=1e-15)
    np.testing.assert_allclose(J[3:, 3:], [[1, 0, 1], [0, 1, 0], [0, 0, math.sqrt(2)]], atol=1e-14)
    assert not J[:3, 3:].any()
    assert not J[3:, :3].any()
    Ji = jacobian_inv(eta)
    np.testing.assert_allclose(Ji[3:, 3:], [[1, 0, -S2], [0, 1, 0], [0, 0, S2]], atol=1e-15)


def test_j_times_j_inv_is_identity_and_r_is_a_rotation() -> None:
    rng = np.random.default_rng(1)
    for _ in range(50):
        eta = np.concatenate([rng.normal(size=3), rng.uniform(-3, 3, 1), rng.uniform(-1.5, 1.5, 1),
                              rng.uniform(-10, 10, 1)])  # fmt: skip
        J, Ji = jacobian(eta), jacobian_inv(eta)
        np.testing.assert_allclose(J @ Ji, np.eye(6), atol=1e-12)
        np.testing.assert_allclose(Ji @ J, np.eye(6), atol=1e-12)
        R = J[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-13)
        # x^B = R e1 does not depend on φ (spec §1)
        np.testing.assert_allclose(R[:, 0], body_axis(eta[4], eta[5]), atol=1e-15)


def test_compiled_transforms_match_the_matrices() -> None:
    rng = np.random.default_rng(2)
    eta = np.array([0.1, -0.2, 0.3, 0.4, -0.7, 2.5])
    nu = rng.normal(size=6)
    out = np.empty(6)
    VK.body_to_global(eta, nu, out)
    np.testing.assert_allclose(out, jacobian(eta) @ nu, rtol=1e-14, atol=1e-14)
    back = np.empty(6)
    VK.global_to_body(eta, out, back)
    np.testing.assert_allclose(back, nu, rtol=1e-13, atol=1e-13)


def test_maps_at_an_attitude_are_the_maps_at_eta_bit_for_bit() -> None:
    # the *_at kernels take the sines and cosines once (issue 10, fast runs); same results exactly
    rng = np.random.default_rng(3)
    for _ in range(20):
        eta = rng.uniform(-1.2, 1.2, size=6)
        v = rng.normal(size=6)
        a = VK.attitude(eta)
        assert a == (math.sin(eta[3]), math.cos(eta[3]), math.sin(eta[4]), math.cos(eta[4]),
                     math.sin(eta[5]), math.cos(eta[5]))  # fmt: skip
        x, y = np.empty(6), np.empty(6)
        VK.body_to_global(eta, v, x)
        VK.body_to_global_at(a, v, y)
        assert np.array_equal(x, y)
        VK.global_to_body(eta, v, x)
        VK.global_to_body_at(a, v, y)
        assert np.array_equal(x, y)
        np.testing.assert_allclose(x, jacobian_inv(eta) @ v, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("theta", [math.pi / 2, -math.pi / 2, THETA_GUARD, -THETA_GUARD, 2.0])
def test_singularity_error_at_the_guard(theta: float) -> None:
    eta = [0.0, 0.0, 0.0, 0.1, theta, 0.0]
    for fn in (jacobian, jacobian_inv):
        with pytest.raises(SingularityError, match=r"theta = .*THETA_GUARD"):
            fn(eta)
    with pytest.raises(SingularityError, match="Remark 1"):
        euler_rate_matrix(0.0, theta)


def test_just_below_the_guard_is_fine() -> None:
    theta = THETA_GUARD * (1 - 1e-9)
    J = jacobian([0, 0, 0, 0, theta, 0])
    assert np.isfinite(J).all()
    assert 1.5 < THETA_GUARD < math.pi / 2


def test_bad_eta_is_a_validation_error() -> None:
    with pytest.raises(ValidationError, match=r"eta\[2\].*must be finite"):
        jacobian([0, 0, float("nan"), 0, 0, 0])
    with pytest.raises(ValidationError, match="shape"):
        jacobian([0, 0, 0])


@pytest.mark.parametrize("shape", [(2, 6), (1, 6), (6, 1), (3,)])
def test_eta_must_be_exactly_a_6_vector(shape: tuple[int, ...]) -> None:
    bad = np.zeros(shape)
    pretty = str(shape)
    for fn in (jacobian, jacobian_inv):
        with pytest.raises(
            ValidationError, match=rf"eta must have shape \(6,\), got {re.escape(pretty)}"
        ):
            fn(bad)


def test_singularity_message_names_the_field() -> None:
    with pytest.raises(SingularityError, match=r"eta\[4\]: theta = 1\.6 rad .*THETA_GUARD = 1\.55"):
        jacobian([0, 0, 0, 0, 1.6, 0])


def test_body_axis_is_column_0_of_r_by_hand() -> None:
    # θ = π/6, ψ = π/3: x^B = [cψcθ, sψcθ, −sθ] = [√3/4, 3/4, −1/2]
    np.testing.assert_allclose(
        body_axis(math.pi / 6, math.pi / 3), [S3 / 4, 0.75, -0.5], rtol=1e-15, atol=1e-15
    )
