"""Compiled cores of the vehicle model: Euler-angle kinematics and the 6-DOF rigid-body plant.

Kinematics (paper eq. 2-4, spec §1): η̇ = J(η)ν with J = blkdiag(R(φ, θ, ψ), T(φ, θ)), ZYX Euler angles,
{G} = NED. The inverse is J⁻¹ = blkdiag(Rᵀ, T⁻¹) with the closed form
T⁻¹ = [[1, 0, −sθ], [0, cφ, sφcθ], [0, −sφ, cφcθ]] (spec §1, exact algebra).

Plant (spec §2, Fossen's standard equations; paper eq. 5 in the form ν̇ = f + Bτ):

    M ν̇ + C(ν)ν + D(ν)ν + g(η) = S_act τ + τ_dist,      η̇ = J(η)ν

with C from a₁ = M₁₁ν₁ + M₁₂ν₂, a₂ = M₂₁ν₁ + M₂₂ν₂, C(ν)ν = [−a₁×ν₂, −a₁×ν₁ − a₂×ν₂] (skew, so
νᵀC(ν)ν = 0), D(ν) = diag(d_l) + diag(d_q ⊙ |ν|) and the restoring vector
g(η) = [(W−B)sθ, −(W−B)cθsφ, −(W−B)cθcφ, BG·B·cθsφ, BG·B·sθ, 0] (centre of buoyancy BG above the CG).

These kernels check nothing and never allocate on the hot path: `plant_rhs` and `plant_step_rk4`
read the vehicle from one `PlantModel` record (`velscale.vehicle.RigidBody.kernel_record`), which also
carries their scratch array ``work``. The kernels of the RK4 hot path (`plant_rhs`, the kinematics
parts) are inlined into their compiled callers (``inline="always"``, Numba IR inlining): the same
operations in the same order, so results are bit for bit those of a call, and a 50-s run's plant
costs ≈3.5× less (`benchmarks/bench_fast_runs.py`). Called from Python they behave as before.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from velscale._jit import njit


class PlantModel(NamedTuple):
    """The plant of spec §2 as the compiled kernels read it (`RigidBody.kernel_record`)."""

    M: NDArray[np.float64]  #: (6, 6) M_RB + M_A, kg and kg m²
    M_inv: NDArray[np.float64]  #: (6, 6) M⁻¹
    S_act: NDArray[np.float64]  #: (6, 6) actuation matrix
    d_l: NDArray[np.float64]  #: (6,) linear damping, N s/m and N m s/rad
    d_q: NDArray[np.float64]  #: (6,) quadratic damping, N s²/m² and N m s²/rad²
    W: float  #: weight m g, N
    B_f: float  #: buoyancy, N
    BG: float  #: centre of buoyancy above the CG, m
    work: NDArray[
        np.float64
    ]  #: (8, 6) scratch of `plant_rhs` / `plant_step_rk4` (one loop at a time)


class Attitude(NamedTuple):
    """The sines and cosines of φ, θ, ψ (`attitude`): what J(η), J⁻¹(η) and g(η) read of η[3:6].

    A kernel that applies several of them at one η computes this once and passes it on.
    """

    sf: float  #: sin φ
    cf: float  #: cos φ
    st: float  #: sin θ
    ct: float  #: cos θ
    sp: float  #: sin ψ
    cp: float  #: cos ψ


@njit(inline="always")
def attitude(eta):
    """The `Attitude` (sin, cos of φ, θ, ψ) of the configuration `eta` (6,)."""
    return Attitude(
        math.sin(eta[3]), math.cos(eta[3]), math.sin(eta[4]), math.cos(eta[4]),
        math.sin(eta[5]), math.cos(eta[5]),
    )  # fmt: skip


@njit
def rotation_matrix(phi, theta, psi):
    """R(φ, θ, ψ) (paper eq. 3): maps body-frame vectors to {G}; a new (3, 3) array."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    R = np.empty((3, 3))
    R[0, 0] = cp * ct
    R[0, 1] = cp * sf * st - cf * sp
    R[0, 2] = cp * cf * st + sf * sp
    R[1, 0] = sp * ct
    R[1, 1] = sp * sf * st + cf * cp
    R[1, 2] = sp * cf * st - sf * cp
    R[2, 0] = -st
    R[2, 1] = sf * ct
    R[2, 2] = cf * ct
    return R


@njit
def euler_rate_matrix(phi, theta):
    """T(φ, θ) (paper eq. 4): maps [p, q, r] to [φ̇, θ̇, ψ̇]; a new (3, 3) array (singular at cθ = 0)."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    T = np.empty((3, 3))
    T[0, 0] = 1.0
    T[0, 1] = sf * st / ct
    T[0, 2] = cf * st / ct
    T[1, 0] = 0.0
    T[1, 1] = cf
    T[1, 2] = -sf
    T[2, 0] = 0.0
    T[2, 1] = sf / ct
    T[2, 2] = cf / ct
    return T


@njit
def euler_rate_matrix_inv(phi, theta):
    """T⁻¹(φ, θ) = [[1, 0, −sθ], [0, cφ, sφcθ], [0, −sφ, cφcθ]] (spec §1); a new (3, 3) array."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    Ti = np.empty((3, 3))
    Ti[0, 0] = 1.0
    Ti[0, 1] = 0.0
    Ti[0, 2] = -st
    Ti[1, 0] = 0.0
    Ti[1, 1] = cf
    Ti[1, 2] = sf * ct
    Ti[2, 0] = 0.0
    Ti[2, 1] = -sf
    Ti[2, 2] = cf * ct
    return Ti


@njit(inline="always")
def rotate_body_to_global3(sf, cf, st, ct, sp, cp, u, v, w):
    """R(φ, θ, ψ)[u, v, w] (paper eq. 3) from the sines and cosines of φ, θ, ψ; returns (x, y, z)."""
    x = cp * ct * u + (cp * sf * st - cf * sp) * v + (cp * cf * st + sf * sp) * w
    y = sp * ct * u + (sp * sf * st + cf * cp) * v + (sp * cf * st - sf * cp) * w
    z = -st * u + sf * ct * v + cf * ct * w
    return x, y, z


@njit(inline="always")
def euler_rates_to_body(sf, cf, st, ct, dphi, dtheta, dpsi):
    """T⁻¹(φ, θ)[φ̇, θ̇, ψ̇] = [p, q, r] (spec §1) from the sines and cosines of φ, θ; a tuple."""
    p = dphi - st * dpsi
    q = cf * dtheta + sf * ct * dpsi
    r = -sf * dtheta + cf * ct * dpsi
    return p, q, r


@njit(inline="always")
def body_rates_to_euler(sf, cf, st, ct, p, q, r):
    """T(φ, θ)[p, q, r] = [φ̇, θ̇, ψ̇] (paper eq. 4) from the sines and cosines of φ, θ; a tuple."""
    tt = st / ct
    return p + sf * tt * q + cf * tt * r, cf * q - sf * r, (sf * q + cf * r) / ct


@njit(inline="always")
def body_to_global_at(a, nu, out):
    """out = J(η)ν (paper eq. 2) at the `Attitude` `a` of η. `out` must not alias `nu`."""
    sf, cf, st, ct, sp, cp = a.sf, a.cf, a.st, a.ct, a.sp, a.cp
    out[0], out[1], out[2] = rotate_body_to_global3(sf, cf, st, ct, sp, cp, nu[0], nu[1], nu[2])
    out[3], out[4], out[5] = body_rates_to_euler(sf, cf, st, ct, nu[3], nu[4], nu[5])


@njit(inline="always")
def body_to_global(eta, nu, out):
    """out = J(η)ν (paper eq. 2): [R ν₁, T ν₂]. `out` must not alias `nu`."""
    body_to_global_at(attitude(eta), nu, out)


@njit(inline="always")
def global_to_body(eta, v, out):
    """out = J⁻¹(η)v = [Rᵀ v₁, T⁻¹ v₂] (spec §1). `out` must not alias `v`."""
    global_to_body_at(attitude(eta), v, out)


@njit(inline="always")
def global_to_body_at(a, v, out):
    """out = J⁻¹(η)v (spec §1) at the `Attitude` `a` of η. `out` must not alias `v`."""
    sf, cf, st, ct, sp, cp = a.sf, a.cf, a.st, a.ct, a.sp, a.cp
    x, y, z, a, b, c = v[0], v[1], v[2], v[3], v[4], v[5]
    out[0] = cp * ct * x + sp * ct * y - st * z
    out[1] = (cp * sf * st - cf * sp) * x + (sp * sf * st + cf * cp) * y + sf * ct * z
    out[2] = (cp * cf * st + sf * sp) * x + (sp * cf * st - sf * cp) * y + cf * ct * z
    out[3], out[4], out[5] = euler_rates_to_body(sf, cf, st, ct, a, b, c)


@njit(inline="always")
def plant_rhs(eta, nu, tau, tau_dist, deta, dnu, plant):
    """deta = J(η)ν (eq. 2), dnu = M⁻¹(S_act τ + τ_dist − C(ν)ν − D(ν)ν − g(η)) (spec §2, eq. 5).

    `plant` is a `PlantModel`; row 7 of ``plant.work`` is the generalised-force accumulator.
    `deta`/`dnu` must not alias inputs.
    """
    M, M_inv, S_act, d_l, d_q = plant.M, plant.M_inv, plant.S_act, plant.d_l, plant.d_q
    W, B_f, BG, work = plant.W, plant.B_f, plant.BG, plant.work
    att = attitude(eta)  # once for J(η) and g(η)
    body_to_global_at(att, nu, deta)
    # a = M ν, split as a₁ (linear) and a₂ (angular) momentum.
    a1x = 0.0
    a1y = 0.0
    a1z = 0.0
    a2x = 0.0
    a2y = 0.0
    a2z = 0.0
    for j in range(6):
        nj = nu[j]
        a1x += M[0, j] * nj
        a1y += M[1, j] * nj
        a1z += M[2, j] * nj
        a2x += M[3, j] * nj
        a2y += M[4, j] * nj
        a2z += M[5, j] * nj
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    f = work[7]
    # −C(ν)ν = [a₁×ν₂, a₁×ν₁ + a₂×ν₂]
    f[0] = a1y * r - a1z * q
    f[1] = a1z * p - a1x * r
    f[2] = a1x * q - a1y * p
    f[3] = a1y * w - a1z * v + a2y * r - a2z * q
    f[4] = a1z * u - a1x * w + a2z * p - a2x * r
    f[5] = a1x * v - a1y * u + a2x * q - a2y * p
    # − D(ν)ν + τ_dist + S_act τ
    for i in range(6):
        ni = nu[i]
        acc = f[i] - (d_l[i] + d_q[i] * abs(ni)) * ni + tau_dist[i]
        for j in range(6):
            acc += S_act[i, j] * tau[j]
        f[i] = acc
    # − g(η)
    sf, cf, st, ct = att.sf, att.cf, att.st, att.ct
    wb = W - B_f
    f[0] -= wb * st
    f[1] += wb * ct * sf
    f[2] += wb * ct * cf
    f[3] -= BG * B_f * ct * sf
    f[4] -= BG * B_f * st
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += M_inv[i, j] * f[j]
        dnu[i] = acc


@njit
def plant_step_rk4(eta, nu, tau, tau_dist, dt, n_sub, plant):
    """Advance `eta`, `nu` in place over `dt` with classic RK4, `n_sub` equal substeps, τ held (spec §2, §9).

    Rows 0-5 of ``plant.work`` hold the stage state and derivatives; row 7 is used by `plant_rhs`.
    """
    work = plant.work
    h = dt / n_sub
    e_t = work[0]
    n_t = work[1]
    de = work[2]
    dn = work[3]
    acc_e = work[4]
    acc_n = work[5]
    for _ in range(n_sub):
        # stage 1
        plant_rhs(eta, nu, tau, tau_dist, de, dn, plant)
        for i in range(6):
            acc_e[i] = de[i]
            acc_n[i] = dn[i]
            e_t[i] = eta[i] + 0.5 * h * de[i]
            n_t[i] = nu[i] + 0.5 * h * dn[i]
        # stage 2
        plant_rhs(e_t, n_t, tau, tau_dist, de, dn, plant)
        for i in range(6):
            acc_e[i] += 2.0 * de[i]
            acc_n[i] += 2.0 * dn[i]
            e_t[i] = eta[i] + 0.5 * h * de[i]
            n_t[i] = nu[i] + 0.5 * h * dn[i]
        # stage 3
        plant_rhs(e_t, n_t, tau, tau_dist, de, dn, plant)
        for i in range(6):
            acc_e[i] += 2.0 * de[i]
            acc_n[i] += 2.0 * dn[i]
            e_t[i] = eta[i] + h * de[i]
            n_t[i] = nu[i] + h * dn[i]
        # stage 4
        plant_rhs(e_t, n_t, tau, tau_dist, de, dn, plant)
        for i in range(6):
            eta[i] += h / 6.0 * (acc_e[i] + de[i])
            nu[i] += h / 6.0 * (acc_n[i] + dn[i])
