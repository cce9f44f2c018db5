"""The records, codes and checks every scaling kernel shares (split from `_kernels`).

`KernelLimits` is the limits as the kernels read them (`ScalingLimits.kernel`, `ScalingLimits.packed`
and `unpack_limits` / `registers_packed` from the packed array); the codes of the built-in laws and
the status codes; the validation folded into every compiled call (`status`, `valid`; `interval_ok`:
the one interval rule, `dt_ok` on a `KernelLimits`); the one map `REDUCED_INDEX` between ν and the
reduced ν̄ (`reduce_into`, `expand_into` in compiled code, `velscale.scaling._axes` in Python). The
contract of a row kernel: `velscale.scaling._kernels`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from velscale._jit import njit

_kernel = njit(inline="always", error_model="numpy")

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


#: Positions of the reduced axes ν̄ = [u, p, q, r] inside ν = [u, v, w, p, q, r] (paper eq. 6-8: the
#: vehicle is not commanded in sway v and heave w). The one map: a tuple, so compiled code reads it
#: as a constant; `velscale.scaling._axes` re-exports it for Python.
REDUCED_INDEX = (0, 3, 4, 5)


@_kernel
def reduce_into(nu, nubar):
    """ν̄ = ν[`REDUCED_INDEX`] into nubar[:4] (paper eq. 6-8)."""
    for k in range(4):
        nubar[k] = nu[REDUCED_INDEX[k]]


@_kernel
def expand_into(nubar, nu):
    """ν = [ū, 0, 0, p̄, q̄, r̄] into nu (6,) from ν̄ (paper eq. 8)."""
    nu[1] = 0.0
    nu[2] = 0.0
    for k in range(4):
        nu[REDUCED_INDEX[k]] = nubar[k]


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
# validation folded into the compiled call
# --------------------------------------------------------------------------------------------------


@_kernel
def interval_ok(floor, dt):
    """The one rule for a sampling interval τ_s = dt (eq. 13): dt < inf, and dt and every product
    r_i dt of the rates r_i it scales (the ν̃_i = a_im dt of eq. 13; j_im dt for "I-jerk") ≥ `TINY`.

    `floor` = min(1, min_i r_i) (`velscale.scaling._checks.rate_floor`). False for NaN. With it (and
    rates ≥ TINY) 1/dt and every 1/(r_i dt) are finite, which the laws rely on. One product decides
    it: rounding is monotone, so fl(r_i dt) ≥ fl(floor dt) for every i, and dt ≥ fl(floor dt) as
    floor ≤ 1. `velscale.scaling._checks.dt_message` words the part a dt breaks.
    """
    return (dt < np.inf) & (floor * dt >= TINY)


@_kernel
def dt_ok(lim, dt):
    """`interval_ok` on the limits' rates (``lim.a_floor`` = min(1, a_im, a_decel,i, group a_max))."""
    return interval_ok(lim.a_floor, dt)


@njit
def intervals_ok(floor, dt):
    """`interval_ok` of every entry of the 1-D array `dt` (a new bool array)."""
    ok = np.empty(dt.shape[0], dtype=np.bool_)
    for k in range(dt.shape[0]):
        ok[k] = interval_ok(floor, dt[k])
    return ok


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
