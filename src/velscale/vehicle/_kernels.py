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
operations in the same order, so results are bit for bit those of a call, at a fraction of the
cost of a call (`benchmarks/bench_fast_runs.py`). Called from Python they behave as before.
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
    #: M, M⁻¹ and S_act have only zeros off the diagonal (every preset): `plant_step_rk4` then
    #: skips the products with those zeros (`rk4_diagonal`, bit for bit the full products)
    diagonal: bool = False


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
    f, t, p = eta[3], eta[4], eta[5]  # φ, θ, ψ
    return Attitude(math.sin(f), math.cos(f), math.sin(t), math.cos(t), math.sin(p), math.cos(p))


@njit
def rotation_matrix(phi, theta, psi):
    """R(φ, θ, ψ) (paper eq. 3): maps body-frame vectors to {G}; a new (3, 3) array."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    return np.array(
        (
            (cp * ct, cp * sf * st - cf * sp, cp * cf * st + sf * sp),
            (sp * ct, sp * sf * st + cf * cp, sp * cf * st - sf * cp),
            (-st, sf * ct, cf * ct),
        )
    )


@njit
def euler_rate_matrix(phi, theta):
    """T(φ, θ) (paper eq. 4): maps [p, q, r] to [φ̇, θ̇, ψ̇]; a new (3, 3) array (singular at cθ = 0)."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    return np.array(((1.0, sf * st / ct, cf * st / ct), (0.0, cf, -sf), (0.0, sf / ct, cf / ct)))


@njit
def euler_rate_matrix_inv(phi, theta):
    """T⁻¹(φ, θ) = [[1, 0, −sθ], [0, cφ, sφcθ], [0, −sφ, cφcθ]] (spec §1); a new (3, 3) array."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    return np.array(((1.0, 0.0, -st), (0.0, cf, sf * ct), (0.0, -sf, cf * ct)))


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
def matrix_product(diagonal, A, x, out):
    """out = A x for a (6, 6) `A` and a (6,) `x`: out_i = 0.0 + A_i0 x_0 + … + A_i5 x_5, in order.

    With ``diagonal`` (A has only zeros off its diagonal) and a finite `x`, out_i = 0.0 + A_ii x_i:
    the skipped terms are ±0, and a sum started at 0.0 never changes when ±0 is added (it is never
    −0), so the bits are those of the full sum. A non-finite `x` takes the full sum (0·∞ = NaN).
    `out` must not alias `x`.
    """
    if diagonal:
        finite = True
        for j in range(6):
            finite &= math.isfinite(x[j])
        if finite:
            for i in range(6):
                out[i] = 0.0 + A[i, i] * x[i]
            return
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += A[i, j] * x[j]
        out[i] = acc


@njit(inline="always")
def keep_attitude(eta, a, work):
    """Keep the `Attitude` `a` of `eta` in work rows 6-7 (row 6: φ, θ, ψ; row 7: the sines and
    cosines) for `attitude_of_previous` at the next sample."""
    for i in range(3):
        work[6, i] = eta[3 + i]
    work[7, 0], work[7, 1], work[7, 2] = a.sf, a.cf, a.st
    work[7, 3], work[7, 4], work[7, 5] = a.ct, a.sp, a.cp


@njit(inline="always")
def attitude_of_previous(eta, work):
    """`attitude(eta)`, read from work rows 6-7 when `keep_attitude` kept it for the same angles.

    The kept values are used only when each of φ, θ, ψ equals the kept angle and is not zero: equal
    non-zero floats have the same bits, so the sines and cosines are those `attitude` computes (a
    zero is left out because −0.0 == 0.0 while sin(−0.0) = −0.0; a NaN never equals). Otherwise, as
    after a `reset` (the rows are zeros), they are computed again. Saves the three sin/cos of η_k
    in the observer update of every sample (η_k was the previous sample's η_m).
    """
    kept = True
    for i in range(3):
        v = eta[3 + i]
        kept &= (v == work[6, i]) & (v != 0.0)
    if kept:
        w = work[7]
        return Attitude(w[0], w[1], w[2], w[3], w[4], w[5])
    return attitude(eta)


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


def is_diagonal(*matrices: NDArray[np.float64]) -> bool:
    """True when every square matrix has only zeros (±0) off its diagonal (`PlantModel.diagonal`)."""
    return all(not np.any(m - np.diag(np.diag(m))) for m in matrices)


@njit(inline="always")
def _diagonal_times(A, x):
    """A x of a diagonal (6, 6) `A` and a 6-tuple `x` as `matrix_product` sums it: 0.0 + A_ii x_i."""
    return (
        0.0 + A[0, 0] * x[0],
        0.0 + A[1, 1] * x[1],
        0.0 + A[2, 2] * x[2],
        0.0 + A[3, 3] * x[3],
        0.0 + A[4, 4] * x[4],
        0.0 + A[5, 5] * x[5],
    )


@njit(inline="always")
def rhs_diagonal(e, n, tau, tau_dist, plant):
    """`plant_rhs` (eq. 2 and 5, spec §2) for diagonal M, M⁻¹, S_act: (η̇, ν̇) as two 6-tuples.

    `e`, `n` are η, ν as 6-tuples. The same operations in the same order as `plant_rhs`, without the
    products with the zero entries: for finite operands those are ±0, and a sum started at 0.0
    (``acc = 0.0; acc += A[i, j] x_j``, as M ν and M⁻¹ f are) never changes when ±0 is added, so
    a₁, a₂ and ν̇ are bit for bit those of `plant_rhs`; the force f_i (S_act τ added the same way,
    but not started at 0.0) can differ only in the sign of a zero, which 0.0 + M⁻¹_ii f_i removes.
    A non-finite operand (0·∞ = NaN in the full products) is left to the caller (`rk4_diagonal`).
    """
    M, M_inv, S, d_l, d_q = plant.M, plant.M_inv, plant.S_act, plant.d_l, plant.d_q
    u, v, w, p, q, r = n
    att = attitude(e)
    sf, cf, st, ct, sp, cp = att.sf, att.cf, att.st, att.ct, att.sp, att.cp
    de0, de1, de2 = rotate_body_to_global3(sf, cf, st, ct, sp, cp, u, v, w)  # J(η)ν (eq. 2)
    de3, de4, de5 = body_rates_to_euler(sf, cf, st, ct, p, q, r)
    a1x, a1y, a1z, a2x, a2y, a2z = _diagonal_times(M, n)  # a = M ν
    # −C(ν)ν = [a₁×ν₂, a₁×ν₁ + a₂×ν₂]
    f0 = a1y * r - a1z * q
    f1 = a1z * p - a1x * r
    f2 = a1x * q - a1y * p
    f3 = a1y * w - a1z * v + a2y * r - a2z * q
    f4 = a1z * u - a1x * w + a2z * p - a2x * r
    f5 = a1x * v - a1y * u + a2x * q - a2y * p
    # − D(ν)ν + τ_dist + S_act τ (diagonal)
    f0 = f0 - (d_l[0] + d_q[0] * abs(u)) * u + tau_dist[0] + S[0, 0] * tau[0]
    f1 = f1 - (d_l[1] + d_q[1] * abs(v)) * v + tau_dist[1] + S[1, 1] * tau[1]
    f2 = f2 - (d_l[2] + d_q[2] * abs(w)) * w + tau_dist[2] + S[2, 2] * tau[2]
    f3 = f3 - (d_l[3] + d_q[3] * abs(p)) * p + tau_dist[3] + S[3, 3] * tau[3]
    f4 = f4 - (d_l[4] + d_q[4] * abs(q)) * q + tau_dist[4] + S[4, 4] * tau[4]
    f5 = f5 - (d_l[5] + d_q[5] * abs(r)) * r + tau_dist[5] + S[5, 5] * tau[5]
    # − g(η)
    wb = plant.W - plant.B_f
    f0 -= wb * st
    f1 += wb * ct * sf
    f2 += wb * ct * cf
    f3 -= plant.BG * plant.B_f * ct * sf
    f4 -= plant.BG * plant.B_f * st
    dn = _diagonal_times(M_inv, (f0, f1, f2, f3, f4, f5))  # ν̇ = M⁻¹ f
    return (de0, de1, de2, de3, de4, de5), dn


@njit(inline="always")
def _axpy(x, a, y):
    """x + a·y of 6-tuples (the stage states of RK4 and their weighted sums)."""
    return (
        x[0] + a * y[0],
        x[1] + a * y[1],
        x[2] + a * y[2],
        x[3] + a * y[3],
        x[4] + a * y[4],
        x[5] + a * y[5],
    )


@njit(inline="always")
def _add(x, y):
    """x + y of 6-tuples."""
    return (x[0] + y[0], x[1] + y[1], x[2] + y[2], x[3] + y[3], x[4] + y[4], x[5] + y[5])


@njit(inline="always")
def rk4_diagonal(eta, nu, tau, tau_dist, dt, n_sub, plant):
    """`plant_step_rk4`'s substeps with `rhs_diagonal`, the state in registers; True when done.

    The same operations in the same order as the array code of `plant_step_rk4` (0.5·h·x is
    (0.5·h)·x and h/6·x is (h/6)·x there too). Writes `eta`, `nu` only when the new state is finite:
    with finite operands every value equals the full products' (`rhs_diagonal`), and a non-finite
    value anywhere in the substeps reaches the new state (no operation here turns ∞ or NaN into a
    finite number), so a finite new state is exact; otherwise it returns False and leaves `eta`,
    `nu` for the full products (where 0·∞ may spread NaN differently).
    """
    h = dt / n_sub
    hh = 0.5 * h
    h6 = h / 6.0
    e = (eta[0], eta[1], eta[2], eta[3], eta[4], eta[5])
    n = (nu[0], nu[1], nu[2], nu[3], nu[4], nu[5])
    for _ in range(n_sub):
        de, dn = rhs_diagonal(e, n, tau, tau_dist, plant)  # stage 1
        acc_e, acc_n = de, dn
        de, dn = rhs_diagonal(_axpy(e, hh, de), _axpy(n, hh, dn), tau, tau_dist, plant)  # 2
        acc_e, acc_n = _axpy(acc_e, 2.0, de), _axpy(acc_n, 2.0, dn)
        de, dn = rhs_diagonal(_axpy(e, hh, de), _axpy(n, hh, dn), tau, tau_dist, plant)  # 3
        acc_e, acc_n = _axpy(acc_e, 2.0, de), _axpy(acc_n, 2.0, dn)
        de, dn = rhs_diagonal(_axpy(e, h, de), _axpy(n, h, dn), tau, tau_dist, plant)  # 4
        e = _axpy(e, h6, _add(acc_e, de))  # x + h/6·(acc + y)
        n = _axpy(n, h6, _add(acc_n, dn))
    for i in range(6):
        if not (math.isfinite(e[i]) and math.isfinite(n[i])):
            return False
    for i in range(6):
        eta[i] = e[i]
        nu[i] = n[i]
    return True


@njit
def plant_step_rk4(eta, nu, tau, tau_dist, dt, n_sub, plant):
    """Advance `eta`, `nu` in place over `dt` with classic RK4, `n_sub` equal substeps, τ held (spec §2, §9).

    Rows 0-5 of ``plant.work`` hold the stage state and derivatives; row 7 is used by `plant_rhs`.
    A ``plant.diagonal`` model runs `rk4_diagonal` (the same bits without the products with zeros),
    which hands a step whose new state would be non-finite back to the full products here.
    """
    if plant.diagonal and rk4_diagonal(eta, nu, tau, tau_dist, dt, n_sub, plant):
        return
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
