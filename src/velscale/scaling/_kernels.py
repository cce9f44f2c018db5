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
Kernels use ``error_model="numpy"`` and ``inline="always"`` (see `velscale._jit.njit`). The row loop
of a batch around them stays scalar (measured: LLVM does not vectorise it); the common batch of
methods I and II takes the flat loop of `velscale.scaling._flat`, which does.

Extreme inputs: the one rare branch. The common path is exact to a few ulp while every ratio
|ν_ic|/ν_im, |Δ*_i|/ν̃_i stays below 2¹⁰⁰⁰ (an overflowed Δ*_i gives an infinite ratio, so the same test
catches it). Otherwise the row is marked (s_v = `_WIDE`) and redone by `_wide` (`apply_law` for a
row, `redo_wide` for a batch), which forms s_v and s_a from mantissas and exponents (`math.frexp`)
and halves of Δ*, so that neither the ratios (up to 2²⁰⁴⁶) nor the factors (down to 2⁻²⁰⁴⁶) need to
be floats: (9) and (12) hold for any finite input.

The kernels live in three modules, re-exported here (this module is what other code imports):
`_kernel_base` (records, codes, validation), `_paper_laws` (the paper's laws and the rare branch),
`_general` (issue 8's general form). Callers of these kernels in other files keep their on-disk cache
in step through `velscale._jit.refresh_stale_cache` on this module, whose digest covers the three
(`KERNEL_SOURCES`).
"""

from __future__ import annotations

from velscale._jit import njit
from velscale.scaling._general import (
    _BISECT,
    _DOUBLE,
    _clip,
    _general,
    _group_eval,
    _project_group,
    _root,
    rate_interval,
)
from velscale.scaling._kernel_base import (
    _NONE,
    _ONE,
    _RATIO_CAP,
    _SAT,
    _SMALLEST,
    _TWO,
    _WIDE,
    _ZERO_EXP,
    BAD_DT,
    BAD_TIME,
    BALL_RTOL,
    BUILTIN_CODES,
    C_NONFINITE,
    COMMAND,
    MEMORY,
    OK,
    PACKED_ROWS,
    PREV_BALL,
    PREV_BOX,
    PREV_DT,
    PREV_NONFINITE,
    REDUCED_INDEX,
    TINY,
    KernelLimits,
    _first_of_group,
    axis_status,
    decode_status,
    dt_ok,
    expand_into,
    interval_ok,
    intervals_ok,
    reduce_into,
    registers_packed,
    status,
    unpack_limits,
    valid,
)
from velscale.scaling._paper_laws import (
    _argmax_key,
    _half_bound,
    _into_box,
    _method_one,
    _method_two,
    _quotient,
    _times_quotient,
    _wide,
    method_one_row,
    method_two_row,
    no_scaling,
    redo_wide,
    sample_constants,
    saturation,
)

_kernel = njit(inline="always", error_model="numpy")

#: The modules whose source the machine code of these kernels comes from (`velscale._jit.source_digest`
#: hashes them with this one, so a caller's cache registered on ``velscale.scaling._kernels`` follows
#: every one of them).
KERNEL_SOURCES = (
    "velscale.scaling._kernel_base",
    "velscale.scaling._paper_laws",
    "velscale.scaling._general",
)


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


__all__ = [
    "BAD_DT",
    "BAD_TIME",
    "BALL_RTOL",
    "BUILTIN_CODES",
    "COMMAND",
    "C_NONFINITE",
    "KERNEL_SOURCES",
    "MEMORY",
    "OK",
    "PACKED_ROWS",
    "PREV_BALL",
    "PREV_BOX",
    "PREV_DT",
    "PREV_NONFINITE",
    "REDUCED_INDEX",
    "TINY",
    "_BISECT",
    "_DOUBLE",
    "_NONE",
    "_ONE",
    "_RATIO_CAP",
    "_SAT",
    "_SMALLEST",
    "_TWO",
    "_WIDE",
    "_ZERO_EXP",
    "KernelLimits",
    "_argmax_key",
    "_clip",
    "_common",
    "_first_of_group",
    "_general",
    "_group_eval",
    "_half_bound",
    "_into_box",
    "_method_one",
    "_method_two",
    "_project_group",
    "_quotient",
    "_root",
    "_times_quotient",
    "_wide",
    "apply_law",
    "axis_status",
    "decode_status",
    "dt_ok",
    "expand_into",
    "interval_ok",
    "intervals_ok",
    "method_one",
    "method_one_row",
    "method_two",
    "method_two_row",
    "no_scaling",
    "rate_interval",
    "redo_wide",
    "reduce_into",
    "registers_packed",
    "sample_constants",
    "saturation",
    "status",
    "unpack_limits",
    "valid",
]
