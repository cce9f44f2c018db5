"""The compiled closed loop: per control sample, `cascade_step` (inlined), then `plant_step_rk4` (§3).

Everything random or time-dependent (sample times, references, measurement noise, disturbance) is
generated before the loop into a `LoopInputs` record; the loop only reads it and writes into the
preallocated `Logs`, so a run allocates nothing per step. It can be run in chunks ``[k0, k1)`` so that
the caller may report progress between them; the controller and plant state live in the records passed
in and carry over. `run_chunk` is a function of records only, so a batch driver can call it for many
scenarios from one compiled loop.

The sample is written once for both loops that step the closed loop: `measure`, the one-line call of
`cascade_step_inline`, the one-line plant step and `diverged` (the checks), `measure` and `diverged`
inlined; between the cascade and the plant each loop does its own work with the sample: `run_chunk`
logs it, `velscale.sim._batch.run_one` accumulates its metrics.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from velscale._jit import njit, refresh_stale_cache
from velscale.control._kernels import cascade_step_inline
from velscale.control._records import Reference
from velscale.vehicle._kernels import plant_step_rk4

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Return value of `run_chunk` when the chunk finished without a problem.
OK = -1


class LoopInputs(NamedTuple):
    """What the loop reads per sample k (all time-major, N samples)."""

    t: FloatArray  #: (N,) sample times, s
    p_d: FloatArray  #: (N, 3) reference position, m
    dp_d: FloatArray  #: (N, 3) reference velocity, m/s
    ddp_d: FloatArray  #: (N, 3) reference acceleration, m/s²
    noise: FloatArray  #: (N, 6) measurement noise added to η, m and rad
    tau_dist: FloatArray  #: (N, 6) disturbance held over [t_k, t_k+1), N and N m
    n_sub: int  #: RK4 substeps per control period
    theta_guard: float  #: |θ| at which the run counts as diverged, rad (paper Remark 1)


class PlantState(NamedTuple):
    """The simulated vehicle's state, advanced in place."""

    eta: FloatArray  #: (6,) configuration, m and rad
    nu: FloatArray  #: (6,) body velocities, m/s and rad/s
    eta_m: FloatArray  #: (6,) scratch: the measured configuration of the current sample


class Logs(NamedTuple):
    """Preallocated logs, one row per sample (the fields of `velscale.sim.SimResult`)."""

    eta: FloatArray
    nu: FloatArray
    eta_meas: FloatArray
    nubar_c: FloatArray
    nubar_s: FloatArray
    tau: FloatArray
    nu_hat: FloatArray
    s_v: FloatArray
    s_a: FloatArray
    amp_mask: IntArray
    rate_mask: IntArray


@njit(inline="always")
def measure(k, inp, eta, eta_m):
    """η_m = η_k + noise_k into `eta_m` (spec §3 step 1); returns the `Reference` of sample k.

    Inlined into both loops that step the closed loop — `run_chunk`, which logs the sample, and
    `velscale.sim._batch.run_one`, which reduces it to metrics — before their `cascade_step_inline`
    (steps 2-5, 7); the plant step and `diverged` follow. The cascade is called in each loop rather
    than from an inlined wrapper of this: a second level of inlining around the whole cascade made
    the cold compile of ``velscale table1`` longer (`benchmarks/bench_fast_runs.py`, its cold run).
    """
    for i in range(6):
        eta_m[i] = eta[i] + inp.noise[k, i]
    return Reference(inp.p_d[k], inp.dp_d[k], inp.ddp_d[k])


@njit(inline="always")
def diverged(eta, nu, tau, theta_guard):
    """True when the state after a plant step (spec §3 step 6) ends the run: η or ν non-finite,
    |θ| ≥ `theta_guard` (rad; paper Remark 1), or the τ that was held over the step non-finite.

    Inlined into `run_chunk` and `velscale.sim._batch.run_one`, each of which calls `plant_step_rk4`
    itself just before: the plant step stays beside the cascade in the loop (moved into an inlined
    function of the records, the paper run was slower in `benchmarks/bench_fast_runs.py`).
    """
    bad = not (abs(eta[4]) < theta_guard)
    for i in range(6):
        if not (math.isfinite(eta[i]) and math.isfinite(nu[i])):
            bad = True
    for i in range(6):
        if not math.isfinite(tau[i]):
            bad = True
    return bad


@njit
def run_chunk(k0, k1, inp, plant, state, ctrl, logs):
    """Run samples k0 … k1−1 of the cascade of spec §3 and log them; returns `OK` or a failure index.

    Per sample k: `measure` (η_m = η_k + noise_k), then `cascade_step` on the `CascadeState` `ctrl`
    (spec §3 steps 1-5, 7); log; then the plant (`PlantModel` `plant`) advanced over
    [t_k, t_{k+1}) by RK4 with τ_k held (step 6) and the checks of `diverged`. `inp` is a
    `LoopInputs`, `state` a `PlantState`, `logs` the `Logs`.

    Returns
    -------
    int
        `OK` (−1) if all samples ran; otherwise k ≥ 1, the first sample whose state (after the plant
        step from k−1) is non-finite or has |θ| ≥ ``inp.theta_guard``. Samples 0 … k−1 are logged.
    """
    t = inp.t
    n = t.shape[0]
    eta, nu, eta_m = state.eta, state.nu, state.eta_m
    out = ctrl.out
    for k in range(k0, k1):
        ref = measure(k, inp, eta, eta_m)  # spec §3 step 1
        r = cascade_step_inline(t[k], eta_m, ref, ctrl)  # steps 2-5, 7
        for i in range(6):
            logs.eta[k, i] = eta[i]
            logs.nu[k, i] = nu[i]
            logs.eta_meas[k, i] = eta_m[i]
            logs.tau[k, i] = out.tau[i]
            logs.nu_hat[k, i] = out.nu_hat[i]
        for i in range(4):
            logs.nubar_c[k, i] = out.nubar_c[i]
            logs.nubar_s[k, i] = out.nubar_s[i]
        logs.s_v[k] = r.s_v
        logs.s_a[k] = r.s_a
        logs.amp_mask[k] = r.amp_mask
        logs.rate_mask[k] = r.rate_mask
        if k + 1 < n:  # spec §3 step 6: the plant over [t_k, t_k+1) with τ_k held
            plant_step_rk4(eta, nu, out.tau, inp.tau_dist[k], t[k + 1] - t[k], inp.n_sub, plant)
            if diverged(eta, nu, out.tau, inp.theta_guard):
                return k + 1
    return OK


# Numba's on-disk cache of a function is keyed on its own source file only, but the cached machine
# code also contains the kernels it calls from other files: when any of those changes, the cached
# entries of `run_chunk` are dropped (see `velscale._jit.refresh_stale_cache`).
_DEPENDENCIES = (
    "velscale.control._kernels",
    "velscale.control._records",
    "velscale.vehicle._kernels",
    "velscale.scaling._kernels",
    "velscale.scaling._jerk",
    "velscale._jit",
)


refresh_stale_cache([run_chunk], _DEPENDENCIES)
