"""The paper's laws on its symmetric 4-axis box: saturation, method I, method II, and the rare branch.

Row kernels of the contract in `velscale.scaling._kernels` (split from it): the common path of
methods I (eq. 14-19) and II (eq. 20-22 as corrected in spec §5.3), exact to a few ulp while every
ratio stays below 2¹⁰⁰⁰, and `_wide`, which redoes a row beyond that for any finite input.
"""

from __future__ import annotations

import math

import numpy as np

from velscale._jit import njit, refresh_stale_cache
from velscale.scaling._kernel_base import (
    _RATIO_CAP,
    _SMALLEST,
    _TWO,
    _WIDE,
    _ZERO_EXP,
)

_kernel = njit(inline="always", error_model="numpy")
_cold = njit(error_model="numpy")  # not inlined: the rare branch stays out of vectorised loops


@_kernel
def no_scaling(c, prev, lim, dt, out):
    """ν̄_s = ν̄_c (for debugging, spec §5.1); `amp` still reports violations of (9)."""
    amp = np.int64(0)
    for i in range(4):
        out[i] = c[i]
        amp |= np.int64(abs(c[i]) > lim.nu_max[i]) << i
    return 1.0, 1.0, amp, 0


@_kernel
def saturation(c, prev, lim, dt, out):
    """ν_is = ν_im sat(ν_ic / ν_im), per component (paper §4, the baseline; spec §5.1)."""
    amp = np.int64(0)
    for i in range(4):
        v = c[i]
        m = lim.nu_max[i]
        amp |= np.int64(abs(v) > m) << i
        out[i] = min(max(v, -m), m)
    return 1.0, 1.0, amp, 0


@_kernel
def _into_box(x, p, m):
    """x clamped to [min(−m, p), max(m, p)]: the axis's amplitude interval of D_ν (eq. 9), widened to
    a previous output p outside it (limits lowered in flight), which the laws then ramp toward D_ν
    at the rate limits instead of jumping. For |p| ≤ m exactly the clamp to [−m, m]."""
    return min(max(x, min(-m, p)), max(m, p))


@_kernel
def _t4(v):
    return (v[0], v[1], v[2], v[3])


@_kernel
def sample_constants(lim, dt):
    """What every row of one sample shares: (ν_im, 1/ν_im, ν̃_i = a_im τ_s (13), 1/a_im, 1/τ_s)."""
    a = _t4(lim.a_max)
    w = (a[0] * dt, a[1] * dt, a[2] * dt, a[3] * dt)
    return _t4(lim.nu_max), _t4(lim.inv_nu_max), w, _t4(lim.inv_a_max), 1.0 / dt


@_kernel
def _prescale(c, nu, inv_nu):
    """s_v = 1/max(1, max_i |ν_ic|/ν_im) of eq. (14) for the row `c` (a 4-tuple), its ratio and
    the amplitude mask. The quotient is formed always and then selected: no branch in a loop."""
    r_v = 1.0
    amp = np.int64(0)
    for i in range(4):
        a = abs(c[i])
        amp |= np.int64(a > nu[i]) << i
        r_v = max(r_v, a * inv_nu[i])
    q = 1.0 / r_v
    return (q if amp != 0 else 1.0), r_v, amp  # exactly 1 for a command inside D_ν


@_kernel
def _along(c, p, s_v, s_a, nu, i):
    """Axis i of method I's output: p_i + s_a (s_v c_i − p_i) (18)-(19), in the widened box
    (round-off only: (19) lies in D_ν, or on the ramp from outside it)."""
    return _into_box(p[i] + s_a * (s_v * c[i] - p[i]), p[i], nu[i])


@_kernel
def method_one_row(c, p, k):
    """Method I (eq. 14-19) on one row: `c`, `p` 4-tuples (ν̄_c, ν̄_s(t−τ_s)), `k` =
    `sample_constants`. Returns (ν̄_s as a 4-tuple, s_v, s_a, amp, rate, wide); `wide` when the
    row needs the rare branch (`_wide`).

    The one body of the law's common path: the row kernel `_method_one` calls it on its arrays,
    the flat batch (`velscale.scaling._flat`) on every row of a flattened batch. It takes and
    returns values, not arrays, so that a loop around it has no array to count references of and
    vectorises.
    """
    nu, inv_nu, w, inv_a, inv_dt = k
    s_v, r_v, amp = _prescale(c, nu, inv_nu)  # (14)
    r_a = 1.0
    rate = np.int64(0)
    for i in range(4):
        d = abs(s_v * c[i] - p[i])  # |Δ*_i|, (15)-(16); inf if it overflowed
        rate |= np.int64(d > w[i]) << i  # beyond ν̃_i = a_im τ_s (13)
        r_a = max(r_a, d * inv_dt * inv_a[i])  # |Δ*_i| / ν̃_i (17)
    q = 1.0 / r_a
    s_a = q if rate != 0 else 1.0  # (17)
    out = (
        _along(c, p, s_v, s_a, nu, 0),
        _along(c, p, s_v, s_a, nu, 1),
        _along(c, p, s_v, s_a, nu, 2),
        _along(c, p, s_v, s_a, nu, 3),
    )
    return out, s_v, s_a, amp, rate, max(r_v, r_a) > _RATIO_CAP


@_kernel
def _clip(s, x, p, nu, w, i):
    """Axis i of s·x clipped onto D_ν ∩ (p + D_a) (method II, eq. 22 corrected); `w` = ν̃ (13),
    which may be inf (p ± inf is ±inf, no NaN)."""
    return _into_box(min(max(s * x[i], p[i] - w[i]), p[i] + w[i]), p[i], nu[i])


@_kernel
def clip_rate(s, x, p, nu, w):
    """Method II's per-axis clip of s·x (4-tuples) and its rate mask: (output 4-tuple, rate)."""
    rate = np.int64(0)
    for i in range(4):
        v = s * x[i]  # ν*_ic (15)
        rate |= np.int64((v > p[i] + w[i]) | (v < p[i] - w[i])) << i
    out = (
        _clip(s, x, p, nu, w, 0),
        _clip(s, x, p, nu, w, 1),
        _clip(s, x, p, nu, w, 2),
        _clip(s, x, p, nu, w, 3),
    )
    return out, rate


@_kernel
def method_two_row(c, p, k):
    """Method II (eq. 14-15, 20-22 corrected) on one row, as `method_one_row`."""
    nu, inv_nu, w, _, _ = k
    s_v, r_v, amp = _prescale(c, nu, inv_nu)  # (14)
    out, rate = clip_rate(s_v, c, p, nu, w)  # (15), (22 corrected)
    return out, s_v, 1.0, amp, rate, r_v > _RATIO_CAP


@_kernel
def _put(out, v):
    for i in range(4):
        out[i] = v[i]


@_kernel
def _method_one(c, prev, lim, dt, out):
    """The common path of `method_one` (s_v = `_WIDE` when the row needs the rare branch)."""
    o, s_v, s_a, amp, rate, wide = method_one_row(_t4(c), _t4(prev), sample_constants(lim, dt))
    _put(out, o)
    # a select, not an early return (which would stop a batch loop from vectorising)
    return (_WIDE if wide else s_v), s_a, amp, rate


@_kernel
def _method_two(c, prev, lim, dt, out):
    """The common path of `method_two` (s_v = `_WIDE` when the prescale needs the rare branch)."""
    o, s_v, s_a, amp, rate, wide = method_two_row(_t4(c), _t4(prev), sample_constants(lim, dt))
    _put(out, o)
    return (_WIDE if wide else s_v), s_a, amp, rate


# --------------------------------------------------------------------------------------------------
# the rare branch: any finite input
# --------------------------------------------------------------------------------------------------


@_kernel
def _quotient(num, den):
    """num/den from mantissas and exponents (one rounding; a gradual underflow at the end)."""
    mn, en = math.frexp(num)
    md, ed = math.frexp(den)
    return math.ldexp(mn / md, en - ed)


@_kernel
def _times_quotient(x, num, den, e_shift):
    """x · (num/den) · 2^e_shift from mantissas and exponents (the quotient need not be a float)."""
    mn, en = math.frexp(num)
    md, ed = math.frexp(den)
    mx, ex = math.frexp(x)
    return math.ldexp(mx * (mn / md), ex + en - ed + e_shift)


@_kernel
def _half_bound(a, dt):
    """ν̃/2 = a·dt/2 (eq. 13) without a spurious overflow (a·dt may exceed the float range)."""
    p = a * dt
    return 0.5 * p if p < np.inf else (0.5 * a) * dt  # a·dt overflowed: a > 1, so 0.5·a is exact


@_kernel
def _argmax_key(num, den):
    """Index of the largest quotient num_i/den_i (the first on a tie), kept as a key (e, r) with
    num_i/den_i = r·2^e, r ∈ [0.5, 1), which never overflows; a zero quotient is below all others."""
    j, je, jr = 0, _ZERO_EXP, -1.0
    for i in range(4):
        e, r = _ZERO_EXP, 0.0
        if num[i] != 0.0 and den[i] != np.inf:
            mn, en = math.frexp(num[i])
            md, ed = math.frexp(den[i])
            r, e = mn / md, en - ed  # r in (0.5, 2)
            if r >= 1.0:
                r, e = 0.5 * r, e + 1
        if e > je or (e == je and r > jr):
            j, je, jr = i, e, r
    return j


@_cold
def _wide(code, c, prev, lim, dt, out):
    """Methods I and II (eq. 14-19, 20-22) for any finite input: the rare branch.

    Prescale: ν*_ic = ν_ic · ν_jm/|ν_jc| with j the axis of the largest |ν_ic|/ν_im (eq. 14-15),
    clamped to D_ν (round-off only). Method I then works with the halves h_i = Δ*_i/2 and
    w_i = ν̃_i/2, which never overflow: with j the axis of the largest |h_i|/w_i, s_a = w_j/|h_j| and
    prev_i + s_a Δ*_i = prev_i + 2 h_i w_j/|h_j| (eq. 17-19). A reported factor is at least the
    smallest positive float (the true one may be below 2^-1074). Method II clips ν̄*_c as `method_two`.
    """
    nu, mag, star, h, w = np.empty(4), np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    amp = np.int64(0)
    for i in range(4):
        nu[i], mag[i] = lim.nu_max[i], abs(c[i])
        amp |= np.int64(mag[i] > nu[i]) << i
    j = _argmax_key(mag, nu)
    s_v = 1.0 if amp == 0 else max(_quotient(nu[j], mag[j]), _SMALLEST)  # (14); exactly 1 in D_ν
    for i in range(4):  # (15)
        x = c[i] if amp == 0 else _times_quotient(c[i], nu[j], mag[j], 0)
        star[i] = min(max(x, -nu[i]), nu[i])
    if code == _TWO:
        o, rate = clip_rate(
            1.0, _t4(star), _t4(prev), _t4(lim.nu_max), sample_constants(lim, dt)[2]
        )
        _put(out, o)
        return s_v, 1.0, amp, rate
    rate = np.int64(0)
    for i in range(4):
        h[i] = 0.5 * star[i] - 0.5 * prev[i]  # Δ*_i/2 (16)
        w[i] = _half_bound(lim.a_max[i], dt)  # ν̃_i/2 (13)
        mag[i] = abs(h[i])
        rate |= np.int64(mag[i] > w[i]) << i
    j = _argmax_key(mag, w)
    s_a = _quotient(w[j], mag[j]) if rate != 0 else 1.0  # (17); 0 if it underflows
    if s_a >= 1.0:  # the whole change fits (or round-off put the ratio at 1)
        for i in range(4):
            out[i] = star[i]
        return s_v, 1.0, amp, rate
    for i in range(4):
        x = prev[i] + _times_quotient(h[i], w[j], mag[j], 1)  # prev + 2 h_i s_a (18)-(19)
        out[i] = _into_box(x, prev[i], nu[i])
    return s_v, max(s_a, _SMALLEST), amp, rate


@_kernel
def redo_wide(code, c, prev, lim, dt, out, diag, k):
    """Row k of a batch (rows `c`, `prev`, `out` of it) after the common path: when it was marked for
    the rare branch (s_v = `_WIDE`), `_wide` redoes it and writes its diagnostics into `diag`. The
    one second pass of every batch (`velscale.scaling._entries`, `velscale.scaling._flat`); a single
    row takes the branch in `velscale.scaling._kernels.apply_law`."""
    if diag.s_v[k] == _WIDE:
        diag.s_v[k], diag.s_a[k], diag.amp[k], diag.rate[k] = _wide(code, c, prev, lim, dt, out)


# `_wide` is cached on disk and inlines constants of `_kernel_base`: keep its cache in step.
refresh_stale_cache([_wide], ("velscale.scaling._kernel_base", "velscale._jit"))
