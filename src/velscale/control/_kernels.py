"""Compiled cores of the cascade: VFO (spec §4), ESO and error-based ADR (spec §6), one cascade sample (§3).

One implementation of each law; the Python blocks in `velscale.control` call these kernels on their own
state arrays, and `cascade_step` composes the same kernels (plus `velscale.scaling._kernels.scale_row`)
so that the simulator can run the whole controller from a compiled loop. Nothing here checks its inputs
or allocates memory.

Array layouts (float64 unless stated; indices are fixed, see the ``*_`` constants below)
-----------------------------------------------------------------------------------------
vfo_par (6,)    [k_p (1/s), k_a (1/s), k_φ (1/s), σ (±1), θ_max (rad), ε_h (m/s)]
vfo_state (3,)  [ψ_a (rad), θ_a (rad), initialised (0/1)]
vfo_aux (8,)    [θ_a, ψ_a (rad), θ̇_a, ψ̇_a (rad/s), ‖h‖ (m/s), ρ (m/s), u_c (m/s), flags]
                flags bits: 1 = ψ_a held (ρ < ε_ρ), 2 = both angles held (‖h‖ < ε_h),
                4 = θ_a clamped to ±θ_max, 8 = |θ| > θ_max (spec §4.6)
adr_par (4,)    [ω_c (rad/s), ω_o (rad/s), T_start (s), dt_nominal (s)]
adr_state (2,)  [t_prev (s), dt of the last observer update (s)]
casc_state (2,) [scaling started (0/1), active (0/1)]
z (3, 6)        ESO state ẑ₁ ≈ ξ, ẑ₂ ≈ ξ̇, ẑ₃ ≈ F (spec §6), one column per component of ξ
work (6, 6)     scratch rows
"""

from __future__ import annotations

import math

from velscale._jit import njit, refresh_stale_cache
from velscale.scaling._kernels import saturation_row, scale_row
from velscale.vehicle._kernels import (
    body_to_global,
    euler_rates_to_body,
    global_to_body,
    rotate_body_to_global3,
)

# vfo_par
VFO_KP = 0
VFO_KA = 1
VFO_KPHI = 2
VFO_SIGMA = 3
VFO_THETA_MAX = 4
VFO_EPS_H = 5
# vfo_aux flags
FLAG_PSI_HELD = 1
FLAG_BOTH_HELD = 2
FLAG_THETA_CLAMPED = 4
FLAG_THETA_LARGE = 8
# adr_par
ADR_OMEGA_C = 0
ADR_OMEGA_O = 1
ADR_T_START = 2
ADR_DT_NOMINAL = 3

_TWO_PI = 2.0 * math.pi


@njit
def wrap_pi(a):  # type: ignore[no-untyped-def]
    """Wrap an angle to (−π, π] (rad)."""
    r = a - _TWO_PI * math.floor((a + math.pi) / _TWO_PI)
    if r <= -math.pi:
        r = math.pi
    return r


@njit
def atan2c(y, x, prev):  # type: ignore[no-untyped-def]
    """Continuous atan2 (src:S1 ``Atan2c``): prev + wrap(atan2(y, x) − prev), the branch nearest `prev`."""
    return prev + wrap_pi(math.atan2(y, x) - prev)


@njit
def vfo_core(eta, nu_hat, p_d, dp_d, ddp_d, par, state, nu_c, aux):  # type: ignore[no-untyped-def]
    """One sample of the 3D VFO tracking law [reconstructed, spec §4]; writes ν_c (6,) and aux (8,).

    h = k_p e_p + ṗ_d, ḣ = k_p(ṗ_d − ṗ) + p̈_d with ṗ = R(η)ν̂₁          (spec §4.1)
    ψ_a = Atan2c(σh_y, σh_x; ψ_a,prev), θ_a = atan(−σh_z/ρ), ρ = ‖h_xy‖  (spec §4.2, eq. 26-27 on h)
    ψ̇_a = (ḣ_y h_x − h_y ḣ_x)/ρ², θ̇_a = −σ(ḣ_z ρ − h_z ρ̇)/(ρ² + h_z²)
    u_c = hᵀ x^B(θ, ψ)                                                   (spec §4.3)
    [p_c, q_c, r_c] = T⁻¹(φ, θ) [k_φ(0 − φ), k_a(θ_a − θ) + θ̇_a, k_a(ψ_a − ψ) + ψ̇_a]  (spec §4.4)
    Guards of spec §4.6: ρ < ε_ρ = 1e-6 + 1e-3‖h‖ holds ψ_a (ψ̇_a = 0); ‖h‖ < ε_h holds both angles;
    |θ_a| ≤ θ_max with θ̇_a = 0 while clamped. On the first call ψ_a starts from ψ (branch nearest ψ(0)).
    Deviation: in the ρ < ε_ρ branch θ̇_a is set to 0 as well (the spec zeroes only ψ̇_a), because ρ̇
    divides by ρ → 0; θ_a = atan2(−σh_z, ρ) is still exact there. With ‖h‖ ≫ 1e-3 this branch means
    |θ_a| > atan(1000) ≈ 1.5698 rad, which the clamp (θ_max < π/2) usually hides; for a small ‖h‖
    (the 1e-6 term dominates ε_ρ) it can happen below θ_max.
    """
    k_p = par[0]
    k_a = par[1]
    k_phi = par[2]
    sigma = par[3]
    theta_max = par[4]
    eps_h = par[5]
    phi, theta, psi = eta[3], eta[4], eta[5]
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    # ṗ = R(η) ν̂[0:3] (paper eq. 2-3)
    pdx, pdy, pdz = rotate_body_to_global3(sf, cf, st, ct, sp, cp, nu_hat[0], nu_hat[1], nu_hat[2])
    # convergence field and its rate (spec §4.1)
    hx = k_p * (p_d[0] - eta[0]) + dp_d[0]
    hy = k_p * (p_d[1] - eta[1]) + dp_d[1]
    hz = k_p * (p_d[2] - eta[2]) + dp_d[2]
    dhx = k_p * (dp_d[0] - pdx) + ddp_d[0]
    dhy = k_p * (dp_d[1] - pdy) + ddp_d[1]
    dhz = k_p * (dp_d[2] - pdz) + ddp_d[2]
    rho2 = hx * hx + hy * hy
    rho = math.sqrt(rho2)
    hn = math.sqrt(rho2 + hz * hz)
    if state[2] == 0.0:
        psi_prev = psi
        theta_prev = theta
        state[2] = 1.0
    else:
        psi_prev = state[0]
        theta_prev = state[1]
    flags = 0
    if hn < eps_h:
        # conditional orientation (src:S1): hold both auxiliary angles
        psi_a = psi_prev
        theta_a = theta_prev
        dpsi_a = 0.0
        dtheta_a = 0.0
        flags |= FLAG_BOTH_HELD
    else:
        if rho < 1e-6 + 1e-3 * hn:
            # h almost vertical: hold ψ_a; θ_a → ±π/2 is clamped below
            psi_a = psi_prev
            dpsi_a = 0.0
            theta_a = math.atan2(-sigma * hz, rho)
            dtheta_a = 0.0
            flags |= FLAG_PSI_HELD
        else:
            psi_a = atan2c(sigma * hy, sigma * hx, psi_prev)
            dpsi_a = (dhy * hx - hy * dhx) / rho2
            drho = (hx * dhx + hy * dhy) / rho
            theta_a = math.atan(-sigma * hz / rho)
            dtheta_a = -sigma * (dhz * rho - hz * drho) / (rho2 + hz * hz)
        if theta_a > theta_max:
            theta_a = theta_max
            dtheta_a = 0.0
            flags |= FLAG_THETA_CLAMPED
        elif theta_a < -theta_max:
            theta_a = -theta_max
            dtheta_a = 0.0
            flags |= FLAG_THETA_CLAMPED
    if abs(theta) > theta_max:
        flags |= FLAG_THETA_LARGE
    state[0] = psi_a
    state[1] = theta_a
    # pushing control: projection of h on the current body axis x^B = [cψcθ, sψcθ, −sθ]
    u_c = hx * cp * ct + hy * sp * ct - hz * st
    # orienting control: desired Euler rates mapped by T⁻¹ (spec §1, §4.4)
    d_phi = k_phi * (0.0 - phi)
    d_theta = k_a * (theta_a - theta) + dtheta_a
    d_psi = k_a * (psi_a - psi) + dpsi_a
    nu_c[0] = u_c
    nu_c[1] = 0.0
    nu_c[2] = 0.0
    nu_c[3], nu_c[4], nu_c[5] = euler_rates_to_body(sf, cf, st, ct, d_phi, d_theta, d_psi)
    aux[0] = theta_a
    aux[1] = psi_a
    aux[2] = dtheta_a
    aux[3] = dpsi_a
    aux[4] = hn
    aux[5] = rho
    aux[6] = u_c
    aux[7] = float(flags)


@njit
def eso_update(xi, b, omega_o, dt, z):  # type: ignore[no-untyped-def]
    """Advance the six decoupled 3rd-order Luenberger ESOs over `dt` by forward Euler (spec §6).

    e = ξ − ẑ₁;  ẑ₁ += dt(ẑ₂ + 3ω_o e);  ẑ₂ += dt(ẑ₃ − b + 3ω_o² e);  ẑ₃ += dt ω_o³ e
    (all observer poles at −ω_o; stable for ω_o dt < 2). `z` has shape (3, n).
    """
    l1 = 3.0 * omega_o
    l2 = 3.0 * omega_o * omega_o
    l3 = omega_o * omega_o * omega_o
    for i in range(z.shape[1]):
        e = xi[i] - z[0, i]
        z0 = z[0, i] + dt * (z[1, i] + l1 * e)
        z1 = z[1, i] + dt * (z[2, i] - b[i] + l2 * e)
        z2 = z[2, i] + dt * (l3 * e)
        z[0, i] = z0
        z[1, i] = z1
        z[2, i] = z2


@njit
def eso2_update(y, b, omega_o, dt, z):  # type: ignore[no-untyped-def]
    """Advance n decoupled 2nd-order ESOs (ẏ = −b + F) by forward Euler [reconstructed, spec §6 end].

    e = y − ẑ₁;  ẑ₁ += dt(ẑ₂ − b + 2ω_o e);  ẑ₂ += dt ω_o² e  (poles at −ω_o). `z` has shape (2, n).
    """
    l1 = 2.0 * omega_o
    l2 = omega_o * omega_o
    for i in range(z.shape[1]):
        e = y[i] - z[0, i]
        z0 = z[0, i] + dt * (z[1, i] - b[i] + l1 * e)
        z1 = z[1, i] + dt * (l2 * e)
        z[0, i] = z0
        z[1, i] = z1


@njit
def adr_observe(t, eta_m, omega_o, B_hat, z, eta_v, eta_prev, nu_s, tau, adr_state, nu_hat, work):  # type: ignore[no-untyped-def]
    """Advance the ESO and η_ν from the previous sample to `t`, then ν̂ (spec §3 steps 2 and 7, §6).

    Over dt = t − t_prev (skipped when dt ≤ 0), with the previous sample's η_k, ν_s,k and τ_k:
    ξ_k = η_ν,k − η_k; b_k = J(η_k)B̂τ_k; ESO update (`eso_update`); η_ν += dt J(η_k)ν_s,k.
    Then η_prev ← η_m, t_prev ← t and ν̂ = ν_s,k − J⁻¹(η_m) ẑ₂. Returns dt. Uses work rows 0-2.
    """
    dt = t - adr_state[0]
    if dt > 0.0:
        xi = work[0]
        b = work[1]
        tmp = work[2]
        for i in range(6):
            xi[i] = eta_v[i] - eta_prev[i]
            acc = 0.0
            for j in range(6):
                acc += B_hat[i, j] * tau[j]
            tmp[i] = acc
        body_to_global(eta_prev, tmp, b)
        eso_update(xi, b, omega_o, dt, z)
        body_to_global(eta_prev, nu_s, tmp)
        for i in range(6):
            eta_v[i] += dt * tmp[i]
        adr_state[1] = dt
    adr_state[0] = t
    for i in range(6):
        eta_prev[i] = eta_m[i]
    tmp = work[2]
    global_to_body(eta_m, z[1], tmp)
    for i in range(6):
        nu_hat[i] = nu_s[i] - tmp[i]
    return dt


@njit
def adr_control(active, eta_m, nu_s_cmd, omega_c, B_pinv, z, nu_s, tau, work):  # type: ignore[no-untyped-def]
    """Error-based ADR law τ = B̂⁺ J⁻¹(η)(ω_c ẑ₂ + ẑ₃) [reconstructed, spec §6]; dormant: ν_s = τ = 0.

    Stores the applied ν_s and τ (they feed the next observer update). Uses work rows 3-4.
    """
    if not active:
        for i in range(6):
            nu_s[i] = 0.0
            tau[i] = 0.0
        return
    v = work[3]
    wb = work[4]
    for i in range(6):
        nu_s[i] = nu_s_cmd[i]
        v[i] = omega_c * z[1, i] + z[2, i]
    global_to_body(eta_m, v, wb)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += B_pinv[i, j] * wb[j]
        tau[i] = acc


@njit
def sf_adr_step(  # type: ignore[no-untyped-def]
    t, nu_m, nu_s_cmd, active, omega_c, omega_o, B_hat, B_pinv, z, state, nu_s, tau, work
):
    """State-feedback ADR sample [reconstructed, spec §6 end]: e = ν_s − ν, ė = −B̂τ + F_ν.

    First advances the 2nd-order ESO (`eso2_update`) over dt = t − t_prev with the previous e_{k−1}
    and b_{k−1} = B̂τ_{k−1} (state = [t_prev, e (6 entries)], i.e. shape (7,)); then stores the
    measured e_k = ν_s,k − ν_k and applies τ_k = B̂⁺(ω_c e_k + F̂) with F̂ = ẑ₂. The error is
    measured, so the law uses e_k itself, not the observer's one-step prediction ẑ₁ ≈ e_k from
    e_{k−1}: a new command ν_s,k reaches τ at sample k. Dormant: ν_s = τ = 0. Uses work rows 0-1.
    Returns dt.
    """
    dt = t - state[0]
    if dt > 0.0:
        e_prev = work[0]
        b = work[1]
        for i in range(6):
            e_prev[i] = state[1 + i]
            acc = 0.0
            for j in range(6):
                acc += B_hat[i, j] * tau[j]
            b[i] = acc
        eso2_update(e_prev, b, omega_o, dt, z)
    state[0] = t
    if active:
        for i in range(6):
            nu_s[i] = nu_s_cmd[i]
    else:
        for i in range(6):
            nu_s[i] = 0.0
    for i in range(6):
        state[1 + i] = nu_s[i] - nu_m[i]
    if active:
        for i in range(6):
            acc = 0.0
            for j in range(6):
                acc += B_pinv[i, j] * (omega_c * state[1 + j] + z[1, j])
            tau[i] = acc
    else:
        for i in range(6):
            tau[i] = 0.0
    return dt


@njit
def scaling_memory(active, bumpless, nu_hat, nu_max, casc_state, nubar_s, prev):  # type: ignore[no-untyped-def]
    """The scaling memory ν̄_s(t − τ_s) under the start-up rules of spec §3; writes `prev` (4,).

    Dormant (`active` False): ν̄_s = 0 and the memory stays 0 (spec §3 start-up); returns False.
    At the first active sample the memory is 0, or clip(ν̂[[0, 3, 4, 5]], ±ν_max) when `bumpless`
    (spec §3); afterwards it is the last output `nubar_s`. Returns True when active.
    """
    if not active:
        for i in range(4):
            nubar_s[i] = 0.0
            prev[i] = 0.0
        casc_state[0] = 0.0
        return False
    if casc_state[0] == 0.0:
        casc_state[0] = 1.0
        if bumpless:
            prev[0] = nu_hat[0]
            for i in range(1, 4):
                prev[i] = nu_hat[2 + i]
            # clip to D_ν in place (saturation_row reads c[i] before writing out[i]; it ignores
            # prev, a_max and dt)
            saturation_row(prev, prev, nu_max, nu_max, 1.0, prev)
        else:
            for i in range(4):
                prev[i] = 0.0
    else:
        for i in range(4):
            prev[i] = nubar_s[i]
    return True


@njit
def scaling_stage(  # type: ignore[no-untyped-def]
    method, active, bumpless, nubar_c, nu_hat, nu_max, a_max, dt, casc_state, nubar_s, prev
):
    """Scaling of ν̄_c with the dormant/start-up rules of spec §3 step 5; `nubar_s` is also the memory.

    `scaling_memory`, then ν̄_s = scale_row(method, ν̄_c, memory, ν_max, a_max, dt) (spec §5,
    eq. 13-19). Dormant: ν̄_s = 0. `prev` (4,) is scratch. Returns (s_v, s_a, amp, rate).
    """
    if not scaling_memory(active, bumpless, nu_hat, nu_max, casc_state, nubar_s, prev):
        return 1.0, 1.0, 0, 0
    return scale_row(method, nubar_c, prev, nu_max, a_max, dt, nubar_s)


@njit
def cascade_pre(  # type: ignore[no-untyped-def]
    t,
    eta_m,
    p_d,
    dp_d,
    ddp_d,
    vfo_par,
    vfo_state,
    adr_par,
    B_hat,
    z,
    eta_v,
    eta_prev,
    adr_state,
    casc_state,
    work,
    nubar_c,
    nu_s,
    tau,
    nu_hat,
    nu_c,
    vfo_aux,
):
    """Stages before the scaling (spec §3 steps 7 (deferred), 2, 4): ESO/η_ν, ν̂, VFO → ν̄_c.

    Returns the interval dt used by the scaling (t − t_prev; `dt_nominal` at the very first sample).
    """
    dt = adr_observe(
        t, eta_m, adr_par[1], B_hat, z, eta_v, eta_prev, nu_s, tau, adr_state, nu_hat, work
    )
    if not dt > 0.0:
        dt = adr_par[3]
    vfo_core(eta_m, nu_hat, p_d, dp_d, ddp_d, vfo_par, vfo_state, nu_c, vfo_aux)
    nubar_c[0] = nu_c[0]
    nubar_c[1] = nu_c[3]
    nubar_c[2] = nu_c[4]
    nubar_c[3] = nu_c[5]
    casc_state[1] = 1.0 if t >= adr_par[2] else 0.0
    return dt


@njit
def cascade_post(eta_m, adr_par, B_pinv, z, casc_state, work, nubar_s, nu_s, tau):  # type: ignore[no-untyped-def]
    """Stage after the scaling (spec §3 step 5, §6): ν_s = [ū_s, 0, 0, p̄_s, q̄_s, r̄_s] and τ (ADR)."""
    cmd = work[5]
    cmd[0] = nubar_s[0]
    cmd[1] = 0.0
    cmd[2] = 0.0
    cmd[3] = nubar_s[1]
    cmd[4] = nubar_s[2]
    cmd[5] = nubar_s[3]
    adr_control(casc_state[1] != 0.0, eta_m, cmd, adr_par[0], B_pinv, z, nu_s, tau, work)


@njit
def cascade_step(  # type: ignore[no-untyped-def]
    t,
    eta_m,
    p_d,
    dp_d,
    ddp_d,
    method,
    bumpless,
    nu_max,
    a_max,
    vfo_par,
    vfo_state,
    adr_par,
    B_hat,
    B_pinv,
    z,
    eta_v,
    eta_prev,
    adr_state,
    casc_state,
    work,
    nubar_c,
    nubar_s,
    nu_c,
    nu_s,
    tau,
    nu_hat,
    vfo_aux,
):
    """One control sample of spec §3 at time `t` (see docs/architecture.md); returns (s_v, s_a, amp, rate).

    ``*cascade_args`` = `velscale.control.CascadeController.kernel_args()`; the outputs ν̄_c, ν̄_s, ν_c,
    ν_s, τ, ν̂ and the VFO auxiliaries are written to the arrays in that tuple.
    """
    dt = cascade_pre(
        t, eta_m, p_d, dp_d, ddp_d, vfo_par, vfo_state, adr_par, B_hat, z, eta_v, eta_prev,
        adr_state, casc_state, work, nubar_c, nu_s, tau, nu_hat, nu_c, vfo_aux,
    )  # fmt: skip
    prev = work[5]
    res = scaling_stage(
        method, casc_state[1] != 0.0, bumpless, nubar_c, nu_hat, nu_max, a_max, dt, casc_state,
        nubar_s, prev[:4],
    )  # fmt: skip
    cascade_post(eta_m, adr_par, B_pinv, z, casc_state, work, nubar_s, nu_s, tau)
    return res


# These kernels call the scaling and vehicle kernels of other files: keep their on-disk cache in
# step with those files (see `velscale._jit.refresh_stale_cache`).
refresh_stale_cache(
    [
        f
        for f in tuple(globals().values())
        if getattr(f, "_cache", None) is not None
        and getattr(getattr(f, "py_func", None), "__module__", None) == __name__
    ],
    ("velscale.scaling._kernels", "velscale.vehicle._kernels", "velscale._jit"),
)
