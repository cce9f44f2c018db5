"""Compiled core of the jerk-limited law "I-jerk" (issue 11; a new law, not in the paper).

The row kernel `jerk_row` maps one reduced command ν̄_c = [u, p, q, r], the memory of the block — the
previous output ν̄_s(t − τ_s) and its rate a_s(t − τ_s) = Δν̄_s/τ — the limits `JerkKernelLimits` and
the interval dt = τ_s (eq. 13) to the new output and rate. It checks nothing (`velscale.scaling.jerk`
validates) and writes into `out` and `out_rate`. The derivation is in the docstring of
`velscale.scaling.jerk`; the lines below cite its steps (J1)-(J5).

Conventions are those of `velscale.scaling._kernels`: reduced 4-vectors, returned
``(s_v, s_a, amp, rate)`` with 4-bit masks (bit i of `amp`: |ν_ic| > ν_im, eq. 9; bit i of `rate`:
axis i did not reach the prescaled command ν*_ic in this sample because a rate, jerk or braking bound
held it), inputs validated so that dt and every j_im dt, a_im dt are normal floats (the shared
interval rule, `dt_ok`). The compiled entries here inline that rule from
`velscale.scaling._kernel_base`, so their on-disk cache follows that file too
(`velscale._jit.refresh_stale_cache`, at the end).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from velscale._jit import njit, refresh_stale_cache
from velscale.scaling._kernel_base import interval_ok

_kernel = njit(inline="always", error_model="numpy")

#: Below this normalised distance max_i |Δ*_i|/ν_im the step is treated as done (no progress plan):
#: the per-axis filter (J4) alone brakes the remaining rate. Keeps 1/|Δ*_i| finite in (J2).
_DONE = 1e-150


class JerkKernelLimits(NamedTuple):
    """The limits a row kernel of "I-jerk" reads, by name (float64 arrays of shape (4,)): the rows of
    the law's packed limits [ν_max; a; j_max; ν_min; deadband] (`ROWS`, `kernel_limits`)."""

    nu_max: np.ndarray  #: upper wall ν_im > 0, eq. (9), [m/s, rad/s]
    a_max: np.ndarray  #: the rate bound a_i = min(a_im, a_decel,i) > 0, eq. (10), [m/s², rad/s²]
    j_max: np.ndarray  #: j_im > 0, the jerk bound |Δa_is| ≤ j_im τ_s, [m/s³, rad/s³]
    nu_min: np.ndarray  #: lower wall nu_min,i ≤ 0 (−ν_im for the paper's box), [m/s, rad/s]
    deadband: np.ndarray  #: |ν_ic| ≤ deadband_i counts as 0 (issue 8), [m/s, rad/s]


#: Rows of the law's packed limits (`velscale.scaling._jerk_support.block_limits`).
ROWS = 5


@_kernel
def brake_rate(e, j, dt):
    """The largest rate v ≥ 0 toward a point at distance e ≥ 0 that can still stop there (J1).

    v is the largest root of v² = 2 j (e − v dt): after moving v dt the remaining distance e' = e − v dt
    satisfies the braking condition v² ≤ 2 j e', i.e. v = 2 j e / (j dt + sqrt((j dt)² + 2 j e)) (the
    cancellation-free form). Also v dt ≤ e, so the point is never passed.
    """
    q = j * dt
    two_je = 2.0 * j * e
    return two_je / (q + math.sqrt(q * q + two_je))


@_kernel
def _live(v, db):
    """The command v after the deadband db ≥ 0 (|v| ≤ db counts as 0; untouched when db = 0)."""
    return 0.0 if db > 0.0 and abs(v) <= db else v


@_kernel
def jerk_row(c, prev, prev_rate, lim, dt, out, out_rate):
    """One sample of "I-jerk": ``(s_v, s_a, amp, rate)``; writes ν̄_s(t) into `out`, a_s(t) into `out_rate`.

    (J0) deadband, then prescale as method I (eq. 14-15; the box D_ν = ×_i [nu_min,i, ν_im]):
         ν̄*_c = s_v ν̄_c ∈ D_ν; Δ* = ν̄*_c − ν̄_s(t − τ_s) (eq. 16).
    (J2) progress plan along Δ*: σ' = clip(brake_rate(1, J_σ, dt), β − J_σ dt, min(A_σ, β + J_σ dt)),
         A_σ = min_i a_im/|Δ*_i|, J_σ = min_i j_im/|Δ*_i|, β the rate's component along Δ*;
         the desired rate is σ' Δ*; s_a = σ' dt (ν̄_s = prev + s_a Δ* when the rate is along Δ*).
    (J3)-(J4) per axis, clip the desired rate to the admissible interval: jerk, rate, the amplitude
         walls ν_im and nu_min,i as braking points, and braking at ν*_ic while that is still possible.
    (J5) ν̄_s = ν̄_s(t − τ_s) + a_s τ_s, clamped to D_ν (round-off only).
    """
    nu_max = lim.nu_max
    nu_min = lim.nu_min
    a_max = lim.a_max
    j_max = lim.j_max
    db = lim.deadband
    # (J0) deadband (issue 8), then the amplitude prescale, eq. (14)-(15), on the box's near side
    r_v = 1.0
    amp = np.int64(0)
    for i in range(4):
        v = _live(c[i], db[i])
        a = abs(v)
        wall = nu_max[i] if v >= 0.0 else -nu_min[i]  # 0 on a closed side: the ratio is inf
        amp |= np.int64(a > wall) << i
        r_v = max(r_v, a / wall)
    s_v = 1.0 / r_v if amp != 0 else 1.0
    # (J2) the progress plan along Δ* (weights 1/ν_im² make β unit-free)
    big = 0.0
    for i in range(4):
        big = max(big, abs(s_v * _live(c[i], db[i]) - prev[i]) / nu_max[i])
    sigma = 0.0
    if big > _DONE:
        a_sig = np.inf
        j_sig = np.inf
        num = 0.0
        den = 0.0
        for i in range(4):
            d = s_v * _live(c[i], db[i]) - prev[i]
            if d != 0.0:
                a_sig = min(a_sig, a_max[i] / abs(d))
                j_sig = min(j_sig, j_max[i] / abs(d))
            w = 1.0 / (nu_max[i] * nu_max[i])
            num += w * prev_rate[i] * d
            den += w * d * d
        beta = num / den
        sigma = min(brake_rate(1.0, j_sig, dt), a_sig, beta + j_sig * dt)  # (J1) on σ ∈ [0, 1]
        sigma = max(sigma, beta - j_sig * dt)  # a rate too fast to stop: brake at the jerk limit
    # (J3)-(J5) per axis
    rate = np.int64(0)
    for i in range(4):
        target = s_v * _live(c[i], db[i])
        d = target - prev[i]
        a0 = prev_rate[i]
        jd = j_max[i] * dt
        m = nu_max[i]
        m_lo = nu_min[i]
        lo = max(
            a0 - jd, -a_max[i], -brake_rate(prev[i] - m_lo, j_max[i], dt)
        )  # jerk, (10), wall nu_min
        hi = min(a0 + jd, a_max[i], brake_rate(m - prev[i], j_max[i], dt))  # jerk, (10), wall +ν_m
        stop = brake_rate(abs(d), j_max[i], dt)
        can_stop = stop >= abs(a0) - jd if d * a0 >= 0.0 else True
        if d > 0.0:  # (J4) stop at the target if still possible, else brake at the jerk limit;
            hi = min(hi, max(stop, a0 - jd))
            if a0 >= 0.0:  # and an axis already moving toward it never turns back
                lo = max(lo, 0.0)
        elif d < 0.0:
            lo = max(lo, min(-stop, a0 + jd))
            if a0 <= 0.0:
                hi = min(hi, 0.0)
        r = min(max(sigma * d, lo), hi)
        out_rate[i] = r
        v = min(max(prev[i] + r * dt, m_lo), m)  # (J5)
        if can_stop:  # r dt <= |d| exactly by (J1): remove the round-off that would pass the target
            v = min(v, target) if d > 0.0 else (max(v, target) if d < 0.0 else v)
        out[i] = v
        rate |= np.int64(v != target) << i
    return s_v, sigma * dt, amp, rate


@_kernel
def jerk_batch(c, prev, prev_rate, lim, dt, out, out_rate, s_v, s_a, amp, rate):
    """`jerk_row` over the rows of (n, 4) `c`, `prev`, `prev_rate` and (n,) `dt` (inputs validated)."""
    for k in range(c.shape[0]):
        s_v[k], s_a[k], amp[k], rate[k] = jerk_row(
            c[k], prev[k], prev_rate[k], lim, dt[k], out[k], out_rate[k]
        )


# ---------------------------------------------------------------------------------------------------
# Checked entry points (the public wrappers build the messages from the status codes).
# ---------------------------------------------------------------------------------------------------

STATUS_OK = 0
# 1 + i : c[i] is not finite
STATUS_BAD_DT = 13  # dt not finite and >= TINY, or some a_im dt, j_im dt < TINY
STATUS_BAD_TIME = 14  # t not finite or not later than t_prev


@_kernel
def dt_ok(lim, dt):
    """The shared interval rule `velscale.scaling._kernel_base.interval_ok` on the law's rates: the
    rate bounds a_i dt (eq. 13) and, this law's addition, the jerk bounds j_im dt (`lim`:
    `JerkKernelLimits`)."""
    floor = 1.0
    for i in range(4):
        floor = min(floor, lim.a_max[i], lim.j_max[i])
    return interval_ok(floor, dt)


@_kernel
def kernel_limits(lim3):
    """`JerkKernelLimits` of the rows of the packed limits [ν_m; a; j_m; nu_min; deadband] (views)."""
    return JerkKernelLimits(lim3[0], lim3[1], lim3[2], lim3[3], lim3[4])


# 5 + i  : prev[i] not finite;   9 + i : prev[i] outside [-ν_im, ν_im]
# 15 + i : prev_rate[i] not finite;  19 + i : |prev_rate[i]| > a_im;  23 + i : cannot stop at the wall
STATUS_RATE = 15
#: Slack of the wall check (`velscale.scaling.jerk.check_memory`): relative, and 4 ulp of ν_im.
WALL_SLACK = 1e-9
_ULPS = 4.0 * 2.220446049250313e-16


@_kernel
def law_row(lim3, c, prev, prev_rate, dt, out, out_rate):
    """Check one row (same rules as the public validation), then apply `jerk_row`.

    Returns ``(status, s_v, s_a, amp, rate)``; `out`, `out_rate` untouched when status ≠ 0.
    """
    lim = kernel_limits(lim3)
    for i in range(4):
        if not np.isfinite(c[i]):
            return 1 + i, 1.0, 1.0, 0, 0
    for i in range(4):
        if not np.isfinite(prev[i]):
            return 5 + i, 1.0, 1.0, 0, 0
    for i in range(4):
        if not lim.nu_min[i] <= prev[i] <= lim.nu_max[i]:
            return 9 + i, 1.0, 1.0, 0, 0
    if not dt_ok(lim, dt):
        return STATUS_BAD_DT, 1.0, 1.0, 0, 0
    for i in range(4):
        r = prev_rate[i]
        if not np.isfinite(r):
            return STATUS_RATE + i, 1.0, 1.0, 0, 0
        if abs(r) > lim.a_max[i]:
            return STATUS_RATE + 4 + i, 1.0, 1.0, 0, 0
        m = lim.nu_max[i]
        room = m - prev[i] if r > 0.0 else (prev[i] - lim.nu_min[i] if r < 0.0 else m)
        if r * r > 2.0 * lim.j_max[i] * (room + _ULPS * m) * (1.0 + WALL_SLACK):
            return STATUS_RATE + 8 + i, 1.0, 1.0, 0, 0
    s_v, s_a, amp, rate = jerk_row(c, prev, prev_rate, lim, dt, out, out_rate)
    return STATUS_OK, s_v, s_a, amp, rate


# ---------------------------------------------------------------------------------------------------
# The entries of `velscale.scaling.VelocityScaler(method="I-jerk")` (the registry's `LawBlock`).
# ---------------------------------------------------------------------------------------------------

#: Length of the block's state vector: [t_prev, ν̄_s (4), a_s (4)] (the registry's memory record
#: ("nu_s", "a_s") after the time).
STATE_SIZE = 9


@_kernel
def _block_step(lim3, state, c, t, hold, out):
    """One sample of the block: ``(status, s_v, s_a, amp, rate, dt)``, the statuses of
    `velscale.scaling._kernels` (1 + i: c[i] not finite; `STATUS_BAD_TIME`; `STATUS_BAD_DT`).

    On an invalid sample the memory (ν̄_s, a_s) is kept; with `hold`, `out` gets the last output
    ν̄_s and the clock advances when t and its interval are valid (as for the other laws).
    """
    lim = kernel_limits(lim3)
    dt = t - state[0]
    time_ok = np.isfinite(t) and dt > 0.0
    dt_good = time_ok and dt_ok(lim, dt)
    st = STATUS_OK
    for i in range(4):
        if not np.isfinite(c[i]):
            st = 1 + i
            break
    if st == STATUS_OK and not dt_good:
        st = STATUS_BAD_TIME if not time_ok else STATUS_BAD_DT
    if st != STATUS_OK:
        if hold:
            for i in range(4):
                out[i] = state[1 + i]
            if dt_good:
                state[0] = t
        return st, 1.0, 1.0, 0, 0, dt
    rate_out = np.empty(4)
    s_v, s_a, amp, rate = jerk_row(c, state[1:5], state[5:9], lim, dt, out, rate_out)
    state[0] = t
    for i in range(4):
        state[1 + i] = out[i]
        state[5 + i] = rate_out[i]
    return STATUS_OK, s_v, s_a, amp, rate, dt


# ---------------------------------------------------------------------------------------------------
# The scale stage of the compiled cascade (`velscale.control._kernels.scale`).
# ---------------------------------------------------------------------------------------------------

#: The code of "I-jerk" in the compiled cascade's `ScalerState.code` (the registry's
#: `LawBlock.cascade_code`); distinct from every code of `velscale.scaling._kernels.BUILTIN_CODES`.
CASCADE_CODE = 64


@njit(error_model="numpy")
def cascade_scale(lim3, nu_mem, rate_mem, c, dt, out):
    """The cascade's scale stage for "I-jerk": `jerk_row` on the memory (ν̄_s, a_s) = (`nu_mem`,
    `rate_mem`), both (4,) and advanced in place; ν̄_s(t) into `out`. Returns ``(s_v, s_a, amp,
    rate)``. `lim3` is the law's packed limits (`velscale.scaling._jerk_support.block_limits`); dt is not checked (the cascade's interval).

    The new rate is written over the old one: `jerk_row` reads all of a_s(t − τ_s) in (J2) before
    its per-axis loop, which reads a_is(t − τ_s) before it writes a_is(t), so the result is that of
    separate arrays (`_block_step`), bit for bit. Not inlined: the other laws' path stays small.
    """
    s_v, s_a, amp, rate = jerk_row(c, nu_mem, rate_mem, kernel_limits(lim3), dt, out, rate_mem)
    for i in range(4):
        nu_mem[i] = out[i]
    return s_v, s_a, amp, rate


@njit(error_model="numpy")
def block_step(law, lim3, state, c, t, hold, out):
    """`_block_step` with the argument list of `velscale.scaling._entries.scaler_step` (`law` is
    not read: the law is this file's), so that `VelocityScaler.step` calls either the same way.
    `lim3` is the law's packed limits (`velscale.scaling._jerk_support.block_limits`), `state` (9,) = [t_prev, ν̄_s, a_s]."""
    return _block_step(lim3, state, c, t, hold, out)


@njit(error_model="numpy")
def block_run(law, lim3, state, c, t, hold, out, diag, st, dt):
    """`block_step` over a time-major sequence, as `velscale.scaling._entries.scaler_run`: returns
    -1, or the index of the first invalid sample when `hold` is false (later ones not computed)."""
    for k in range(c.shape[0]):
        st[k], diag.s_v[k], diag.s_a[k], diag.amp[k], diag.rate[k], dt[k] = _block_step(
            lim3, state, c[k], t[k], hold, out[k]
        )
        if st[k] != STATUS_OK and not hold:
            return k
    return -1


# The entries inline `interval_ok` of `_kernel_base`: keep their on-disk cache in step with it.
refresh_stale_cache(
    [
        f
        for f in tuple(globals().values())
        if getattr(f, "_cache", None) is not None
        and getattr(getattr(f, "py_func", None), "__module__", None) == __name__
    ],
    ("velscale.scaling._kernel_base", "velscale._jit"),
)
