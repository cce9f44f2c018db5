"""Compiled cores of the scaling laws and of the stateful block: one implementation, used everywhere.

A row kernel maps one reduced command ν̄_c = [u, p, q, r] to ν̄_s given the previous output
ν̄_s(t − τ_s), the limits and dt = τ_s (paper eq. 13); it checks nothing and writes into `out`:

    law(c, prev, lim, dt, out) -> (s_v, s_a, amp, rate)

`lim` is a `KernelLimits` record (built by `ScalingLimits`, field by name: ``lim.nu_max``,
``lim.inv_a_max``); `amp` and `rate` are 4-bit masks: bit i of `amp` is set when |ν_ic| > ν_im (the
command violated (9) on axis i), bit i of `rate` when the change exceeded ν̃_i = a_im dt ((12) bound
axis i). Laws without a factor report 1.0.

`apply_law(code, c, prev, lim, dt, out)` is the seam other compiled code (the cascade) calls: it
dispatches on the code that `velscale.scaling.registry` gives each built-in law. The entry points
for Python (`law_row`, `law_batch`, `scaler_step`, `scaler_run`) take either such a code (compiled
once, cached on disk) or the compiled row kernel of a user-registered law (a dispatcher argument:
Numba compiles that path once per process and cannot cache it).

Inputs reach the laws validated (`valid`): finite, the limits, dt and every ν̃_i = a_im dt normal
floats (≥ `TINY`), so 1/ν_im, 1/a_im and 1/dt are finite and > 0. The ratios of eq. (14) and (17)
use those reciprocals (one product per axis instead of a division; the masks use exact comparisons).
Kernels use ``error_model="numpy"`` and ``inline="always"`` (see `velscale._jit.njit`), so the batch
loops vectorise over the four lanes.

Extreme inputs: the one rare branch. The common path is exact to a few ulp while every ratio
|ν_ic|/ν_im, |Δ*_i|/ν̃_i stays below 2¹⁰⁰⁰ (an overflowed Δ*_i gives an infinite ratio, so the same test
catches it). Otherwise the row is marked (s_v = `_WIDE`) and redone by `_wide`, which forms s_v and s_a
from mantissas and exponents (`math.frexp`) and halves of Δ*, so that neither the ratios (up to
2²⁰⁴⁶) nor the factors (down to 2⁻²⁰⁴⁶) need to be floats: (9) and (12) hold for any finite input.
Every compiled function of the scaling package is in this file, so Numba's per-file cache of its
callers (`velscale.control`, `velscale.sim`) follows it (`velscale._jit.refresh_stale_cache`).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from velscale._jit import njit

_kernel = njit(inline="always", error_model="numpy")
_cold = njit(error_model="numpy")  # not inlined: the rare branch stays out of vectorised loops

#: The smallest normal float: dt and every ν̃_i = a_im dt must reach it, so 1/dt and 1/ν̃_i are finite.
TINY = 2.2250738585072014e-308
_RATIO_CAP = 2.0**1000  # a ratio above it (or an overflowed one) takes the rare branch
_SMALLEST = 5e-324  # the reported s_v or s_a when the true factor underflows
_WIDE = -1.0  # s_v of a row the common path leaves to the rare branch (its output is not written)
_ZERO_EXP = -100_000  # exponent of a zero quotient in `_qkey` (below any real one, >= -2100)

#: Codes of the built-in laws, in the order `velscale.scaling.registry` registers them (private to
#: the registry, which is the only reader of this table).
BUILTIN_CODES = {"none": 0, "saturation": 1, "I": 2, "II": 3}
_NONE, _SAT, _ONE, _TWO = 0, 1, 2, 3

OK = 0
# status 1 + i: c[i] not finite; 5 + i: prev[i] not finite; 9 + i: prev[i] outside [-ν_im, ν_im]
BAD_DT = 13  # dt breaks the rule of `dt_ok`
BAD_TIME = 14  # t not finite or not later than the previous sample (stateful block only)


class KernelLimits(NamedTuple):
    """The limits as the kernels read them, per reduced axis [u, p, q, r] (`ScalingLimits.kernel`)."""

    nu_max: Any  #: upper amplitude limit ν_im of eq. (9), m/s or rad/s
    a_max: Any  #: rate limit a_im of eq. (10) (while |ν_i| grows), m/s² or rad/s²
    inv_nu_max: Any  #: 1/ν_im
    inv_a_max: Any  #: 1/a_im
    nu_min: Any  #: lower amplitude limit (−ν_im unless asymmetric), ≤ 0
    a_decel: Any  #: rate limit while |ν_i| shrinks (a_im unless given)
    deadband: Any  #: |ν_ic| ≤ deadband_i counts as 0 (0 unless given)
    a_floor: Any  #: min(1, min_i a_im, min_i a_decel_i): the interval rule in one product (`dt_ok`)
    general: Any  #: True unless the paper's symmetric 4-axis box: nu_min, a_decel, deadband, groups
    #: or n != 4 take `_general`
    group: Any  #: index of the norm group of each axis (−1: none), as float
    g_nu_max: Any  #: the amplitude ball radius of each axis's group (inf: none)
    g_a_max: Any  #: the rate ball radius per second of each axis's group (inf: none)


#: Rows of `ScalingLimits.packed` (shape (PACKED_ROWS, n)): rows 0-6 the array fields of
#: `KernelLimits` in order (nu_max ... deadband), row 7 [a_floor, general, 0, ...] (n = 1: [a_floor];
#: such limits are always general), rows 8-10 group, g_nu_max, g_a_max.
PACKED_ROWS = 11


@_kernel
def unpack_limits(p):
    """`KernelLimits` of views of the rows of `ScalingLimits.packed` (fields in record order)."""
    general = p.shape[1] != 4 or p[7, 1] != 0.0
    return KernelLimits(
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7, 0], general, p[8], p[9], p[10]
    )


@_kernel
def registers_packed(p):
    """`unpack_limits` of 4-axis limits with 4-tuples of values for the rows (no views: a view costs
    a reference count); what the per-sample callers take (the block's step, the compiled cascade)."""
    return KernelLimits(
        (p[0, 0], p[0, 1], p[0, 2], p[0, 3]),
        (p[1, 0], p[1, 1], p[1, 2], p[1, 3]),
        (p[2, 0], p[2, 1], p[2, 2], p[2, 3]),
        (p[3, 0], p[3, 1], p[3, 2], p[3, 3]),
        (p[4, 0], p[4, 1], p[4, 2], p[4, 3]),
        (p[5, 0], p[5, 1], p[5, 2], p[5, 3]),
        (p[6, 0], p[6, 1], p[6, 2], p[6, 3]),
        p[7, 0],
        p[7, 1] != 0.0,
        (p[8, 0], p[8, 1], p[8, 2], p[8, 3]),  # values, not views (a view costs a reference count)
        (p[9, 0], p[9, 1], p[9, 2], p[9, 3]),
        (p[10, 0], p[10, 1], p[10, 2], p[10, 3]),
    )


# --------------------------------------------------------------------------------------------------
# the laws
# --------------------------------------------------------------------------------------------------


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
def _prescale(c, lim):
    """s_v = 1/max(1, max_i |ν_ic|/ν_im) of eq. (14), the ratio, and the amplitude mask."""
    r_v = 1.0
    amp = np.int64(0)
    for i in range(4):
        a = abs(c[i])
        amp |= np.int64(a > lim.nu_max[i]) << i
        r_v = max(r_v, a * lim.inv_nu_max[i])
    return (1.0 / r_v if amp != 0 else 1.0), r_v, amp  # exactly 1 for a command inside D_ν


@_kernel
def _method_one(c, prev, lim, dt, out):
    """The common path of `method_one` (s_v = `_WIDE` when the row needs the rare branch)."""
    s_v, r_v, amp = _prescale(c, lim)  # (14)
    inv_dt = 1.0 / dt
    r_a = 1.0
    rate = np.int64(0)
    for i in range(4):
        d = abs(s_v * c[i] - prev[i])  # |Δ*_i|, (15)-(16); inf if it overflowed
        rate |= np.int64(d > lim.a_max[i] * dt) << i  # beyond ν̃_i = a_im τ_s (13)
        r_a = max(r_a, d * inv_dt * lim.inv_a_max[i])  # |Δ*_i| / ν̃_i (17)
    s_a = 1.0 / r_a if rate != 0 else 1.0  # (17)
    for i in range(4):
        x = prev[i] + s_a * (s_v * c[i] - prev[i])  # (18)-(19)
        m = lim.nu_max[i]
        out[i] = _into_box(x, prev[i], m)  # round-off only: (19) lies in D_ν (or on the ramp)
    # a select, not an early return (which would stop the batch loop from vectorising)
    return (_WIDE if max(r_v, r_a) > _RATIO_CAP else s_v), s_a, amp, rate


@_kernel
def _clip_rate(s, x, prev, lim, dt, out):
    """out_i = s·x_i clipped onto D_ν ∩ (prev + D_a) per axis (method II), and the rate mask."""
    rate = np.int64(0)
    for i in range(4):
        v = s * x[i]  # ν*_ic (15)
        d = lim.a_max[i] * dt  # ν̃_i (13); may be inf, and prev ± inf is ±inf (no NaN)
        lo = prev[i] - d
        hi = prev[i] + d
        rate |= np.int64((v > hi) | (v < lo)) << i
        m = lim.nu_max[i]
        out[i] = _into_box(min(max(v, lo), hi), prev[i], m)
    return rate


@_kernel
def _method_two(c, prev, lim, dt, out):
    """The common path of `method_two` (s_v = `_WIDE` when the prescale needs the rare branch)."""
    s_v, r_v, amp = _prescale(c, lim)  # (14)
    rate = _clip_rate(s_v, c, prev, lim, dt, out)  # (15), (22 corrected)
    return (_WIDE if r_v > _RATIO_CAP else s_v), 1.0, amp, rate


@_kernel
def _common(code, c, prev, lim, dt, out):
    """The built-in law of `code` without the rare branch (a row that needs it gets s_v = `_WIDE`)."""
    if code == _ONE:
        return _method_one(c, prev, lim, dt, out)
    if code == _TWO:
        return _method_two(c, prev, lim, dt, out)
    if code == _SAT:
        return saturation(c, prev, lim, dt, out)
    return no_scaling(c, prev, lim, dt, out)


@_kernel
def apply_law(code, c, prev, lim, dt, out):
    """The built-in law of `code` (`velscale.scaling.registry`) on one row: the cascade's seam."""
    if lim.general and (code != _NONE or len(lim.nu_max) != 4):
        return _general(code, c, prev, lim, dt, out)
    r = _common(code, c, prev, lim, dt, out)
    return _wide(code, c, prev, lim, dt, out) if r[0] == _WIDE else r


@_kernel
def method_one(c, prev, lim, dt, out):
    """Method I (paper eq. 14-19): amplitude factor s_v, then one rate factor s_a on the change.

    s_v = 1/max(1, max_i |ν_ic|/ν_im)                        (14)
    ν̄*_c = s_v ν̄_c ∈ D_ν                                     (15)
    Δ* = ν̄*_c − ν̄_s(t−τ_s)                                   (16)
    s_a = 1/max(1, max_i |Δ*_i| / ν̃_i),  ν̃_i = a_im τ_s      (17), (13)
    ν̄_s = ν̄_s(t−τ_s) + s_a Δ*                                (18), (19)
    """
    return apply_law(_ONE, c, prev, lim, dt, out)


@_kernel
def method_two(c, prev, lim, dt, out):
    """Method II (eq. 20-22 as corrected in spec §5.3): the exact QP solution, one clip per axis
    x_i = clip(ν*_ic, max(−ν_im, prev_i − ν̃_i), min(ν_im, prev_i + ν̃_i)) (proof: `scale_method_two`)."""
    return apply_law(_TWO, c, prev, lim, dt, out)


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
        return s_v, 1.0, amp, _clip_rate(1.0, star, prev, lim, dt, out)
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


# --------------------------------------------------------------------------------------------------
# asymmetric box, deceleration limit, deadband (issue 8): the general form of the laws
# --------------------------------------------------------------------------------------------------


@_kernel
def rate_interval(p, a, d, dt):
    """[lo, hi]: the values n reachable from p within dt, rising at most at a, shrinking at most at d.

    A step p → n is admissible iff (p·n ≥ 0, |n| ≥ |p|) |n − p| ≤ a·dt; (p·n ≥ 0, |n| < |p|)
    |p − n| ≤ d·dt; (p·n < 0) |p|/d + |n|/a ≤ dt: decelerate to 0, then accelerate. For p ≥ 0 that is
    n ≤ p + a·dt and n ≥ p − d·dt while that is ≥ 0, else n ≥ −a·(dt − p/d); mirrored for p < 0.
    """
    q = abs(p)
    far = q + a * dt  # growing away from 0
    near = q - d * dt if q >= d * dt else -a * max(dt - q / d, 0.0)  # shrinking, maybe through 0
    return (near, far) if p >= 0.0 else (-far, -near)


@_kernel
def _clip(v, lo, hi):
    return min(max(v, lo), hi)


@_kernel
def _group_eval(c, p, lo, hi, idx, m, mu1, mu2, x):
    """x_J = clip((c_J + μ2 p_J)/(1 + μ1 + μ2), lo_J, hi_J) on the m axes J = idx[:m] (the minimiser
    of the Lagrangian of `_project_group` over the box); returns (‖x_J‖², ‖x_J − p_J‖²)."""
    inv = 1.0 / (1.0 + mu1 + mu2)
    s1 = 0.0
    s2 = 0.0
    for k in range(m):
        j = idx[k]
        v = _clip((c[j] + mu2 * p[j]) * inv, lo[j], hi[j])
        x[j] = v
        s1 += v * v
        s2 += (v - p[j]) * (v - p[j])
    return s1, s2


#: Bisection steps of `_project_group` per bracket (the bracket is [0, 1] or [h/2, h]: 2^-60 of it).
_BISECT = 60
#: Doublings of a bracket before a multiplier is taken as unbounded (a ball that only touches).
_DOUBLE = 200


@_kernel
def _inner_mu1(c, p, lo, hi, idx, m, mu2, r1sq, x):
    """μ1*(μ2) = argmax over μ1 ≥ 0 of the dual with μ2 fixed: 0 when ‖x(0, μ2)‖ ≤ R1, else the root
    of the nonincreasing ‖x(μ1, μ2)‖² − R1² (bracketed by doubling, then bisected)."""
    s1, _ = _group_eval(c, p, lo, hi, idx, m, 0.0, mu2, x)
    if s1 <= r1sq:
        return 0.0
    a, b = 0.0, 1.0
    for _k in range(_DOUBLE):
        s1, _ = _group_eval(c, p, lo, hi, idx, m, b, mu2, x)
        if s1 <= r1sq:
            break
        a, b = b, 2.0 * b
    for _k in range(_BISECT):
        mid = 0.5 * (a + b)
        if mid <= a or mid >= b:
            break
        s1, _ = _group_eval(c, p, lo, hi, idx, m, mid, mu2, x)
        if s1 <= r1sq:
            b = mid
        else:
            a = mid
    return b  # the feasible side


@_kernel
def _project_group(c, p, lo, hi, idx, m, r1, r2, out):
    """out_J = argmin ‖x − c_J‖ over the box [lo_J, hi_J] ∩ {‖x‖ ≤ r1} ∩ {‖x − p_J‖ ≤ r2} (one group of
    method II; p_J lies in all three sets, so the set is not empty). Derivation: `_general`."""
    r1sq, r2sq = r1 * r1, r2 * r2
    s1, s2 = _group_eval(c, p, lo, hi, idx, m, 0.0, 0.0, out)  # no ball active: the clip
    if s1 <= r1sq and s2 <= r2sq:
        return
    # the outer multiplier μ2 of the rate ball: φ'(μ2) = ‖x(μ1*(μ2), μ2) − p‖² − R2², nonincreasing
    mu1 = _inner_mu1(c, p, lo, hi, idx, m, 0.0, r1sq, out)
    _, s2 = _group_eval(c, p, lo, hi, idx, m, mu1, 0.0, out)
    if s2 > r2sq:
        a, b = 0.0, 1.0
        for _k in range(_DOUBLE):
            mu1 = _inner_mu1(c, p, lo, hi, idx, m, b, r1sq, out)
            _, s2 = _group_eval(c, p, lo, hi, idx, m, mu1, b, out)
            if s2 <= r2sq:
                break
            a, b = b, 2.0 * b
        for _k in range(_BISECT):
            mid = 0.5 * (a + b)
            if mid <= a or mid >= b:
                break
            mu1 = _inner_mu1(c, p, lo, hi, idx, m, mid, r1sq, out)
            _, s2 = _group_eval(c, p, lo, hi, idx, m, mu1, mid, out)
            if s2 <= r2sq:
                b = mid
            else:
                a = mid
        mu1 = _inner_mu1(c, p, lo, hi, idx, m, b, r1sq, out)
        _group_eval(c, p, lo, hi, idx, m, mu1, b, out)
    # feasibility to round-off: pull toward p (feasible) by the largest θ ∈ [0, 1] that keeps
    # ‖θd‖ ≤ R2 and ‖p + θd‖ ≤ R1, d = x − p (both sets convex and containing p)
    dd, pd, pp = 0.0, 0.0, 0.0
    for k in range(m):
        j = idx[k]
        d = out[j] - p[j]
        dd += d * d
        pd += p[j] * d
        pp += p[j] * p[j]
    if dd == 0.0:
        return
    theta = 1.0
    if dd > r2sq:
        theta = r2 / math.sqrt(dd)
    xx = pp + 2.0 * theta * pd + theta * theta * dd
    if xx > r1sq:
        cst = min(pp - r1sq, 0.0)
        disc = max(pd * pd - dd * cst, 0.0)
        theta = min(theta, max((-pd + math.sqrt(disc)) / dd, 0.0))
    if theta < 1.0:
        for k in range(m):
            j = idx[k]
            out[j] = _clip(p[j] + theta * (out[j] - p[j]), lo[j], hi[j])


@_cold
def _general(code, c, prev, lim, dt, out):
    """Saturation, method I and method II on n axes with nu_min, a_decel, the deadband and norm
    groups (issue 8; not in the paper). n = len(lim.nu_max); `lim.group` names each axis's group.

    Deadband: |ν_ic| ≤ deadband_i → 0, before the limits. Amplitude: the box [nu_min, nu_max] and per
    group g the ball ‖x_g‖ ≤ ν_g. Saturation clips per axis, then scales each group onto its ball
    (scaling toward 0 stays in the box, which contains 0). The prescale s_v is the largest factor in
    (0, 1] that puts s_v ν̄_c in the box and in every ball (eq. 14 with the box asymmetric and the
    balls: s_v ≤ ν_g/‖ν̄_c,g‖); the direction is kept.

    Method I: one s_a, the largest in (0, 1] with prev + s_a Δ* in every axis's `rate_interval`
    (eq. 17 with the exact zero-crossing rule) and in every rate ball, s_a ≤ a_g τ/‖Δ*_g‖; the step
    keeps its direction (eq. 18-19).

    Method II: the exact Euclidean projection of ν̄*_c = s_v ν̄_c onto the admissible set of the
    sample: per axis the interval B_i = [nu_min_i, nu_max_i] ∩ `rate_interval` (widened to prev),
    per group the amplitude ball and the rate ball ‖x_g − p_g‖ ≤ a_g τ. Groups are disjoint and the
    cost is separable, so the problem splits into one clip per ungrouped axis and one problem per
    group, min ½‖x − c‖² over B ∩ {‖x‖ ≤ R1} ∩ {‖x − p‖ ≤ R2} (`_project_group`). Its Lagrangian
    with multipliers μ1, μ2 ≥ 0 of the balls, minimised over the box, is separable again:
    x(μ) = clip((c + μ2 p)/(1 + μ1 + μ2), B) (the quadratic per axis has its vertex there). The
    dual g(μ1, μ2) is concave with ∂g/∂μ1 = ½(‖x(μ)‖² − R1²), ∂g/∂μ2 = ½(‖x(μ) − p‖² − R2²).
    Maximising over μ1 for fixed μ2 keeps concavity in μ2, so both one-dimensional derivatives are
    monotone: μ1*(μ2) is the root of the first (0 if negative at 0), found by bisection, and μ2 the
    root of ‖x(μ1*(μ2), μ2) − p‖² − R2² (0 if negative at 0), by an outer bisection. At the dual
    optimum x(μ) satisfies the KKT conditions and is the unique projection. Degenerate cases: a ball
    that only touches the rest (e.g. ‖proj_B(0)‖ = R1) has an unbounded multiplier: the bracket
    stops after `_DOUBLE` doublings; the result is then made feasible to round-off by pulling it
    toward p, which is feasible (the largest θ with p + θ(x − p) in both balls).

    From a previous output outside the box or a ball (limits lowered: set_limits) the box is
    widened to it, as in `_into_box`, and the ball to its norm, R1 = max(ν_g, ‖p_g‖): the output
    moves toward the limits at the rate limits and the distance never grows. Exact while the
    ratios stay inside the float range; beyond, the limits still hold.
    """
    n = len(lim.nu_max)
    x = np.empty(n)
    w = np.zeros(
        (8, n)
    )  # per group id: 0 ‖x_g‖², 1 ν_g, 2 a_g; per axis: 3 lo, 4 hi; 5 prev ‖p_g‖²
    idx = np.empty(n, dtype=np.int64)
    amp = np.int64(0)
    s_v = 1.0
    ng = 0
    for i in range(n):
        x[i] = 0.0 if abs(c[i]) <= lim.deadband[i] else c[i]
        hi, lo = lim.nu_max[i], lim.nu_min[i]
        amp |= np.int64((x[i] > hi) | (x[i] < lo)) << i
        if x[i] > hi:
            s_v = min(s_v, hi / x[i])
        elif x[i] < lo:
            s_v = min(s_v, lo / x[i])
        g = int(lim.group[i])
        if g >= 0:
            ng = max(ng, g + 1)
            w[1, g] = lim.g_nu_max[i]
            w[2, g] = lim.g_a_max[i]
    if code == _NONE:
        for i in range(n):
            out[i] = c[i]
    if ng > 0:  # the balls: norms of the box-prescaled command (no overflow), then s_v ≤ ν_g/‖x_g‖
        src = c if code == _NONE else x
        f = 1.0 if code == _NONE or code == _SAT else s_v  # noqa: SIM109 (Numba)
        for i in range(n):
            g = int(lim.group[i])
            if g >= 0:
                w[0, g] += (f * src[i]) * (f * src[i])
        r = 1.0
        for g in range(ng):
            norm = math.sqrt(w[0, g])
            if norm > f * w[1, g]:
                for i in range(n):
                    if int(lim.group[i]) == g:
                        amp |= np.int64(1) << i
                if code != _NONE and code != _SAT:
                    r = min(r, w[1, g] / norm)
        s_v *= r
    if code == _NONE:
        return 1.0, 1.0, amp, np.int64(0)
    if code == _SAT:
        for i in range(n):
            out[i] = min(max(x[i], lim.nu_min[i]), lim.nu_max[i])
        for i in range(n):
            g = int(lim.group[i])
            if g >= 0:
                w[5, g] += out[i] * out[i]
        for i in range(n):
            g = int(lim.group[i])
            if g >= 0 and w[5, g] > w[1, g] * w[1, g]:
                out[i] *= w[1, g] / math.sqrt(w[5, g])
        return 1.0, 1.0, amp, np.int64(0)
    rate = np.int64(0)
    s_a = 1.0
    for i in range(n):
        p = prev[i]
        lo, hi = rate_interval(p, lim.a_max[i], lim.a_decel[i], dt)
        star = min(max(s_v * x[i], lim.nu_min[i]), lim.nu_max[i])  # (15), round-off only
        x[i] = star
        rate |= np.int64((star > hi) | (star < lo)) << i
        if code == _TWO:  # nearest admissible point, per axis (a grouped axis: see below)
            out[i] = min(max(min(max(star, lo), hi), min(lim.nu_min[i], p)), max(lim.nu_max[i], p))
            w[3, i] = max(lo, min(lim.nu_min[i], p))
            w[4, i] = min(hi, max(lim.nu_max[i], p))
        elif star > hi:
            s_a = min(s_a, (hi - p) / (star - p))
        elif star < lo:
            s_a = min(s_a, (lo - p) / (star - p))
    if ng > 0:
        for g in range(ng):
            w[0, g] = 0.0
            w[5, g] = 0.0
            w[6, g] = 0.0
        for i in range(n):
            g = int(lim.group[i])
            if g >= 0:
                w[0, g] += x[i] * x[i]  # ‖ν̄*_c,g‖² (round-off beyond the ball: scaled below)
                w[5, g] += prev[i] * prev[i]
                w[6, g] += (x[i] - prev[i]) * (x[i] - prev[i])  # ‖Δ*_g‖²
        for g in range(ng):
            norm = math.sqrt(w[0, g])
            if norm > w[1, g]:  # round-off of s_v: onto the ball (toward 0, inside the box)
                k = w[1, g] / norm
                w[6, g] = 0.0
                for i in range(n):
                    if int(lim.group[i]) == g:
                        x[i] *= k
                        w[6, g] += (x[i] - prev[i]) * (x[i] - prev[i])
            r2 = w[2, g] * dt
            dn = math.sqrt(w[6, g])
            if dn > r2:
                for i in range(n):
                    if int(lim.group[i]) == g:
                        rate |= np.int64(1) << i
                if code == _ONE:
                    s_a = min(s_a, r2 / dn)
        if code == _TWO:
            for g in range(ng):
                m = 0
                for i in range(n):
                    if int(lim.group[i]) == g:
                        idx[m] = i
                        m += 1
                r1 = max(w[1, g], math.sqrt(w[5, g]))
                _project_group(x, prev, w[3], w[4], idx, m, r1, w[2, g] * dt, out)
    if code == _ONE:
        for i in range(n):
            v = prev[i] + s_a * (x[i] - prev[i])  # (18)-(19)
            lo, hi = rate_interval(prev[i], lim.a_max[i], lim.a_decel[i], dt)
            v = min(max(v, lo), hi)  # round-off only
            out[i] = min(max(v, min(lim.nu_min[i], prev[i])), max(lim.nu_max[i], prev[i]))
        return s_v, s_a, amp, rate
    return s_v, 1.0, amp, rate


# --------------------------------------------------------------------------------------------------
# validation folded into the compiled call, and the entry points for Python
# --------------------------------------------------------------------------------------------------


@_kernel
def dt_ok(lim, dt):
    """The one rule for a sampling interval: dt < inf and dt and every ν̃_i = a_im dt ≥ `TINY`.

    False for NaN. With it (and limits ≥ TINY) 1/dt and 1/ν̃_i are finite, which the laws rely on.
    One product decides it: rounding is monotone, so fl(a_im dt) ≥ fl(a_floor dt) for every i, and
    dt ≥ fl(a_floor dt) as a_floor = min(1, min_i a_im) ≤ 1. `velscale.scaling.limits.dt_message`
    words the same rule for a message.
    """
    return (dt < np.inf) & (lim.a_floor * dt >= TINY)


#: What `valid` and `status` check besides a finite command: `PREV_DT` a finite previous output and
#: a valid dt (a law without memory that was given them, or a rate law told to ramp from outside D_ν),
#: `MEMORY` also the previous output in D_ν.
COMMAND, PREV_DT, MEMORY = 0, 1, 2


@_kernel
def valid(checks, c, prev, lim, dt):
    """Branch-free validity test of one row of the paper's limits (`status` names the reason when it
    fails, for any limits)."""
    ok = True
    for i in range(4):
        ok &= np.isfinite(c[i])
    if checks == MEMORY:  # the paper's symmetric box: `valid` serves the paper's batch loop only
        for i in range(4):
            ok &= abs(prev[i]) <= lim.nu_max[i]  # false for NaN too
    elif checks == PREV_DT:
        for i in range(4):
            ok &= np.isfinite(prev[i])
    if checks != COMMAND:
        ok &= dt_ok(lim, dt)
    return ok


#: Kinds of an axis status (`axis_status`): a command entry not finite, a previous output entry
#: not finite, outside the box, outside its group's amplitude ball (i: the group's first axis).
C_NONFINITE, PREV_NONFINITE, PREV_BOX, PREV_BALL = 0, 1, 2, 3
#: Relative tolerance of a group's amplitude ball for a previous output (a norm is exact to a few
#: ulp only; `velscale.scaling.limits.BALL_RTOL`).
BALL_RTOL = 1e-12


@_kernel
def axis_status(kind, i):
    """The status code of `kind` on axis i: 1 + 4 kind + i for the first 4 axes and kinds 0-2 (the
    codes of the paper's axes, below `BAD_DT`), else 16 + 64 kind + i (`decode_status`)."""
    return 1 + 4 * kind + i if (i < 4 and kind < 3) else 16 + 64 * kind + i


def decode_status(st: int) -> tuple[int, int]:
    """(kind, axis) of an axis status code of `axis_status` (not `OK`, `BAD_DT`, `BAD_TIME`)."""
    return divmod(st - 1, 4) if st < BAD_DT else divmod(st - 16, 64)


@_kernel
def status(checks, c, prev, lim, dt):
    """Status code of one row (`OK` when valid); what is checked: see `COMMAND`, `PREV_DT`, `MEMORY`."""
    n = len(lim.nu_max)
    for i in range(n):
        if not np.isfinite(c[i]):
            return axis_status(C_NONFINITE, i)
    if checks != COMMAND:
        for i in range(n):
            if not np.isfinite(prev[i]):
                return axis_status(PREV_NONFINITE, i)
    if checks == MEMORY:
        for i in range(n):
            if not (lim.nu_min[i] <= prev[i] <= lim.nu_max[i]):
                return axis_status(PREV_BOX, i)
        if lim.general:
            for i in range(n):
                g = lim.group[i]
                if g >= 0.0 and _first_of_group(lim.group, i):
                    sq = 0.0
                    for j in range(i, n):
                        if lim.group[j] == g:
                            sq += prev[j] * prev[j]
                    if math.sqrt(sq) > lim.g_nu_max[i] * (1.0 + BALL_RTOL):
                        return axis_status(PREV_BALL, i)
    if checks != COMMAND and not dt_ok(lim, dt):
        return BAD_DT
    return OK


@_kernel
def _first_of_group(group, i):
    """True when axis i is the first axis of its group."""
    for j in range(i):  # noqa: SIM110 (Numba: no generator in all())
        if group[j] == group[i]:
            return False
    return True
