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
masks use exact comparisons. Inputs reach the kernels validated: finite, limits and every
ν̃_i = a_im τ_s normal floats (≥ `TINY`), so no reciprocal overflows; a ratio that overflows because a
command is near the float range is capped, so s_v and s_a stay in (0, 1] for any finite input. All
this file's kernels call only each other, so Numba's per-file cache never goes stale across files.
"""

from __future__ import annotations

import numpy as np

from velscale._jit import njit

#: `velscale._jit.njit` with ``error_model="numpy"`` and ``inline="always"`` (see module notes).
_kernel = njit(inline="always", error_model="numpy")


#: The largest finite float: caps an overflowed ratio so that 1/ratio stays > 0 (subnormal).
_BIG = 1.7976931348623157e308
#: The smallest normal float: every ν̃_i = a_im dt must reach it, so 1/ν̃_i is finite.
TINY = 2.2250738585072014e-308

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
def _prescale(c, nu_max, inv_nu_max):  # type: ignore[no-untyped-def]
    """s_v of eq. (14) and the amplitude mask.

    The mask compares |ν_ic| > ν_im exactly; the ratio uses the reciprocal 1/ν_im (a product is
    4-8× cheaper than a division in a batch, where 1/ν_im is computed once). When no axis exceeds
    its limit, s_v is exactly 1, so a feasible command passes bit for bit.
    """
    r_v = 1.0
    amp = np.int64(0)
    for i in range(4):
        a = abs(c[i])
        amp |= np.int64(a > nu_max[i]) << i
        r_v = max(r_v, a * inv_nu_max[i])
    r_v = min(r_v, _BIG)  # an overflowed ratio (|ν_ic| near the float range) still gives s_v > 0
    return (1.0 / r_v if amp != 0 else 1.0), amp


@_kernel
def _method_one(c, prev, nu_max, a_max, dt, inv_nu_max, inv_a_max, out):  # type: ignore[no-untyped-def]
    s_v, amp = _prescale(c, nu_max, inv_nu_max)  # (14)
    inv_dt = 1.0 / dt
    r_a = 1.0
    rate = np.int64(0)
    for i in range(4):
        d = abs(s_v * c[i] - prev[i])  # |Δ*_i|, (15)-(16)
        rate |= np.int64(d > a_max[i] * dt) << i  # beyond ν̃_i = a_im τ_s (13)
        r_a = max(r_a, d * (inv_a_max[i] * inv_dt))  # |Δ*_i| / ν̃_i (17)
    r_a = min(r_a, _BIG)  # an overflowed ratio still gives s_a > 0
    s_a = 1.0 / r_a if rate != 0 else 1.0  # (17)
    for i in range(4):
        x = prev[i] + s_a * (s_v * c[i] - prev[i])  # (18)-(19)
        m = nu_max[i]
        out[i] = min(max(x, -m), m)
    return s_v, s_a, amp, rate


@_kernel
def _method_two(c, prev, nu_max, a_max, dt, inv_nu_max, out):  # type: ignore[no-untyped-def]
    s_v, amp = _prescale(c, nu_max, inv_nu_max)  # (14)
    rate = np.int64(0)
    for i in range(4):
        x = s_v * c[i]  # (15)
        d = a_max[i] * dt  # ν̃_i, (13)
        lo = prev[i] - d
        hi = prev[i] + d
        rate |= np.int64((x > hi) | (x < lo)) << i
        m = nu_max[i]
        out[i] = min(max(min(max(x, lo), hi), -m), m)  # clip onto D_ν ∩ (prev + D_a)
    return s_v, 1.0, amp, rate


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
    (19) lies in D_ν exactly in real arithmetic).
    """
    return _method_one(c, prev, nu_max, a_max, dt, _recip(nu_max), _recip(a_max), out)


@_kernel
def method_two_row(c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Method II (paper eq. 20-22 as corrected in spec §5.3): the exact QP solution.

    After the prescale (14)-(15), x = argmin ½‖x − ν̄*_c‖² over D_ν ∩ (ν̄_s(t−τ_s) + D_a), which is the
    per-component clip x_i = clip(ν*_ic, max(−ν_im, prev_i − ν̃_i), min(ν_im, prev_i + ν̃_i)).
    """
    return _method_two(c, prev, nu_max, a_max, dt, _recip(nu_max), out)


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


@_kernel
def scale_batch(method, c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    """Apply `scale_row` to each row of the (n, 4) arrays `c` and `prev` with per-row `dt` (n,)."""
    for k in range(c.shape[0]):
        s_v[k], s_a[k], amp[k], rate[k] = scale_row(
            method, c[k], prev[k], nu_max, a_max, dt[k], out[k]
        )


@_kernel
def all_finite(x):  # type: ignore[no-untyped-def]
    """True when every element of the 1-D array `x` is finite (cheaper than ``np.isfinite(x).all()``)."""
    for i in range(x.shape[0]):  # noqa: SIM110 - an explicit loop compiles to the cheapest code
        if not np.isfinite(x[i]):
            return False
    return True


# ---------------------------------------------------------------------------------------------------
# Checked entry points. The public wrappers call these so that validation (finiteness, dt > 0, the
# previous output inside D_ν) happens in the same compiled call as the law itself: one dispatch per
# call, no temporary arrays. A status code tells the wrapper what was wrong; it then builds the message.
# ---------------------------------------------------------------------------------------------------

STATUS_OK = 0
# 1 + i      : c[i] is not finite
# 5 + i      : prev[i] is not finite
# 9 + i      : prev[i] lies outside [-nu_max[i], nu_max[i]]
STATUS_BAD_DT = 13  # dt is not finite or not > 0
STATUS_BAD_TIME = 14  # t is not finite or does not increase (stateful block)


@_kernel
def check_row(method, c, prev, nu_max, a_max, dt):  # type: ignore[no-untyped-def]
    """Status code of one row of inputs (0 when valid); prev and dt matter for methods I and II only.

    dt must be finite, > 0 and large enough that every ν̃_i = a_im dt is a normal float (≥ TINY).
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
        if not (dt > 0.0 and dt < np.inf):
            return STATUS_BAD_DT
        for i in range(4):
            if not a_max[i] * dt >= TINY:
                return STATUS_BAD_DT
    return STATUS_OK


@_kernel
def row_ok(uses_prev, c, prev, nu_max, a_max, dt):  # type: ignore[no-untyped-def]
    """Branch-free validity test of one row (`check_row` finds the reason when it fails).

    ``|prev_i| <= ν_im`` is false for NaN as well as for values outside the box.
    """
    ok = True
    for i in range(4):
        ok &= np.isfinite(c[i])
    if uses_prev:
        for i in range(4):
            ok &= abs(prev[i]) <= nu_max[i]
            ok &= a_max[i] * dt >= TINY
        ok &= dt < np.inf
    return ok


@_kernel
def law_row(method, c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Check one row, then apply the law: ``(status, s_v, s_a, amp, rate)``; `out` untouched on error."""
    status = check_row(method, c, prev, nu_max, a_max, dt)
    if status != STATUS_OK:
        return status, 1.0, 1.0, 0, 0
    s_v, s_a, amp, rate = scale_row(method, c, prev, nu_max, a_max, dt, out)
    return STATUS_OK, s_v, s_a, amp, rate


@_kernel
def _batch_one(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    inv_m = _recip(nu_max)
    inv_a = _recip(a_max)
    for k in range(c.shape[0]):
        if not row_ok(True, c[k], prev[k], nu_max, a_max, dt[k]):
            return k, check_row(METHOD_ONE, c[k], prev[k], nu_max, a_max, dt[k])
        s_v[k], s_a[k], amp[k], rate[k] = _method_one(
            c[k], prev[k], nu_max, a_max, dt[k], inv_m, inv_a, out[k]
        )
    return -1, 0


@_kernel
def _batch_two(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    inv_m = _recip(nu_max)
    for k in range(c.shape[0]):
        if not row_ok(True, c[k], prev[k], nu_max, a_max, dt[k]):
            return k, check_row(METHOD_TWO, c[k], prev[k], nu_max, a_max, dt[k])
        s_v[k], s_a[k], amp[k], rate[k] = _method_two(
            c[k], prev[k], nu_max, a_max, dt[k], inv_m, out[k]
        )
    return -1, 0


@_kernel
def _batch_saturation(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    for k in range(c.shape[0]):
        if not row_ok(False, c[k], prev[k], nu_max, a_max, dt[k]):
            return k, check_row(METHOD_SATURATION, c[k], prev[k], nu_max, a_max, dt[k])
        s_v[k], s_a[k], amp[k], rate[k] = saturation_row(
            c[k], prev[k], nu_max, a_max, dt[k], out[k]
        )
    return -1, 0


@_kernel
def _batch_none(c, prev, nu_max, a_max, dt, out, s_v, s_a, amp, rate):  # type: ignore[no-untyped-def]
    for k in range(c.shape[0]):
        if not row_ok(False, c[k], prev[k], nu_max, a_max, dt[k]):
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
    if t itself was valid). Returns ``(status, s_v, s_a, amp, rate, dt)``.
    """
    dt = t - state[0]
    time_ok = np.isfinite(t) and dt > 0.0
    if time_ok:
        for i in range(4):
            time_ok = time_ok and lim[1, i] * dt >= TINY
    status = STATUS_OK
    for i in range(4):
        if not np.isfinite(c[i]):
            status = 1 + i
            break
    if status == STATUS_OK and not time_ok:
        status = STATUS_BAD_TIME
    prev = state[1:5]
    if status != STATUS_OK:
        if hold:
            for i in range(4):
                out[i] = prev[i]
            if time_ok:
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
