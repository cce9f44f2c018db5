"""The vectorised batch of methods I and II on the paper's limits: rows flattened, one dt.

`law_batch_flat` is what `velscale.scaling.laws` calls for the common batch (the paper's symmetric
4-axis box without groups, one dt for every row, C-contiguous rows): the rows (n, 4) come as flat
(4n,) vectors and the row loop is straight-line code with no exit, which LLVM vectorises across
rows (the row loop of `_entries.law_batch`, around the row kernels, stays scalar: 23 ns a row
against about 10 here; benchmarks/bench_scaling.py).

The loop bodies restate `velscale.scaling._kernels._method_one` (eq. 14-19) and `_method_two`
(eq. 14-15, 20-22 corrected) operation for operation, in the same order and with the same
rounding, so every result is bit for bit that of the row kernels (tests: "batch = rows" and the
flat-batch cases of ``tests/unit/test_scaling_batch_flat.py``). They are written out here, not
called, because the row kernels take row arrays: inlined into a loop, those calls keep LLVM from
vectorising it. What may be hoisted out of the loop is what does not change the value: 1/dt and
ν̃_i = a_im dt (eq. 13) are the same numbers for every row. Rows that need the rare branch
(`_kernels._wide`) and the search for the first bad row (`_kernels.status`) are done after the
loop, outside it.
"""

from __future__ import annotations

import numpy as np

from velscale._jit import njit, refresh_stale_cache
from velscale.scaling._kernels import (
    _ONE,
    _RATIO_CAP,
    _TWO,
    _WIDE,
    MEMORY,
    OK,
    _into_box,
    _wide,
    dt_ok,
    status,
)

_kernel = njit(inline="always", error_model="numpy")


@_kernel
def _t4(v):
    return (v[0], v[1], v[2], v[3])


@_kernel
def _rows(code, memory, c, prev, lim, dt, out, diag):
    """Method I (`code` = `_ONE`, as `_kernels._method_one`) or II (as `_kernels._method_two`) on
    every row; `code` and `memory` are constants at each call, so the loop has no branch left.
    Returns (all rows valid but for dt, some row needs the rare branch)."""
    nu, inv_nu, inv_a = _t4(lim.nu_max), _t4(lim.inv_nu_max), _t4(lim.inv_a_max)
    a = _t4(lim.a_max)
    w = (a[0] * dt, a[1] * dt, a[2] * dt, a[3] * dt)  # ν̃_i = a_im τ_s (13)
    inv_dt = 1.0 / dt
    ok = True
    wide = False
    for k in range(diag.s_v.shape[0]):
        j = 4 * k
        r_v = 1.0
        amp = np.int64(0)
        for i in range(4):
            x = c[j + i]
            p = prev[j + i]
            ok &= np.isfinite(x) & ((abs(p) <= nu[i]) if memory else np.isfinite(p))
            m = abs(x)
            amp |= np.int64(m > nu[i]) << i
            r_v = max(r_v, m * inv_nu[i])
        q = 1.0 / r_v  # formed always, selected: no branch in the loop
        s_v = q if amp != 0 else 1.0  # (14); exactly 1 for a command inside D_ν
        rate = np.int64(0)
        if code == _ONE:
            r_a = 1.0
            for i in range(4):
                d = abs(s_v * c[j + i] - prev[j + i])  # |Δ*_i| (15)-(16)
                rate |= np.int64(d > w[i]) << i
                r_a = max(r_a, d * inv_dt * inv_a[i])  # |Δ*_i| / ν̃_i (17)
            q = 1.0 / r_a
            s_a = q if rate != 0 else 1.0  # (17)
            for i in range(4):
                p = prev[j + i]
                x = p + s_a * (s_v * c[j + i] - p)  # (18)-(19)
                out[j + i] = _into_box(x, p, nu[i])
            big = max(r_v, r_a) > _RATIO_CAP
        else:
            s_a = 1.0
            for i in range(4):
                v = s_v * c[j + i]  # ν*_ic (15)
                p = prev[j + i]
                lo = p - w[i]
                hi = p + w[i]
                rate |= np.int64((v > hi) | (v < lo)) << i
                out[j + i] = _into_box(min(max(v, lo), hi), p, nu[i])  # (22 corrected)
            big = r_v > _RATIO_CAP
        wide |= big
        diag.s_v[k] = _WIDE if big else s_v
        diag.s_a[k] = s_a
        diag.amp[k] = amp
        diag.rate[k] = rate
    return ok, wide


# IEEE division: no zero-division test in the loop (one stops it from vectorising)
@njit(error_model="numpy")
def law_batch_flat(code, checks, c, prev, lim, dt, out, diag):
    """`velscale.scaling._entries.law_batch` of method I or II (`code`) for the paper's limits (not
    `general`), rows flattened: `c`, `prev`, `out` C-contiguous (4n,), one float `dt`.

    Same results bit for bit and the same ``(-1, 0)`` or ``(k, status)`` of the first bad row
    (`checks`: `MEMORY` or `PREV_DT`). Every row is computed (a bad row's output is garbage the
    caller does not return); only when some row is bad are the rows checked again one by one.
    """
    memory = checks == MEMORY
    if code == _ONE:
        if memory:
            ok, wide = _rows(_ONE, True, c, prev, lim, dt, out, diag)
        else:
            ok, wide = _rows(_ONE, False, c, prev, lim, dt, out, diag)
    elif memory:
        ok, wide = _rows(_TWO, True, c, prev, lim, dt, out, diag)
    else:
        ok, wide = _rows(_TWO, False, c, prev, lim, dt, out, diag)
    n = diag.s_v.shape[0]
    if not (ok and dt_ok(lim, dt)):
        for k in range(n):
            st = status(checks, c[4 * k : 4 * k + 4], prev[4 * k : 4 * k + 4], lim, dt)
            if st != OK:
                return k, st
    if wide:  # the rare branch (`_kernels._wide`), row by row
        for k in range(n):
            if diag.s_v[k] == _WIDE:
                j = 4 * k
                diag.s_v[k], diag.s_a[k], diag.amp[k], diag.rate[k] = _wide(
                    code, c[j : j + 4], prev[j : j + 4], lim, dt, out[j : j + 4]
                )
    return -1, 0


# `law_batch_flat` inlines kernels of `velscale.scaling._kernels`: keep its cache in step with them.
refresh_stale_cache([law_batch_flat], ("velscale.scaling._kernels", "velscale._jit"))
