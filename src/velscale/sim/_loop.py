"""The compiled closed loop: per control sample, `cascade_step` then `plant_step_rk4` (spec §3).

Everything random or time-dependent (sample times, references, measurement noise, disturbance) is
generated before the loop; the loop only reads those arrays and writes into preallocated logs, so a
run allocates nothing per step. It can be run in chunks ``[k0, k1)`` so that the caller may report
progress between them; the controller and plant state live in the arrays passed in and carry over.
"""

from __future__ import annotations

import math

from velscale._jit import njit, refresh_stale_cache
from velscale.control._kernels import cascade_step
from velscale.vehicle._kernels import plant_step_rk4

#: Return value of `run_chunk` when the chunk finished without a problem.
OK = -1


@njit
def run_chunk(  # type: ignore[no-untyped-def]
    k0, k1, t, p_d, dp_d, ddp_d, noise, tau_dist, n_sub, theta_guard, eta, nu, eta_m,
    log_eta, log_nu, log_eta_m, log_nubar_c, log_nubar_s, log_tau, log_nu_hat, log_sv,
    log_sa, log_amp, log_rate, out_nubar_c, out_nubar_s, out_tau, out_nu_hat,
    plant_args, cascade_args,
):  # fmt: skip
    """Run samples k0 … k1−1 of the cascade of spec §3 and log them; returns `OK` or a failure index.

    Per sample k: η_m = η_k + noise_k (spec §3 step 1); `cascade_step(t_k, η_m, p_d,k, ṗ_d,k, p̈_d,k,
    *cascade_args)` (ESO/η_ν update over the measured interval, ν̂, VFO, scaling, ADR; spec §3 steps
    2-5, 7); log; then the plant is advanced over [t_k, t_{k+1}) by RK4 with τ_k held (step 6).
    `out_*` are the controller's own output arrays inside `cascade_args` (read after each step).

    Returns
    -------
    int
        `OK` (−1) if all samples ran; otherwise k ≥ 1, the first sample whose state (after the plant
        step from k−1) is non-finite or has |θ| ≥ `theta_guard`. Samples 0 … k−1 are logged.
    """
    n = t.shape[0]
    for k in range(k0, k1):
        for i in range(6):
            eta_m[i] = eta[i] + noise[k, i]
        s_v, s_a, amp, rate = cascade_step(t[k], eta_m, p_d[k], dp_d[k], ddp_d[k], *cascade_args)
        for i in range(6):
            log_eta[k, i] = eta[i]
            log_nu[k, i] = nu[i]
            log_eta_m[k, i] = eta_m[i]
            log_tau[k, i] = out_tau[i]
            log_nu_hat[k, i] = out_nu_hat[i]
        for i in range(4):
            log_nubar_c[k, i] = out_nubar_c[i]
            log_nubar_s[k, i] = out_nubar_s[i]
        log_sv[k] = s_v
        log_sa[k] = s_a
        log_amp[k] = amp
        log_rate[k] = rate
        if k + 1 < n:
            plant_step_rk4(eta, nu, out_tau, tau_dist[k], t[k + 1] - t[k], n_sub, *plant_args)
            bad = not (abs(eta[4]) < theta_guard)
            for i in range(6):
                if not (math.isfinite(eta[i]) and math.isfinite(nu[i])):
                    bad = True
            for i in range(6):
                if not math.isfinite(out_tau[i]):
                    bad = True
            if bad:
                return k + 1
    return OK


# ------------------------------------------------------------------------------------------------
# Numba's on-disk cache of a function is keyed on its own source file only, but the cached machine
# code also contains the kernels it calls from other files. `run_chunk` calls the control kernels,
# which call the scaling and vehicle kernels. When any of those files changes, the cached entries of
# `run_chunk` are dropped so that it is recompiled against the current code (the control kernels
# register themselves the same way). See `velscale._jit.refresh_stale_cache`.
# ------------------------------------------------------------------------------------------------
_DEPENDENCIES = (
    "velscale.control._kernels",
    "velscale.vehicle._kernels",
    "velscale.scaling._kernels",
    "velscale._jit",
)


refresh_stale_cache([run_chunk], _DEPENDENCIES)
