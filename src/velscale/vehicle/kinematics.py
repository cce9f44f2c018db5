"""Euler-angle kinematics of a rigid body in 3D (paper eq. 1-4, spec §1), checked NumPy wrappers.

η = [x, y, z, φ, θ, ψ] (position in {G} = NED, m; ZYX Euler angles, rad), ν = [u, v, w, p, q, r]
(body-frame velocities, m/s and rad/s). The kinematics is η̇ = J(η)ν with
J(η) = blkdiag(R(φ, θ, ψ), T(φ, θ)) (eq. 2-4) and J⁻¹ = blkdiag(Rᵀ, T⁻¹) (spec §1).

T and T⁻¹·(anything that divides by cθ) are singular at θ = ±π/2 (paper Remark 1). The public functions
raise `velscale.errors.SingularityError` when |θ| ≥ `THETA_GUARD` for every matrix that contains 1/cθ
(T and J); R, T⁻¹ and J⁻¹ are regular everywhere but are guarded the same way so that a configuration
outside the domain of eq. 1 never passes silently. The compiled cores live in
`velscale.vehicle._kernels` and are what the simulator calls.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from velscale._validate import FloatArray, finite_array, finite_scalar
from velscale.errors import SingularityError, ValidationError
from velscale.vehicle import _kernels as _k

#: |θ| at or above this value (rad, = π/2 − 0.02, i.e. 88.85°, cθ ≈ 0.02) is treated as the
#: singularity of T(φ, θ) (paper Remark 1). The simulator stops at the same guard.
THETA_GUARD: float = math.pi / 2.0 - 0.02


def _check_theta(theta: float, field: str | None = None) -> None:
    """Raise `SingularityError` unless |θ| < `THETA_GUARD`; `field` names the configuration (η[4])."""
    if not abs(theta) < THETA_GUARD:
        where = f"{field}[4]: " if field else ""
        raise SingularityError(
            f"{where}theta = {theta!r} rad ({math.degrees(theta):.3f} deg): |theta| must be < "
            f"THETA_GUARD = {THETA_GUARD:.6f} rad; the Euler-rate matrix T(phi, theta) is singular "
            "at +-pi/2 (paper Remark 1)"
        )


def _vec6(name: str, value: Any, unit: str) -> FloatArray:
    """A finite float64 array of shape exactly (6,) (a (1, 6) or (k, 6) batch is rejected)."""
    try:
        shape = np.shape(value)
    except (TypeError, ValueError):  # ragged nesting: let finite_array report it
        shape = None
    if shape is not None and shape != (6,):
        raise ValidationError(f"{name} must have shape (6,), got {shape}")
    arr = finite_array(name, value, unit=unit)
    if arr.shape != (6,):
        raise ValidationError(f"{name} must have shape (6,), got {arr.shape}")
    return arr


def _eta(eta: Any, name: str = "eta") -> FloatArray:
    arr = _vec6(name, eta, "m, rad")
    _check_theta(float(arr[4]), name)
    return arr


def rotation_matrix(phi: float, theta: float, psi: float) -> FloatArray:
    """Rotation matrix R_GB(φ, θ, ψ) from {B} to {G} (paper eq. 3, ZYX Euler angles).

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch and yaw, rad; |θ| < `THETA_GUARD`.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        Orthogonal matrix, det = +1.

    Raises
    ------
    SingularityError
        When |θ| ≥ `THETA_GUARD` (outside the domain of eq. 1).
    """
    f = finite_scalar("phi", phi, unit="rad")
    t = finite_scalar("theta", theta, unit="rad")
    p = finite_scalar("psi", psi, unit="rad")
    _check_theta(t)
    return np.asarray(_k.rotation_matrix(f, t, p))


def euler_rate_matrix(phi: float, theta: float) -> FloatArray:
    """Euler-rate matrix T(φ, θ) with [φ̇, θ̇, ψ̇] = T [p, q, r] (paper eq. 4).

    Parameters
    ----------
    phi, theta : float
        Roll and pitch, rad; |θ| < `THETA_GUARD`.

    Returns
    -------
    numpy.ndarray, shape (3, 3)

    Raises
    ------
    SingularityError
        When |θ| ≥ `THETA_GUARD` (T is singular at θ = ±π/2, paper Remark 1).
    """
    f = finite_scalar("phi", phi, unit="rad")
    t = finite_scalar("theta", theta, unit="rad")
    _check_theta(t)
    return np.asarray(_k.euler_rate_matrix(f, t))


def euler_rate_matrix_inv(phi: float, theta: float) -> FloatArray:
    """Inverse T⁻¹(φ, θ) = [[1, 0, −sθ], [0, cφ, sφcθ], [0, −sφ, cφcθ]] (spec §1).

    T⁻¹ itself is regular at θ = ±π/2, but an angle outside the domain of eq. 1 is refused as in
    `euler_rate_matrix` (module notes).

    Parameters
    ----------
    phi, theta : float
        Roll and pitch, rad; |θ| < `THETA_GUARD`.

    Returns
    -------
    numpy.ndarray, shape (3, 3)

    Raises
    ------
    SingularityError
        When |θ| ≥ `THETA_GUARD`.
    """
    f = finite_scalar("phi", phi, unit="rad")
    t = finite_scalar("theta", theta, unit="rad")
    _check_theta(t)
    return np.asarray(_k.euler_rate_matrix_inv(f, t))


def _block_diagonal(upper: FloatArray, lower: FloatArray) -> FloatArray:
    """blkdiag(upper, lower) of two (3, 3) blocks, a new (6, 6) array."""
    out = np.zeros((6, 6))
    out[:3, :3] = upper
    out[3:, 3:] = lower
    return out


def jacobian(eta: Any) -> FloatArray:
    """J(η) = blkdiag(R(φ, θ, ψ), T(φ, θ)) with η̇ = J(η)ν (paper eq. 2).

    Parameters
    ----------
    eta : array_like, shape (6,)
        Configuration [x, y, z, φ, θ, ψ], m and rad.

    Returns
    -------
    numpy.ndarray, shape (6, 6)

    Raises
    ------
    SingularityError
        When |θ| ≥ `THETA_GUARD` (paper Remark 1).
    ValidationError
        When `eta` is not a finite 6-vector.
    """
    e = _eta(eta)
    return _block_diagonal(_k.rotation_matrix(e[3], e[4], e[5]), _k.euler_rate_matrix(e[3], e[4]))


def jacobian_inv(eta: Any) -> FloatArray:
    """J⁻¹(η) = blkdiag(Rᵀ, T⁻¹) (spec §1), so that ν = J⁻¹(η) η̇.

    J⁻¹ itself is regular at θ = ±π/2, but a configuration outside the domain of eq. 1 is refused as
    in `jacobian` (module notes).

    Parameters
    ----------
    eta : array_like, shape (6,)
        Configuration [x, y, z, φ, θ, ψ], m and rad.

    Returns
    -------
    numpy.ndarray, shape (6, 6)

    Raises
    ------
    SingularityError
        When |θ| ≥ `THETA_GUARD` (paper Remark 1).
    ValidationError
        When `eta` is not a finite 6-vector.
    """
    e = _eta(eta)
    R = _k.rotation_matrix(e[3], e[4], e[5])
    return _block_diagonal(R.T, _k.euler_rate_matrix_inv(e[3], e[4]))


def body_axis(theta: float, psi: float) -> FloatArray:
    """x^B expressed in {G}: R e₁ = [cψcθ, sψcθ, −sθ] (spec §1; independent of φ).

    Parameters
    ----------
    theta, psi : float
        Pitch and yaw, rad.

    Returns
    -------
    numpy.ndarray, shape (3,)
        Unit vector.
    """
    t = finite_scalar("theta", theta, unit="rad")
    p = finite_scalar("psi", psi, unit="rad")
    return np.array(_k.rotation_matrix(0.0, t, p)[:, 0])  # column 0 of eq. 3
