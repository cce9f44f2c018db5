"""Compiled cores of the scaling laws: one implementation of each law, used everywhere.

Each row kernel maps one reduced command ν̄_c = [u, p, q, r] to the scaled ν̄_s given the previous
output ν̄_s(t − τ_s), the limits ν_im, a_im and the sampling interval dt = τ_s (paper eq. 13). They check
nothing (the public wrappers in `velscale.scaling` validate, in the checked kernels at the end of this
module) and write into `out`.

All row kernels share the signature ``kernel(c, prev, nu_max, a_max, dt, out) -> (s_v, s_a, amp, rate)``
where `amp` and `rate` are 4-bit masks: bit i of `amp` is set when |ν_ic| > ν_im (the command violated
the amplitude limit (9) on axis i); bit i of `rate` is set when the change ν*_ic − prev_i exceeded
ν̃_i = a_im dt (the rate limit (12) bound axis i). Laws without a factor report 1.0.

`scale_row` dispatches on an integer method code so that compiled loops (the simulator) can call any
law; the batch kernels apply a row kernel to every row of an (n, 4) array.

Compilation: `_kernel` is `velscale._jit.njit` (nopython, on-disk cache, nogil, no fastmath) plus two
options measured to matter for the 10⁶-row batch (about 4× on this machine): ``error_model="numpy"``
(a division by zero would give inf instead of raising, which removes the exception branches that stop
LLVM from vectorising the four lanes) and ``inline="always"`` (row kernels are inlined into the loops
that call them, so no array view is reference-counted per row). The methods form their ratios with
the reciprocals 1/ν_im, 1/a_im, 1/τ_s (computed once per batch) instead of one division per axis; the
masks use exact comparisons. Inputs reach the kernels validated: finite, the limits, τ_s and every
ν̃_i = a_im τ_s normal floats (≥ `TINY`), so every reciprocal is finite and > 0.

Extreme inputs. The common path is exact to a few ulp while the ratios |ν_ic|/ν_im and |Δ*_i|/ν̃_i stay
below `_RATIO_CAP` = 2¹⁰⁰⁰ (then s_v, s_a ≥ 2⁻¹⁰⁰⁰ are normal floats) and Δ* does not overflow (an
overflowed Δ*_i makes its ratio inf, so the same test catches it). Anything else — commands or limits
near the float range, ν̃ tiny against |Δ*| — takes the rare branch `_method_one_wide` /
`_method_two_wide`, which works on mantissas and exponents (`math.frexp`) and on halves of Δ* so that
neither the ratios (up to 2²⁰⁴⁶) nor the factors (down to 2⁻²⁰⁴⁶) need to be representable: limits (9)
and (12) hold for any finite input. The wide kernels are ordinary (not inlined) functions, so the
vectorised loops only carry a compare and a cold call. All this file's kernels call only each other,
so Numba's per-file cache never goes stale across files.
"""

from __future__ import annotations

import math

import numpy as np

from velscale._jit import njit

#: `velscale._jit.njit` with ``error_model="numpy"`` and ``inline="always"`` (see module notes).
_kernel = njit(inline="always", error_model="numpy")
#: The rare branch: IEEE division, but not inlined (it stays out of the vectorised loops).
_wide = njit(error_model="numpy")


#: The smallest normal float: dt and every ν̃_i = a_im dt must reach it, so 1/dt and 1/ν̃_i are finite.
TINY = 2.2250738585072014e-308
#: 2**1000: a ratio above it (or an overflowed one) leaves the common path for the wide kernels.
_RATIO_CAP = 2.0**1000
#: The smallest positive float: the reported s_v or s_a when the true factor underflows.
_SMALLEST = 5e-324
#: s_v returned by the common path of a row that needs the wide kernel (its output is not written).
_WIDE = -1.0
#: Exponent of a zero quotient in `_qkey` (below any real one, which is >= -2100).
_ZERO_EXP = -100_000

METHOD_NONE = 0
METHOD_SATURATION = 1
METHOD_ONE = 2
METHOD_TWO = 3


@_kernel
def none_row(c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """ν̄_s = ν̄_c (no scaling; for debugging, spec §5.1). `amp` still reports violations of (9)."""
    amp = np.int64(0)
    for i in range(4):
        out[i] = c[i]
        amp |= np.int64(abs(c[i]) > nu_max[i]) << i
    return 1.0, 1.0, amp, 0


@_kernel
def saturation_row(c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """ν_is = ν_im sat(ν_ic / ν_im), per component (paper §4, the baseline; spec §5.1)."""
    amp = np.int64(0)
    for i in range(4):
        v = c[i]
        m = nu_max[i]
        amp |= np.int64(abs(v) > m) << i
        out[i] = min(max(v, -m), m)
    return 1.0, 1.0, amp, 0


@_kernel
def _recip(v):  # type: ignore[no-untyped-def]
    """(1/v_0, ..., 1/v_3): the reciprocals of the limits, computed once per batch."""
    return (1.0 / v[0], 1.0 / v[1], 1.0 / v[2], 1.0 / v[3])


@_kernel
def _amp_ratio(c, nu_max, inv_nu_max):  # type: ignore[no-untyped-def]
    """r_v = max(1, max_i |ν_ic|/ν_im), so that s_v = 1/r_v (eq. 14), and the amplitude mask.

    The mask compares |ν_ic| > ν_im exactly; the ratio uses the reciprocal 1/ν_im (a product is
    4-8× cheaper than a division in a batch, where 1/ν_im is computed once). It overflows to inf
    only for commands near the float range, which the callers send to the wide kernels.
    """
    r_v = 1.0
    amp = np.int64(0)
    for i in range(4):
        a = abs(c[i])
        amp |= np.int64(a > nu_max[i]) << i
        r_v = max(r_v, a * inv_nu_max[i])
    return r_v, amp


@_kernel
def _method_one(c, prev, nu_max, a_max, dt, inv_nu_max, inv_a_max, out):  # type: ignore[no-untyped-def]
    r_v, amp = _amp_ratio(c, nu_max, inv_nu_max)  # (14)
    s_v = 1.0 / r_v if amp != 0 else 1.0  # (14); exactly 1 for a command inside D_ν
    inv_dt = 1.0 / dt
    r_a = 1.0
    rate = np.int64(0)
    for i in range(4):
        d = abs(s_v * c[i] - prev[i])  # |Δ*_i|, (15)-(16); inf if it overflowed
        rate |= np.int64(d > a_max[i] * dt) << i  # beyond ν̃_i = a_im τ_s (13)
        # |Δ*_i| / ν̃_i (17); both reciprocals are finite and > 0, so an overflowed Δ*_i gives inf
        r_a = max(r_a, d * inv_dt * inv_a_max[i])
    s_a = 1.0 / r_a if rate != 0 else 1.0  # (17)
    for i in range(4):
        x = prev[i] + s_a * (s_v * c[i] - prev[i])  # (18)-(19)
        m = nu_max[i]
        out[i] = min(max(x, -m), m)
    # a ratio beyond 2^1000 (s_v or s_a would not be a normal float) or an overflowed Δ*: the row
    # goes to the wide kernel (a select, not a branch: an early return here costs the batch 4×)
    return (_WIDE if max(r_v, r_a) > _RATIO_CAP else s_v), s_a, amp, rate


@_kernel
def _method_two(c, prev, nu_max, a_max, dt, inv_nu_max, out):  # type: ignore[no-untyped-def]
    r_v, amp = _amp_ratio(c, nu_max, inv_nu_max)  # (14)
    s_v = 1.0 / r_v if amp != 0 else 1.0
    rate = np.int64(0)
    for i in range(4):
        x = s_v * c[i]  # (15)
        d = a_max[i] * dt  # ν̃_i, (13); may be inf, and prev ± inf is ±inf (no NaN)
        lo = prev[i] - d
        hi = prev[i] + d
        rate |= np.int64((x > hi) | (x < lo)) << i
        m = nu_max[i]
        out[i] = min(max(min(max(x, lo), hi), -m), m)  # clip onto D_ν ∩ (prev + D_a)
    # a prescale ratio beyond 2^1000 (or overflowed): the row goes to the wide kernel (a select)
    return (_WIDE if r_v > _RATIO_CAP else s_v), 1.0, amp, rate


# ---------------------------------------------------------------------------------------------------
# The rare branch: the same laws for any finite input (see the module notes). A quotient x/y of
# positive floats is kept as a key (e, r) with x/y = r 2^e, r in [0.5, 1), which never overflows.
# ---------------------------------------------------------------------------------------------------


@_kernel
def _qkey(num, den):  # type: ignore[no-untyped-def]
    """(e, r) with num/den = r·2^e, r ∈ [0.5, 1) (one rounding); (_ZERO_EXP, 0.0) for a zero quotient.

    `num` ≥ 0 finite, `den` > 0 (inf allowed: the quotient is then 0).
    """
    if num == 0.0 or den == np.inf:
        return _ZERO_EXP, 0.0
    mn, en = math.frexp(num)
    md, ed = math.frexp(den)
    r = mn / md  # in (0.5, 2)
    e = en - ed
    if r >= 1.0:
        r *= 0.5
        e += 1
    return e, r


@_kernel
def _above(e1, r1, e2, r2):  # type: ignore[no-untyped-def]
    """r1·2^e1 > r2·2^e2 for keys of `_qkey`."""
    return e1 > e2 or (e1 == e2 and r1 > r2)


@_kernel
def _scaled_quotient(num, den):  # type: ignore[no-untyped-def]
    """(q, e) with num/den = q·2^e, q ∈ (0.5, 2): a quotient that may lie outside the float range."""
    mn, en = math.frexp(num)
    md, ed = math.frexp(den)
    return mn / md, en - ed


@_kernel
def _times_quotient(x, q, e):  # type: ignore[no-untyped-def]
    """x·q·2^e with one rounding of the mantissa product and a gradual underflow at the end."""
    mx, ex = math.frexp(x)
    return math.ldexp(mx * q, ex + e)


@_wide
def _prescale_wide(c, nu_max, star):  # type: ignore[no-untyped-def]
    """s_v of eq. (14) and ν̄*_c = s_v ν̄_c (eq. 15) written into `star`, for any finite input.

    ν*_ic = ν_ic · ν_jm/|ν_jc| with j the axis of the largest ratio |ν_ic|/ν_im, formed from mantissas
    and exponents, so neither the ratio nor s_v has to be a float. Returns ``(s_v, amp)``; the reported
    s_v is at least the smallest positive float (the true factor may be below 2^-1074).
    """
    amp = np.int64(0)
    j = -1
    je = _ZERO_EXP
    jr = 0.0
    for i in range(4):
        a = abs(c[i])
        amp |= np.int64(a > nu_max[i]) << i
        e, r = _qkey(a, nu_max[i])
        if j < 0 or _above(e, r, je, jr):
            j, je, jr = i, e, r
    if amp == 0:  # inside D_ν: s_v = 1 exactly
        for i in range(4):
            star[i] = c[i]
        return 1.0, amp
    q, e = _scaled_quotient(nu_max[j], abs(c[j]))  # s_v = q 2^e
    for i in range(4):
        m = nu_max[i]  # ν̄*_c ∈ D_ν exactly in real arithmetic: the clamp removes round-off only
        star[i] = min(max(_times_quotient(c[i], q, e), -m), m)
    return max(math.ldexp(q, e), _SMALLEST), amp


@_kernel
def _half_bound(a, dt):  # type: ignore[no-untyped-def]
    """ν̃/2 = a·dt/2 (eq. 13) without a spurious overflow (a·dt may exceed the float range)."""
    p = a * dt
    if p < np.inf:
        return 0.5 * p
    return (0.5 * a) * dt  # a·dt overflowed, so a > 1 and halving a is exact; inf if still too big


@_wide
def _method_one_wide(c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Method I (eq. 14-19) for any finite input: the rare branch of `method_one_row`.

    Works with the halves h_i = Δ*_i/2 and w_i = ν̃_i/2, which never overflow, and with the keys of
    `_qkey` for the ratios |Δ*_i|/ν̃_i = |h_i|/w_i. With j the axis of the largest ratio,
    s_a = w_j/|h_j| and the step s_a Δ*_i = 2 h_i · w_j/|h_j| is formed from mantissas and exponents,
    so |ν_is − prev_i| ≤ ν̃_i holds to a few ulp even when s_a is below the float range (the reported
    s_a is then the smallest positive float).
    """
    s_v, amp = _prescale_wide(c, nu_max, out)  # out = ν̄*_c (14)-(15)
    rate = np.int64(0)
    j = -1
    je = _ZERO_EXP
    jr = 0.0
    for i in range(4):
        h = 0.5 * out[i] - 0.5 * prev[i]  # Δ*_i / 2 (16)
        w = _half_bound(a_max[i], dt)  # ν̃_i / 2 (13)
        rate |= np.int64(abs(h) > w) << i
        e, r = _qkey(abs(h), w)
        if j < 0 or _above(e, r, je, jr):
            j, je, jr = i, e, r
    if rate == 0:  # the whole change fits: ν̄_s = ν̄*_c (s_a = 1)
        return s_v, 1.0, amp, rate
    hj = abs(0.5 * out[j] - 0.5 * prev[j])
    q, e = _scaled_quotient(_half_bound(a_max[j], dt), hj)  # s_a = q 2^e (17)
    s_a = math.ldexp(q, e)  # < 1 up to round-off (some |Δ*_i| > ν̃_i); 0 if it underflows
    if s_a >= 1.0:
        return s_v, 1.0, amp, rate  # round-off put the ratio at 1: the change fits
    for i in range(4):
        h = 0.5 * out[i] - 0.5 * prev[i]
        x = prev[i] + _times_quotient(h, q, e + 1)  # prev + s_a Δ*_i = prev + 2 h_i s_a (18)-(19)
        m = nu_max[i]
        out[i] = min(max(x, -m), m)
    return s_v, max(s_a, _SMALLEST), amp, rate


@_wide
def _method_two_wide(c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Method II (eq. 20-22 corrected) for any finite input: the exact prescale, then the same clip."""
    s_v, amp = _prescale_wide(c, nu_max, out)  # out = ν̄*_c (14)-(15)
    rate = np.int64(0)
    for i in range(4):
        x = out[i]
        d = a_max[i] * dt
        lo = prev[i] - d
        hi = prev[i] + d
        rate |= np.int64((x > hi) | (x < lo)) << i
        m = nu_max[i]
        out[i] = min(max(min(max(x, lo), hi), -m), m)
    return s_v, 1.0, amp, rate


@_wide
def _wide_row(method, c, prev, nu_max, a_max, dt):  # type: ignore[no-untyped-def]
    """The wide kernel of `method` on 4-tuples: ``(s_v, s_a, amp, rate, x0, x1, x2, x3)``.

    Tuples in and out (no array views), so that the call in a cold branch of an inlined row kernel
    costs the hot path nothing: an array view passed to a function that is not inlined would be
    materialised and reference-counted on every row of a batch (measured 3-4× slower).
    """
    cc = np.empty(4)
    pp = np.empty(4)
    mm = np.empty(4)
    aa = np.empty(4)
    out = np.empty(4)
    for i in range(4):
        cc[i] = c[i]
        pp[i] = prev[i]
        mm[i] = nu_max[i]
        aa[i] = a_max[i]
    if method == METHOD_ONE:
        s_v, s_a, amp, rate = _method_one_wide(cc, pp, mm, aa, dt, out)
    else:
        s_v, s_a, amp, rate = _method_two_wide(cc, pp, mm, aa, dt, out)
    return s_v, s_a, amp, rate, out[0], out[1], out[2], out[3]


@_kernel
def _tuple4(x):  # type: ignore[no-untyped-def]
    return (x[0], x[1], x[2], x[3])


@_kernel
def _call_wide(method, c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Run `_wide_row` for a row of arrays and write its output into `out`."""
    s_v, s_a, amp, rate, x0, x1, x2, x3 = _wide_row(
        method, _tuple4(c), _tuple4(prev), _tuple4(nu_max), _tuple4(a_max), dt
    )
    out[0] = x0
    out[1] = x1
    out[2] = x2
    out[3] = x3
    return s_v, s_a, amp, rate


@_kernel
def method_one_row(c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Method I (paper eq. 14-19): amplitude factor s_v, then rate factor s_a on the change.

    s_v = 1/max(1, max_i |ν_ic|/ν_im)                        (14)
    ν̄*_c = s_v ν̄_c ∈ D_ν                                     (15)
    Δ* = ν̄*_c − ν̄_s(t−τ_s)                                   (16)
    s_a = 1/max(1, max_i |Δ*_i| / ν̃_i),  ν̃_i = a_im τ_s      (17), (13)
    ν̄_s = ν̄_s(t−τ_s) + s_a Δ*                                (18), (19)

    The ratios are formed with the reciprocals 1/ν_im, 1/a_im and 1/τ_s (within 3 ulp of the
    quotients); the masks use exact comparisons, and s_v = 1 (s_a = 1) exactly when no axis exceeds
    its limit. A final clamp to D_ν only removes floating-point round-off (the convex combination
    (19) lies in D_ν exactly in real arithmetic). A ratio above 2^1000, or an overflowed Δ*, sends
    the row to `_method_one_wide` (module notes), which keeps (9) and (12) for any finite input.
    """
    r = _method_one(c, prev, nu_max, a_max, dt, _recip(nu_max), _recip(a_max), out)
    if r[0] == _WIDE:
        return _call_wide(METHOD_ONE, c, prev, nu_max, a_max, dt, out)
    return r


@_kernel
def method_two_row(c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Method II (paper eq. 20-22 as corrected in spec §5.3): the exact QP solution.

    After the prescale (14)-(15), x = argmin ½‖x − ν̄*_c‖² over D_ν ∩ (ν̄_s(t−τ_s) + D_a), which is the
    per-component clip x_i = clip(ν*_ic, max(−ν_im, prev_i − ν̃_i), min(ν_im, prev_i + ν̃_i)).
    A prescale ratio above 2^1000 sends the row to `_method_two_wide` (module notes).
    """
    r = _method_two(c, prev, nu_max, a_max, dt, _recip(nu_max), out)
    if r[0] == _WIDE:
        return _call_wide(METHOD_TWO, c, prev, nu_max, a_max, dt, out)
    return r


@_kernel
def scale_row(method, c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Dispatch to the row kernel selected by the integer `method` code (METHOD_*)."""
    if method == METHOD_ONE:
        return method_one_row(c, prev, nu_max, a_max, dt, out)
    if method == METHOD_TWO:
        return method_two_row(c, prev, nu_max, a_max, dt, out)
    if method == METHOD_SATURATION:
        return saturation_row(c, prev, nu_max, a_max, dt, out)
    return none_row(c, prev, nu_max, a_max, dt, out)


# ---------------------------------------------------------------------------------------------------
# Checked entry points. The public wrappers call these so that validation (finiteness, dt > 0, the
# previous output inside D_ν) happens in the same compiled call as the law itself: one dispatch per
# call, no temporary arrays. A status code tells the wrapper what was wrong; it then builds the message.
# ---------------------------------------------------------------------------------------------------

STATUS_OK = 0
# 1 + i      : c[i] is not finite
# 5 + i      : prev[i] is not finite
# 9 + i      : prev[i] lies outside [-nu_max[i], nu_max[i]]
STATUS_BAD_DT = 13  # dt is not finite and >= TINY, or some a_max[i] * dt < TINY (see `dt_ok`)
STATUS_BAD_TIME = 14  # t is not finite or not later than t_prev (stateful block only)


@_kernel
def dt_ok(a_max, dt):  # type: ignore[no-untyped-def]
    """The rule for a sampling interval: dt finite and every one of dt, ν̃_i = a_im dt a normal float.

    False for NaN. With it (and limits >= TINY) 1/dt and 1/ν̃_i are finite, which the laws rely on.
    """
    ok = dt >= TINY and dt < np.inf
    for i in range(4):
        ok &= a_max[i] * dt >= TINY
    return ok


@_kernel
def check_row(method, c, prev, nu_max, a_max, dt):  # type: ignore[no-untyped-def]
    """Status code of one row of inputs (0 when valid); prev and dt matter for methods I and II only.

    dt must satisfy `dt_ok`: finite, and dt and every ν̃_i = a_im dt normal floats (≥ TINY).
    """
    for i in range(4):
        if not np.isfinite(c[i]):
            return 1 + i
    if method == METHOD_ONE or method == METHOD_TWO:  # noqa: SIM109 - plain compares for Numba
        for i in range(4):
            if not np.isfinite(prev[i]):
                return 5 + i
        for i in range(4):
            if abs(prev[i]) > nu_max[i]:
                return 9 + i
        if not dt_ok(a_max, dt):
            return STATUS_BAD_DT
    return STATUS_OK


@_kernel
def _rate_floor(a_max):  # type: ignore[no-untyped-def]
    """min(1, min_i a_im): `dt_ok` holds exactly when dt < inf and fl(dt · this) >= TINY.

    Rounding is monotone, so fl(a_im dt) >= fl(a_min dt) for every i, and dt >= fl(a_min dt) when
    a_min <= 1: one product per row replaces the five comparisons of `dt_ok` in the batch loops.
    """
    lo = 1.0
    for i in range(4):
        lo = min(lo, a_max[i])
    return lo


@_kernel
def row_ok(uses_prev, c, prev, nu_max, a_floor, dt):  # type: ignore[no-untyped-def]
    """Branch-free validity test of one row (`check_row` finds the reason when it fails).

    ``|prev_i| <= ν_im`` is false for NaN as well as for values outside the box; `a_floor` is
    `_rate_floor` of the rate limits (the dt rule of `dt_ok` in one product).
    """
    ok = True
    for i in range(4):
        ok &= np.isfinite(c[i])
    if uses_prev:
        for i in range(4):
            ok &= abs(prev[i]) <= nu_max[i]
        ok &= a_floor * dt >= TINY
        ok &= dt < np.inf
    return ok


@_kernel
def check_batch(method, c, prev, nu_max, a_max, dt):  # type: ignore[no-untyped-def]
    """`check_row` over the rows of (n, 4) `c`, `prev` and (n,) `dt`: ``(k, status)`` of the first bad
    row, or ``(-1, 0)``. The validation of `law_batch` without the law (for the QP formulation)."""
    for k in range(c.shape[0]):
        st = check_row(method, c[k], prev[k], nu_max, a_max, dt[k])
        if st != STATUS_OK:
            return k, st
    return -1, 0


@_kernel
def law_row(method, c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Check one row, then apply the law: ``(status, s_v, s_a, amp, rate)``; `out` untouched on error."""
    status = check_row(method, c, prev, nu_max, a_max, dt)
    if status != STATUS_OK:
        return status, 1.0, 1.0, 0, 0
    s_v, s_a, amp, rate = scale_row(method, c, prev, nu_max, a_max, dt, out)
    return STATUS_OK, s_v, s_a, amp, rate


@_wide
def _redo_wide(method, c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    """Second pass of a batch: the rows the common path marked with s_v = `_WIDE`, through the wide
    kernel. Kept out of the first loop, whose vectorised code a call would slow down 3-4×."""
    for k in range(c.shape[0]):
        if s_v[k] == _WIDE:
            s_v[k], s_a[k], amp[k], rate[k] = _call_wide(
                method, c[k], prev[k], nu_max, a_max, dt[k], out[k]
            )


@_kernel
def _batch_one(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    inv_m = _recip(nu_max)
    inv_a = _recip(a_max)
    a_lo = _rate_floor(a_max)
    wide = 1.0
    for k in range(c.shape[0]):
        if not row_ok(True, c[k], prev[k], nu_max, a_lo, dt[k]):
            return k, check_row(METHOD_ONE, c[k], prev[k], nu_max, a_max, dt[k])
        sv, s_a[k], amp[k], rate[k] = _method_one(
            c[k], prev[k], nu_max, a_max, dt[k], inv_m, inv_a, out[k]
        )
        s_v[k] = sv
        wide = min(wide, sv)  # _WIDE (< 0) once any row needs the wide kernel
    if wide == _WIDE:
        _redo_wide(METHOD_ONE, c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate)
    return -1, 0


@_kernel
def _batch_two(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    inv_m = _recip(nu_max)
    a_lo = _rate_floor(a_max)
    wide = 1.0
    for k in range(c.shape[0]):
        if not row_ok(True, c[k], prev[k], nu_max, a_lo, dt[k]):
            return k, check_row(METHOD_TWO, c[k], prev[k], nu_max, a_max, dt[k])
        sv, s_a[k], amp[k], rate[k] = _method_two(
            c[k], prev[k], nu_max, a_max, dt[k], inv_m, out[k]
        )
        s_v[k] = sv
        wide = min(wide, sv)  # _WIDE (< 0) once any row needs the wide kernel
    if wide == _WIDE:
        _redo_wide(METHOD_TWO, c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate)
    return -1, 0


@_kernel
def _batch_saturation(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    for k in range(c.shape[0]):
        if not row_ok(False, c[k], prev[k], nu_max, 1.0, dt[k]):
            return k, check_row(METHOD_SATURATION, c[k], prev[k], nu_max, a_max, dt[k])
        s_v[k], s_a[k], amp[k], rate[k] = saturation_row(
            c[k], prev[k], nu_max, a_max, dt[k], out[k]
        )
    return -1, 0


@_kernel
def _batch_none(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    for k in range(c.shape[0]):
        if not row_ok(False, c[k], prev[k], nu_max, 1.0, dt[k]):
            return k, check_row(METHOD_NONE, c[k], prev[k], nu_max, a_max, dt[k])
        s_v[k], s_a[k], amp[k], rate[k] = none_row(c[k], prev[k], nu_max, a_max, dt[k], out[k])
    return -1, 0


@_kernel
def law_batch(method, c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    """`law_row` over the rows of (n, 4) `c`, `prev` (any strides, e.g. broadcast views) and (n,) `dt`.

    Writes `out` (n, 4), `s_v`, `s_a` (n,) and the masks `amp`, `rate` (n,). Returns ``(-1, 0)`` when
    every row is valid, else ``(k, status)`` of the first bad row (later rows are not computed). The
    method is selected once, outside the row loop: a dispatch inside the loop stops LLVM from
    vectorising the row (measured 4× slower).
    """
    if method == METHOD_ONE:
        return _batch_one(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate)
    if method == METHOD_TWO:
        return _batch_two(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate)
    if method == METHOD_SATURATION:
        return _batch_saturation(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate)
    return _batch_none(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate)


@_kernel
def scaler_step(method, lim, state, c, t, hold, out):  # type: ignore[no-untyped-def]
    """One sample of the stateful block (`VelocityScaler.step`).

    `lim` is (2, 4) = [ν_m; a_m]; `state` is (5,) = [t_prev, ν̄_s(t_prev)]. With valid input the law
    runs with dt = t − t_prev (eq. 13), `out` gets ν̄_s(t) and the state advances. With invalid input
    the state is kept and, when `hold` is true, `out` gets the last valid output (and t_prev advances
    if t and its interval were valid). Status `STATUS_BAD_TIME`: t not finite or not later than
    t_prev; `STATUS_BAD_DT`: t later, but dt = t − t_prev breaks `dt_ok`. Returns
    ``(status, s_v, s_a, amp, rate, dt)``.
    """
    dt = t - state[0]
    time_ok = np.isfinite(t) and dt > 0.0
    dt_good = time_ok and dt_ok(lim[1], dt)  # false also for a later t whose dt breaks the rule
    status = STATUS_OK
    for i in range(4):
        if not np.isfinite(c[i]):
            status = 1 + i
            break
    if status == STATUS_OK and not dt_good:
        status = STATUS_BAD_TIME if not time_ok else STATUS_BAD_DT
    prev = state[1:5]
    if status != STATUS_OK:
        if hold:
            for i in range(4):
                out[i] = prev[i]
            if dt_good:
                state[0] = t
        return status, 1.0, 1.0, 0, 0, dt
    s_v, s_a, amp, rate = scale_row(method, c, prev, lim[0], lim[1], dt, out)
    state[0] = t
    for i in range(4):
        prev[i] = out[i]
    return STATUS_OK, s_v, s_a, amp, rate, dt


@_kernel
def scaler_run(method, lim, state, c, t, hold, out, s_v, s_a, amp, rate, status, dt):  # type: ignore[no-untyped-def]
    """`scaler_step` over a time-major sequence: `c` (n, 4), `t` (n,); fills the (n,) diagnostics.

    Returns -1, or the index of the first invalid sample when `hold` is false (the state then stays at
    the last valid sample and later samples are not computed).
    """
    for k in range(c.shape[0]):
        st, sv, sa, am, ra, d = scaler_step(method, lim, state, c[k], t[k], hold, out[k])
        status[k] = st
        s_v[k] = sv
        s_a[k] = sa
        amp[k] = am
        rate[k] = ra
        dt[k] = d
        if st != STATUS_OK and not hold:
            return k
    return -1
