"""Compiled cores of the cascade: VFO (spec §4), ESO and error-based ADR (spec §6), one cascade sample (§3).

One implementation of each law; the Python blocks in `velscale.control` call these kernels on their own
records (`velscale.control._records`), and `cascade_step` composes the same kernels — observe → VFO →
scale → ADR, one call each, as in the paper's Fig. 2 — so that the simulator can run the whole
controller from a compiled loop. Nothing here checks its inputs or allocates memory. The laws and
stages that `cascade_step` composes are inlined into it (``inline="always"``: the same operations in
the same order, bit for bit a call's results; `benchmarks/bench_fast_runs.py` measures the gain);
`cascade_step` itself and the scaling call `scale` stay ordinary calls.
"""

from __future__ import annotations

import math

from velscale._jit import njit, refresh_stale_cache
from velscale.control._records import (
    FLAG_BOTH_HELD,
    FLAG_PSI_HELD,
    FLAG_THETA_CLAMPED,
    FLAG_THETA_LARGE,
    JERK_ROWS,
    ADRLaw,
    CascadeBuffers,
    CascadeSample,
    CascadeState,
    ObserverState,
    Reference,
    ScalerState,
    VFOGuide,
    VFOState,
)
from velscale.scaling._jerk import CASCADE_CODE as JERK_CODE
from velscale.scaling._jerk import cascade_scale
from velscale.scaling._kernels import (
    apply_law,
    expand_into,
    reduce_into,
    registers_packed,
    unpack_limits,
)
from velscale.vehicle._kernels import (
    attitude,
    attitude_of_previous,
    body_to_global_at,
    euler_rates_to_body,
    global_to_body_at,
    keep_attitude,
    matrix_product,
    rotate_body_to_global3,
)

_TWO_PI = 2.0 * math.pi


@njit(inline="always")
def wrap_pi(a):
    """Wrap an angle to (−π, π] (rad)."""
    r = a - _TWO_PI * math.floor((a + math.pi) / _TWO_PI)
    if r <= -math.pi:
        r = math.pi
    return r


@njit(inline="always")
def atan2c(y, x, prev):
    """Continuous atan2 (src:S1 ``Atan2c``): prev + wrap(atan2(y, x) − prev), the branch nearest `prev`."""
    return prev + wrap_pi(math.atan2(y, x) - prev)


@njit(inline="always")
def vfo_core(eta, nu_hat, ref, vfo, nu_c):
    """One sample of the 3D VFO tracking law (`vfo_core_at` at the attitude of `eta`); a `VFOGuide`."""
    return vfo_core_at(eta, attitude(eta), nu_hat, ref, vfo, nu_c)


@njit(inline="always")
def vfo_core_at(eta, a, nu_hat, ref, vfo, nu_c):
    """One sample of the 3D VFO tracking law [reconstructed, spec §4]; writes ν_c (6,), returns a `VFOGuide`.

    `ref` is a `Reference` (p_d, ṗ_d, p̈_d), `vfo` a `VFOState` (gains, and ψ_a, θ_a updated here),
    `a` the `Attitude` (sines and cosines) of `eta`.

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
    k_p, k_a, k_phi, sigma = vfo.k_p, vfo.k_a, vfo.k_phi, vfo.sigma
    theta_max, eps_h = vfo.theta_max, vfo.eps_h
    p_d, dp_d, ddp_d = ref.p, ref.dp, ref.ddp
    phi, theta, psi = eta[3], eta[4], eta[5]
    sf, cf, st, ct, sp, cp = a.sf, a.cf, a.st, a.ct, a.sp, a.cp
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
    if vfo.initialised[0] == 0.0:
        psi_prev = psi
        theta_prev = theta
        vfo.initialised[0] = 1.0
    else:
        psi_prev = vfo.psi_a[0]
        theta_prev = vfo.theta_a[0]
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
    vfo.psi_a[0] = psi_a
    vfo.theta_a[0] = theta_a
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
    return VFOGuide(theta_a, psi_a, dtheta_a, dpsi_a, hn, rho, u_c, flags)


@njit(inline="always")
def eso_update(xi, b, omega_o, dt, z):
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
def eso2_update(y, b, omega_o, dt, z):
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


@njit(inline="always")
def adr_observe(t, eta_m, obs, nu_s, tau, nu_hat, work):
    """`adr_observe_at` at the attitude of `eta_m`; returns dt."""
    return adr_observe_at(t, eta_m, attitude(eta_m), obs, nu_s, tau, nu_hat, work)


@njit(inline="always")
def adr_observe_at(t, eta_m, a_m, obs, nu_s, tau, nu_hat, work):
    """Advance the ESO and η_ν from the previous sample to `t`, then ν̂ (spec §3 steps 2 and 7, §6).

    Over dt = t − t_prev (skipped when dt ≤ 0), with the previous sample's η_k, ν_s,k and τ_k:
    ξ_k = η_ν,k − η_k; b_k = J(η_k)B̂τ_k; ESO update (`eso_update`); η_ν += dt J(η_k)ν_s,k.
    Then η_prev ← η_m, t_prev ← t and ν̂ = ν_s,k − J⁻¹(η_m) ẑ₂ (`a_m`: the `Attitude` of η_m).
    `obs` is an `ObserverState`.
    Returns dt. Uses work rows 0-2, and rows 6-7 keep the `Attitude` of η_m for the next sample
    (`velscale.vehicle._kernels.keep_attitude`).
    """
    z, eta_v, eta_prev, B_hat = obs.z, obs.eta_v, obs.eta_prev, obs.B_hat
    dt = t - obs.t_prev[0]
    if dt > 0.0:
        xi = work[0]
        b = work[1]
        tmp = work[2]
        for i in range(6):
            xi[i] = eta_v[i] - eta_prev[i]
        matrix_product(obs.diagonal, B_hat, tau, tmp)  # B̂τ_k
        a_k = attitude_of_previous(eta_prev, work)  # J(η_k) of both products
        body_to_global_at(a_k, tmp, b)
        eso_update(xi, b, obs.omega_o, dt, z)
        body_to_global_at(a_k, nu_s, tmp)
        for i in range(6):
            eta_v[i] += dt * tmp[i]
        obs.dt_last[0] = dt
    obs.t_prev[0] = t
    for i in range(6):
        eta_prev[i] = eta_m[i]
    keep_attitude(eta_m, a_m, work)
    tmp = work[2]
    global_to_body_at(a_m, z[1], tmp)
    for i in range(6):
        nu_hat[i] = nu_s[i] - tmp[i]
    return dt


@njit(inline="always")
def adr_control(active, eta_m, nu_cmd, law, z, nu_s, tau, work):
    """`adr_control_at` at the attitude of `eta_m`."""
    adr_control_at(active, attitude(eta_m), nu_cmd, law, z, nu_s, tau, work)


@njit(inline="always")
def adr_control_at(active, a_m, nu_cmd, law, z, nu_s, tau, work):
    """Error-based ADR law τ = B̂⁺ J⁻¹(η)(ω_c ẑ₂ + ẑ₃) [reconstructed, spec §6]; dormant: ν_s = τ = 0.

    `a_m` is the `Attitude` of η_m, `nu_cmd` (6,) the command, `law` an `ADRLaw`, `z` the ESO state. Stores the applied ν_s and τ
    (they feed the next observer update). Uses work rows 3-4.
    """
    if not active:
        for i in range(6):
            nu_s[i] = 0.0
            tau[i] = 0.0
        return
    v = work[3]
    wb = work[4]
    for i in range(6):
        nu_s[i] = nu_cmd[i]
        v[i] = law.omega_c * z[1, i] + z[2, i]
    global_to_body_at(a_m, v, wb)
    matrix_product(law.diagonal, law.B_pinv, wb, tau)  # τ = B̂⁺ J⁻¹(η) v


@njit
def sf_adr_step(t, nu_m, nu_s_cmd, active, sf, nu_s, tau, work):
    """State-feedback ADR sample [reconstructed, spec §6 end]: e = ν_s − ν, ė = −B̂τ + F_ν.

    `sf` is an `SFADRState`. First advances the 2nd-order ESO (`eso2_update`)
    over dt = t − t_prev with the previous e_{k−1} and b_{k−1} = B̂τ_{k−1}; then stores the measured
    e_k = ν_s,k − ν_k and applies τ_k = B̂⁺(ω_c e_k + F̂) with F̂ = ẑ₂. The error is measured, so the
    law uses e_k itself, not the observer's one-step prediction ẑ₁ ≈ e_k from e_{k−1}: a new command
    ν_s,k reaches τ at sample k. Dormant: ν_s = τ = 0. Uses work rows 0-1. Returns dt.
    """
    e, z, B_hat, B_pinv = sf.e, sf.z, sf.B_hat, sf.B_pinv
    dt = t - sf.t_prev[0]
    if dt > 0.0:
        e_prev = work[0]
        b = work[1]
        for i in range(6):
            e_prev[i] = e[i]
            acc = 0.0
            for j in range(6):
                acc += B_hat[i, j] * tau[j]
            b[i] = acc
        eso2_update(e_prev, b, sf.omega_o, dt, z)
    sf.t_prev[0] = t
    if active:
        for i in range(6):
            nu_s[i] = nu_s_cmd[i]
    else:
        for i in range(6):
            nu_s[i] = 0.0
    for i in range(6):
        e[i] = nu_s[i] - nu_m[i]
    if active:
        for i in range(6):
            acc = 0.0
            for j in range(6):
                acc += B_pinv[i, j] * (sf.omega_c * e[j] + z[1, j])
            tau[i] = acc
    else:
        for i in range(6):
            tau[i] = 0.0
    return dt


# ------------------------------------------------------------------ the scaling block (spec §3, §5)
@njit(inline="always")
def start_scaler(scaler, nu_hat):
    """Reset the scaling memory at T_start (spec §3 start-up): ν̄_s(T_start − τ_s) = 0, or with
    ``scaler.bumpless`` clip(ν̂[[0, 3, 4, 5]], [nu_min, nu_max]) (the vehicle's estimated velocity in
    D_ν; nu_min = −nu_max for the paper's box), each norm group then scaled onto its ball.

    The rate memory of "I-jerk" starts at a_s = 0 in both cases: the command was 0 while dormant, so
    its rate was 0; ν̂ is the ESO's velocity, and an acceleration would have to come from ẑ₃, the
    ESO's noisiest state, which would put that noise into the first samples' jerk (and a rate must
    also be stoppable before the walls, `velscale.scaling.jerk.check_memory`). The composition's
    `VelocityScaler.reset(t, nubar_s0)` does the same (rate0 defaults to 0).
    """
    mem = scaler.memory
    scaler.started[0] = 1.0
    for i in range(4, 8):
        mem[i] = 0.0
    if scaler.bumpless:
        lim = unpack_limits(scaler.limits)
        reduce_into(nu_hat, mem)  # ν̄ of ν̂ into mem[:4]
        for i in range(4):
            mem[i] = min(max(mem[i], lim.nu_min[i]), lim.nu_max[i])
        if lim.general:  # norm groups (issue 8): each group scaled onto its ball, toward 0
            for i in range(4):
                g = lim.group[i]
                first = g >= 0.0
                for j in range(i):
                    first &= lim.group[j] != g
                if first:  # once per group, at its first axis
                    sq = 0.0
                    for j in range(i, 4):
                        if lim.group[j] == g:
                            sq += mem[j] * mem[j]
                    r = lim.g_nu_max[i]
                    if sq > r * r:
                        k = r / math.sqrt(sq)
                        for j in range(i, 4):
                            if lim.group[j] == g:
                                mem[j] *= k
    else:
        for i in range(4):
            mem[i] = 0.0


@njit(inline="always")
def stop_scaler(scaler, nubar_s):
    """Dormant (t < T_start): ν̄_s = 0 and the memory is 0 until the next `start_scaler` (spec §3)."""
    scaler.started[0] = 0.0
    for i in range(4):
        nubar_s[i] = 0.0
    for i in range(8):
        scaler.memory[i] = 0.0


@njit(inline="always")
def scale(scaler, nubar_c, dt, nubar_s):
    """ν̄_s = Scale(ν̄_c, ν̄_s(t − τ_s), dt) with the scaler's law and limits (spec §5, eq. 13-22);
    the memory becomes ν̄_s. Returns (s_v, s_a, amp_mask, rate_mask).

    The only call of the scaling kernels in the compiled cascade: the law registry's seam
    `velscale.scaling._kernels.apply_law`, with the limits record rebuilt here from the packed array
    (passing a NamedTuple from Python would cost more than the law); or, for "I-jerk" (issue 11),
    its stage `velscale.scaling._jerk.cascade_scale`, which also advances the rate memory.
    """
    if scaler.code == JERK_CODE:  # its limits: the last rows; its memory: [ν̄_s, a_s]
        p, m = scaler.limits, scaler.memory
        return cascade_scale(p[p.shape[0] - JERK_ROWS :], m[0:4], m[4:8], nubar_c, dt, nubar_s)
    lim = registers_packed(scaler.limits)
    res = apply_law(scaler.code, nubar_c, scaler.memory, lim, dt, nubar_s)
    for i in range(4):
        scaler.memory[i] = nubar_s[i]
    return res


# ------------------------------------------------------------------ one sample of Fig. 2
@njit(inline="always")
def observe(t, eta_m, a_m, c):
    """ESO and η_ν up to `t`, then ν̂ (spec §3 steps 7 (deferred) and 2, §6); returns the interval
    dt = t − t_prev used by the observer and the scaling (`dt_nominal` at the very first sample)."""
    o = c.out
    dt = adr_observe_at(t, eta_m, a_m, c.observer, o.nu_s, o.tau, o.nu_hat, c.work)
    return dt if dt > 0.0 else c.dt_nominal


@njit(inline="always")
def vfo_stage(eta_m, a_m, ref, c):
    """VFO (spec §4) → ν_c and ν̄_c = ν_c[[0, 3, 4, 5]] (spec §3 step 4); returns the `VFOGuide`."""
    o = c.out
    guide = vfo_core_at(eta_m, a_m, o.nu_hat, ref, c.vfo, o.nu_c)
    reduce_into(o.nu_c, o.nubar_c)
    return guide


@njit(inline="always")
def adr_stage(active, a_m, c):
    """ADR (spec §6) on ν_s = [ū_s, 0, 0, p̄_s, q̄_s, r̄_s] (paper eq. 8; spec §3 step 5) → τ."""
    o = c.out
    cmd = c.work[5]
    expand_into(o.nubar_s, cmd)
    adr_control_at(active, a_m, cmd, c.adr, c.observer.z, o.nu_s, o.tau, c.work)


@njit
def cascade_step(t, eta_m, ref, c):
    """One control sample of spec §3 at time `t`: observe → VFO → scale → ADR (paper Fig. 2).

    Parameters: the sample time (s), the measured configuration `eta_m` (6,), the `Reference` at `t`
    and the `CascadeState` `c` (advanced in place; its ``out`` buffers hold the sample's ν̄_c, ν̄_s,
    ν_c, ν_s, τ, ν̂). Dormant for t < T_start (ν_s = 0, τ = 0, observer running); the scaling memory
    is reset at the first active sample (`start_scaler`). Returns a `CascadeSample`.

    The body is `cascade_step_inline`, which the simulator's loops inline instead of calling this.
    """
    return cascade_step_inline(t, eta_m, ref, c)


@njit(inline="always")
def cascade_step_inline(t, eta_m, ref, c):
    """`cascade_step`, inlined into its compiled caller (the loops of `velscale.sim._loop` and
    `velscale.sim._batch`): the same operations, without a call that passes the whole
    `CascadeState` per sample (its cost: `benchmarks/profile_simulation.py`)."""
    o = c.out
    a_m = attitude(eta_m)  # sines and cosines of the measured attitude, for every block
    dt = observe(t, eta_m, a_m, c)
    guide = vfo_stage(eta_m, a_m, ref, c)
    active = t >= c.t_start
    if not active:
        stop_scaler(c.scaler, o.nubar_s)
        s_v, s_a, amp, rate = 1.0, 1.0, 0, 0
    else:
        if c.scaler.started[0] == 0.0:
            start_scaler(c.scaler, o.nu_hat)
        s_v, s_a, amp, rate = scale(c.scaler, o.nubar_c, dt, o.nubar_s)
    adr_stage(active, a_m, c)
    return CascadeSample(dt, active, s_v, s_a, amp, rate, guide.theta_a, guide.psi_a, guide.flags)


@njit
def cascade_step_plain(t, eta_m, p_d, dp_d, ddp_d, c):
    """`cascade_step` for the per-sample call from Python (`CascadeController.step`).

    The reference comes as three arrays and `c` as the plain nested tuple of a `CascadeState`
    (`velscale.control._records.plain`); the result is the `CascadeSample` as a plain tuple (same
    order). Numba types and boxes plain tuples in C but NamedTuples in Python, which would cost more
    than the rest of the call.
    """
    v, ob, sc, ad, o = c[2], c[3], c[4], c[5], c[6]
    state = CascadeState(
        c[0],
        c[1],
        VFOState(*v),
        ObserverState(*ob),
        ScalerState(*sc),
        ADRLaw(*ad),
        CascadeBuffers(*o),
        c[7],
    )
    r = cascade_step(t, eta_m, Reference(p_d, dp_d, ddp_d), state)
    return (r.dt, r.active, r.s_v, r.s_a, r.amp_mask, r.rate_mask, r.theta_a, r.psi_a, r.vfo_flags)


# These kernels call the scaling and vehicle kernels and build the records of other files: keep
# their on-disk cache in step with those files (see `velscale._jit.refresh_stale_cache`).
refresh_stale_cache(
    [
        f
        for f in tuple(globals().values())
        if getattr(f, "_cache", None) is not None
        and getattr(getattr(f, "py_func", None), "__module__", None) == __name__
    ],
    (
        "velscale.control._records",
        "velscale.scaling._kernels",
        "velscale.scaling._jerk",
        "velscale.vehicle._kernels",
        "velscale._jit",
    ),
)
