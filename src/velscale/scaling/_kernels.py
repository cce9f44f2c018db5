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

    nu_max: Any  #: ν_im of eq. (9), m/s or rad/s
    a_max: Any  #: a_im of eq. (10), m/s² or rad/s²
    inv_nu_max: Any  #: 1/ν_im
    inv_a_max: Any  #: 1/a_im


class ScalerMemory(NamedTuple):
    """The memory of the stateful block: views of its state vector [t_prev, ν̄_s(t_prev)]."""

    t: Any  #: (1,) time of the previous sample, s
    nu_s: Any  #: (4,) previous output ν̄_s, m/s and rad/s


class RowDiagnostics(NamedTuple):
    """Per-row outputs of `law_batch` and `scaler_run`, shape (n,) each."""

    s_v: Any
    s_a: Any
    amp: Any
    rate: Any


@_kernel
def unpack_limits(packed):  # type: ignore[no-untyped-def]
    """`KernelLimits` of views of the rows of `ScalingLimits.packed` (fields in record order)."""
    return KernelLimits(packed[0], packed[1], packed[2], packed[3])


@_kernel
def _memory(state):  # type: ignore[no-untyped-def]
    return ScalerMemory(state[:1], state[1:5])


# --------------------------------------------------------------------------------------------------
# the laws
# --------------------------------------------------------------------------------------------------


@_kernel
def no_scaling(c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """ν̄_s = ν̄_c (for debugging, spec §5.1); `amp` still reports violations of (9)."""
    amp = np.int64(0)
    for i in range(4):
        out[i] = c[i]
        amp |= np.int64(abs(c[i]) > lim.nu_max[i]) << i
    return 1.0, 1.0, amp, 0


@_kernel
def saturation(c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """ν_is = ν_im sat(ν_ic / ν_im), per component (paper §4, the baseline; spec §5.1)."""
    amp = np.int64(0)
    for i in range(4):
        v = c[i]
        m = lim.nu_max[i]
        amp |= np.int64(abs(v) > m) << i
        out[i] = min(max(v, -m), m)
    return 1.0, 1.0, amp, 0


@_kernel
def _prescale(c, lim):  # type: ignore[no-untyped-def]
    """s_v = 1/max(1, max_i |ν_ic|/ν_im) of eq. (14), the ratio, and the amplitude mask."""
    r_v = 1.0
    amp = np.int64(0)
    for i in range(4):
        a = abs(c[i])
        amp |= np.int64(a > lim.nu_max[i]) << i
        r_v = max(r_v, a * lim.inv_nu_max[i])
    return (1.0 / r_v if amp != 0 else 1.0), r_v, amp  # exactly 1 for a command inside D_ν


@_kernel
def _method_one(c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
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
        out[i] = min(max(x, -m), m)  # removes round-off only: (19) lies in D_ν
    # a select, not an early return (which would stop the batch loop from vectorising)
    return (_WIDE if max(r_v, r_a) > _RATIO_CAP else s_v), s_a, amp, rate


@_kernel
def _clip_rate(s, x, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """out_i = s·x_i clipped onto D_ν ∩ (prev + D_a) per axis (method II), and the rate mask."""
    rate = np.int64(0)
    for i in range(4):
        v = s * x[i]  # ν*_ic (15)
        d = lim.a_max[i] * dt  # ν̃_i (13); may be inf, and prev ± inf is ±inf (no NaN)
        lo = prev[i] - d
        hi = prev[i] + d
        rate |= np.int64((v > hi) | (v < lo)) << i
        m = lim.nu_max[i]
        out[i] = min(max(min(max(v, lo), hi), -m), m)
    return rate


@_kernel
def _method_two(c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """The common path of `method_two` (s_v = `_WIDE` when the prescale needs the rare branch)."""
    s_v, r_v, amp = _prescale(c, lim)  # (14)
    rate = _clip_rate(s_v, c, prev, lim, dt, out)  # (15), (22 corrected)
    return (_WIDE if r_v > _RATIO_CAP else s_v), 1.0, amp, rate


@_kernel
def method_one(c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """Method I (paper eq. 14-19): amplitude factor s_v, then one rate factor s_a on the change.

    s_v = 1/max(1, max_i |ν_ic|/ν_im)                        (14)
    ν̄*_c = s_v ν̄_c ∈ D_ν                                     (15)
    Δ* = ν̄*_c − ν̄_s(t−τ_s)                                   (16)
    s_a = 1/max(1, max_i |Δ*_i| / ν̃_i),  ν̃_i = a_im τ_s      (17), (13)
    ν̄_s = ν̄_s(t−τ_s) + s_a Δ*                                (18), (19)
    """
    r = _method_one(c, prev, lim, dt, out)
    return _wide(_ONE, c, prev, lim, dt, out) if r[0] == _WIDE else r


@_kernel
def method_two(c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """Method II (eq. 20-22 as corrected in spec §5.3): the exact QP solution, a clip per axis
    x_i = clip(ν*_ic, max(−ν_im, prev_i − ν̃_i), min(ν_im, prev_i + ν̃_i)) (proof in `scale_method_two`)."""
    r = _method_two(c, prev, lim, dt, out)
    return _wide(_TWO, c, prev, lim, dt, out) if r[0] == _WIDE else r


@_kernel
def apply_law(code, c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """The built-in law of `code` (a `velscale.scaling.registry` code) on one row; the cascade's seam."""
    if code == _ONE:
        return method_one(c, prev, lim, dt, out)
    if code == _TWO:
        return method_two(c, prev, lim, dt, out)
    if code == _SAT:
        return saturation(c, prev, lim, dt, out)
    return no_scaling(c, prev, lim, dt, out)


@_kernel
def _common(code, c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """`apply_law` without the rare branch (rows needing it come back with s_v = `_WIDE`)."""
    if code == _ONE:
        return _method_one(c, prev, lim, dt, out)
    if code == _TWO:
        return _method_two(c, prev, lim, dt, out)
    if code == _SAT:
        return saturation(c, prev, lim, dt, out)
    return no_scaling(c, prev, lim, dt, out)


# --------------------------------------------------------------------------------------------------
# the rare branch: any finite input. A quotient x/y of positive floats is kept as a key (e, r) with
# x/y = r·2^e, r ∈ [0.5, 1), which never overflows.
# --------------------------------------------------------------------------------------------------


@_kernel
def _qkey(num, den):  # type: ignore[no-untyped-def]
    """(e, r) with num/den = r·2^e, r ∈ [0.5, 1); (_ZERO_EXP, 0.0) for a zero quotient (den may be inf)."""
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
def _times_quotient(x, num, den, e_shift):  # type: ignore[no-untyped-def]
    """x · (num/den) · 2^e_shift from mantissas and exponents (the quotient need not be a float)."""
    mn, en = math.frexp(num)
    md, ed = math.frexp(den)
    mx, ex = math.frexp(x)
    return math.ldexp(mx * (mn / md), ex + en - ed + e_shift)


@_kernel
def _half_bound(a, dt):  # type: ignore[no-untyped-def]
    """ν̃/2 = a·dt/2 (eq. 13) without a spurious overflow (a·dt may exceed the float range)."""
    p = a * dt
    return 0.5 * p if p < np.inf else (0.5 * a) * dt  # a·dt overflowed: a > 1, so 0.5·a is exact


@_kernel
def _argmax_key(num, den):  # type: ignore[no-untyped-def]
    """Index of the largest quotient num_i/den_i of two 4-tuples (keys of `_qkey`)."""
    j, je, jr = 0, _ZERO_EXP, -1.0
    for i in range(4):
        e, r = _qkey(num[i], den[i])
        if e > je or (e == je and r > jr):
            j, je, jr = i, e, r
    return j


@_cold
def _wide(code, c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """Methods I and II (eq. 14-19, 20-22) for any finite input: the rare branch.

    Prescale: ν*_ic = ν_ic · ν_jm/|ν_jc| with j the axis of the largest |ν_ic|/ν_im (eq. 14-15),
    clamped to D_ν (round-off only). Method I then works with the halves h_i = Δ*_i/2 and
    w_i = ν̃_i/2, which never overflow: with j the axis of the largest |h_i|/w_i, s_a = w_j/|h_j| and
    prev_i + s_a Δ*_i = prev_i + 2 h_i w_j/|h_j| (eq. 17-19). A reported factor is at least the smallest
    positive float (the true one may be below 2^-1074). Method II clips ν̄*_c as in `method_two`.
    """
    nu = (lim.nu_max[0], lim.nu_max[1], lim.nu_max[2], lim.nu_max[3])
    mag = (abs(c[0]), abs(c[1]), abs(c[2]), abs(c[3]))
    amp = np.int64(0)
    for i in range(4):
        amp |= np.int64(mag[i] > nu[i]) << i
    star = np.empty(4)
    s_v = 1.0
    if amp == 0:  # inside D_ν: s_v = 1 exactly
        for i in range(4):
            star[i] = c[i]
    else:
        j = _argmax_key(mag, nu)
        for i in range(4):
            star[i] = min(max(_times_quotient(c[i], nu[j], mag[j], 0), -nu[i]), nu[i])
        mn, en = math.frexp(nu[j])
        md, ed = math.frexp(mag[j])
        s_v = max(math.ldexp(mn / md, en - ed), _SMALLEST)
    if code == _TWO:
        return s_v, 1.0, amp, _clip_rate(1.0, star, prev, lim, dt, out)
    h = (
        0.5 * star[0] - 0.5 * prev[0],
        0.5 * star[1] - 0.5 * prev[1],
        0.5 * star[2] - 0.5 * prev[2],
        0.5 * star[3] - 0.5 * prev[3],
    )  # Δ*/2 (16)
    w = (
        _half_bound(lim.a_max[0], dt),
        _half_bound(lim.a_max[1], dt),
        _half_bound(lim.a_max[2], dt),
        _half_bound(lim.a_max[3], dt),
    )  # ν̃/2 (13)
    habs = (abs(h[0]), abs(h[1]), abs(h[2]), abs(h[3]))
    rate = np.int64(0)
    for i in range(4):
        rate |= np.int64(habs[i] > w[i]) << i
    j = _argmax_key(habs, w)
    mn, en = math.frexp(w[j])
    md, ed = math.frexp(habs[j]) if habs[j] > 0.0 else (1.0, 0)
    s_a = math.ldexp(mn / md, en - ed)  # (17); 0 if it underflows
    if rate == 0 or s_a >= 1.0:  # the whole change fits (or round-off put the ratio at 1)
        for i in range(4):
            out[i] = star[i]
        return s_v, 1.0, amp, rate
    for i in range(4):
        x = prev[i] + _times_quotient(h[i], w[j], habs[j], 1)  # prev + 2 h_i s_a (18)-(19)
        out[i] = min(max(x, -nu[i]), nu[i])
    return s_v, max(s_a, _SMALLEST), amp, rate


# --------------------------------------------------------------------------------------------------
# validation folded into the compiled call, and the entry points for Python
# --------------------------------------------------------------------------------------------------


@_kernel
def dt_ok(lim, dt):  # type: ignore[no-untyped-def]
    """The one rule for a sampling interval: dt < inf and dt and every ν̃_i = a_im dt ≥ `TINY`.

    False for NaN. With it (and limits ≥ TINY) 1/dt and 1/ν̃_i are finite, which the laws rely on.
    `velscale.scaling.limits.dt_message` words the same rule for a message.
    """
    ok = (dt >= TINY) & (dt < np.inf)
    for i in range(4):
        ok &= lim.a_max[i] * dt >= TINY
    return ok


#: What `valid` and `status` check besides a finite command: `PREV_DT` a finite previous output and
#: a valid dt (a law without memory that was given them), `MEMORY` also the previous output in D_ν.
COMMAND, PREV_DT, MEMORY = 0, 1, 2


@_kernel
def valid(checks, c, prev, lim, dt):  # type: ignore[no-untyped-def]
    """Branch-free validity test of one row (`status` names the reason when it fails)."""
    ok = True
    for i in range(4):
        ok &= np.isfinite(c[i])
    if checks == MEMORY:
        for i in range(4):
            ok &= abs(prev[i]) <= lim.nu_max[i]  # false for NaN too
    elif checks == PREV_DT:
        for i in range(4):
            ok &= np.isfinite(prev[i])
    if checks != COMMAND:
        ok &= dt_ok(lim, dt)
    return ok


@_kernel
def status(checks, c, prev, lim, dt):  # type: ignore[no-untyped-def]
    """Status code of one row (`OK` when valid); what is checked: see `COMMAND`, `PREV_DT`, `MEMORY`."""
    for i in range(4):
        if not np.isfinite(c[i]):
            return 1 + i
    if checks != COMMAND:
        for i in range(4):
            if not np.isfinite(prev[i]):
                return 5 + i
    if checks == MEMORY:
        for i in range(4):
            if abs(prev[i]) > lim.nu_max[i]:
                return 9 + i
    if checks != COMMAND and not dt_ok(lim, dt):
        return BAD_DT
    return OK


@_kernel
def _registers(lim):  # type: ignore[no-untyped-def]
    return KernelLimits(
        (lim.nu_max[0], lim.nu_max[1], lim.nu_max[2], lim.nu_max[3]),
        (lim.a_max[0], lim.a_max[1], lim.a_max[2], lim.a_max[3]),
        (lim.inv_nu_max[0], lim.inv_nu_max[1], lim.inv_nu_max[2], lim.inv_nu_max[3]),
        (lim.inv_a_max[0], lim.inv_a_max[1], lim.inv_a_max[2], lim.inv_a_max[3]),
    )


@_kernel
def _call_row(row, c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """A user's row kernel `row` on one row (the `call` of `_bodies` for a user's law)."""
    return row(c, prev, lim, dt, out)


def _bodies(call: Any) -> tuple[Any, Any]:
    """The one-row and one-sample bodies around ``call(law, c, prev, lim, dt, out)``.

    Made twice: with `apply_law` (`law` a built-in code; cached) and with `_call_row` (`law` a user's
    row kernel; compiled per process). One source, no type dispatch inside compiled code.
    """

    @_kernel
    def row(law, checks, c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
        """Check one row, then apply the law: ``(status, s_v, s_a, amp, rate)``; `out` untouched on
        error."""
        st = status(checks, c, prev, lim, dt)
        if st != OK:
            return st, 1.0, 1.0, 0, 0
        s_v, s_a, amp, rate = call(law, c, prev, lim, dt, out)
        return OK, s_v, s_a, amp, rate

    @_kernel
    def step(law, lim, mem, c, t, hold, out):  # type: ignore[no-untyped-def]
        """One sample of the stateful block: dt = t − t_prev (eq. 13), the law, the memory advances.

        With invalid input the memory is kept and, when `hold` is true, `out` gets the last valid
        output (and t_prev advances if t and its interval were valid). Status `BAD_TIME`: t not
        finite or not later than t_prev; `BAD_DT`: dt breaks `dt_ok`. Returns
        ``(status, s_v, s_a, amp, rate, dt)``.
        """
        dt = t - mem.t[0]
        time_ok = np.isfinite(t) and dt > 0.0
        dt_good = time_ok and dt_ok(lim, dt)
        st = OK
        for i in range(4):
            if not np.isfinite(c[i]):
                st = 1 + i
                break
        if st == OK and not dt_good:
            st = BAD_TIME if not time_ok else BAD_DT
        if st != OK:
            if hold:
                for i in range(4):
                    out[i] = mem.nu_s[i]
                if dt_good:
                    mem.t[0] = t
            return st, 1.0, 1.0, 0, 0, dt
        s_v, s_a, amp, rate = call(law, c, mem.nu_s, lim, dt, out)
        mem.t[0] = t
        for i in range(4):
            mem.nu_s[i] = out[i]
        return OK, s_v, s_a, amp, rate, dt

    return row, step


_row, _step = _bodies(apply_law)
_row_user, _step_user = _bodies(_call_row)


@njit
def law_row(code, checks, c, prev, packed, dt, out):  # type: ignore[no-untyped-def]
    """`_row` for a built-in law, limits as `ScalingLimits.packed` (the cheapest call from Python)."""
    return _row(code, checks, c, prev, _registers(unpack_limits(packed)), dt, out)


@njit
def law_row_with(row, checks, c, prev, packed, dt, out):  # type: ignore[no-untyped-def]
    """`law_row` for a user's row kernel (compiled once per process)."""
    return _row_user(row, checks, c, prev, unpack_limits(packed), dt, out)


@_kernel
def _batch(code, checks, c, prev, lim, dt, out, diag):  # type: ignore[no-untyped-def]
    """Check and apply a built-in law to the rows of (n, 4) `c`, `prev` (any strides), (n,) `dt`.

    Returns ``(-1, 0)``, or ``(k, status)`` of the first bad row (later rows are not computed).
    Rows marked for the rare branch are redone in a second pass, outside the vectorised loop.
    """
    lim4 = _registers(lim)
    wide = 1.0
    for k in range(c.shape[0]):
        if not valid(checks, c[k], prev[k], lim4, dt[k]):
            return k, status(checks, c[k], prev[k], lim4, dt[k])
        s_v, diag.s_a[k], diag.amp[k], diag.rate[k] = _common(
            code, c[k], prev[k], lim4, dt[k], out[k]
        )
        diag.s_v[k] = s_v
        wide = min(wide, s_v)
    if wide == _WIDE:
        for k in range(c.shape[0]):
            if diag.s_v[k] == _WIDE:
                diag.s_v[k], diag.s_a[k], diag.amp[k], diag.rate[k] = _wide(
                    code, c[k], prev[k], lim, dt[k], out[k]
                )
    return -1, 0


@njit
def law_batch(code, checks, c, prev, lim, dt, out, diag):  # type: ignore[no-untyped-def]
    """`_batch` over a built-in law; the code is fixed outside the row loop (so that it vectorises)."""
    if code == _ONE:
        return _batch(_ONE, MEMORY, c, prev, lim, dt, out, diag)
    if code == _TWO:
        return _batch(_TWO, MEMORY, c, prev, lim, dt, out, diag)
    if code == _SAT:
        return _batch(_SAT, checks, c, prev, lim, dt, out, diag)
    return _batch(_NONE, checks, c, prev, lim, dt, out, diag)


@njit
def law_batch_with(row, checks, c, prev, lim, dt, out, diag):  # type: ignore[no-untyped-def]
    """`law_batch` for a user's row kernel (compiled once per process; no rare branch)."""
    for k in range(c.shape[0]):
        st, diag.s_v[k], diag.s_a[k], diag.amp[k], diag.rate[k] = _row_user(
            row, checks, c[k], prev[k], lim, dt[k], out[k]
        )
        if st != OK:
            return k, st
    return -1, 0


@njit
def check_batch(checks, c, prev, lim, dt):  # type: ignore[no-untyped-def]
    """The validation of `law_batch` without a law (for the QP formulation): ``(k, status)``."""
    for k in range(c.shape[0]):
        st = status(checks, c[k], prev[k], lim, dt[k])
        if st != OK:
            return k, st
    return -1, 0


@njit
def scaler_step(code, packed, state, c, t, hold, out):  # type: ignore[no-untyped-def]
    """`_step` from Python for a built-in law: `packed` is `ScalingLimits.packed`, `state` the
    block's vector [t_prev, ν̄_s(t_prev)]."""
    return _step(code, _registers(unpack_limits(packed)), _memory(state), c, t, hold, out)


@njit
def scaler_step_with(row, packed, state, c, t, hold, out):  # type: ignore[no-untyped-def]
    """`scaler_step` for a user's row kernel (compiled once per process)."""
    return _step_user(row, unpack_limits(packed), _memory(state), c, t, hold, out)


@njit
def scaler_run(code, packed, state, c, t, hold, out, diag, st, dt):  # type: ignore[no-untyped-def]
    """`_step` over a time-major sequence `c` (n, 4), `t` (n,), filling `diag`, status `st` and `dt`.

    Returns -1, or the index of the first invalid sample when `hold` is false (the memory then stays
    at the last valid sample and later samples are not computed).
    """
    lim = _registers(unpack_limits(packed))
    mem = _memory(state)
    for k in range(c.shape[0]):
        st[k], diag.s_v[k], diag.s_a[k], diag.amp[k], diag.rate[k], dt[k] = _step(
            code, lim, mem, c[k], t[k], hold, out[k]
        )
        if st[k] != OK and not hold:
            return k
    return -1


@njit
def scaler_run_with(row, packed, state, c, t, hold, out, diag, st, dt):  # type: ignore[no-untyped-def]
    """`scaler_run` for a user's row kernel (compiled once per process)."""
    lim = unpack_limits(packed)
    mem = _memory(state)
    for k in range(c.shape[0]):
        st[k], diag.s_v[k], diag.s_a[k], diag.amp[k], diag.rate[k], dt[k] = _step_user(
            row, lim, mem, c[k], t[k], hold, out[k]
        )
        if st[k] != OK and not hold:
            return k
    return -1


# --------------------------------------------------------------------------------------------------
# The previous seam of the compiled cascade (`velscale.control._kernels`), kept until it calls
# `apply_law(code, c, prev, limits.kernel, dt, out)`; remove then (with `velscale.scaling.methods`).
# --------------------------------------------------------------------------------------------------
METHOD_NONE, METHOD_SATURATION, METHOD_ONE, METHOD_TWO = _NONE, _SAT, _ONE, _TWO


@_kernel
def _arrays_limits(nu_max, a_max):  # type: ignore[no-untyped-def]
    return KernelLimits(
        nu_max,
        a_max,
        (1.0 / nu_max[0], 1.0 / nu_max[1], 1.0 / nu_max[2], 1.0 / nu_max[3]),
        (1.0 / a_max[0], 1.0 / a_max[1], 1.0 / a_max[2], 1.0 / a_max[3]),
    )


@_kernel
def scale_row(method, c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Deprecated seam: `apply_law` with the limits as two arrays."""
    return apply_law(method, c, prev, _arrays_limits(nu_max, a_max), dt, out)


@_kernel
def saturation_row(c, prev, nu_max, a_max, dt, out):  # type: ignore[no-untyped-def]
    """Deprecated seam: `saturation` with the limits as two arrays."""
    return saturation(c, prev, _arrays_limits(nu_max, a_max), dt, out)
