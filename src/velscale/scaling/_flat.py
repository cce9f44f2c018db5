"""The vectorised batch of methods I and II on the paper's limits: rows flattened, one dt.

`law_batch_flat` is what `velscale.scaling.laws` calls for the common batch (the paper's symmetric
4-axis box without groups, one dt for every row, C-contiguous rows): the rows (n, 4) come as flat
(4n,) vectors and the row loop is straight-line code with no exit, which LLVM vectorises across
rows (the row loop of `_entries.law_batch`, around the row kernels, stays scalar;
benchmarks/bench_scaling.py times both).

The loop body is the law's own: `_kernels.method_one_row` (eq. 14-19) or `method_two_row` (eq.
14-15, 20-22 corrected), the functions the row kernels `_method_one` / `_method_two` call, so every
result is bit for bit that of the row kernels (tests: "batch = rows" and the flat-batch cases of
``tests/unit/test_scaling_batch_flat.py``). They take and return values (4-tuples), not row arrays:
inlined into this loop, a call taking row views would count references per row and keep LLVM from
vectorising it. `sample_constants` (1/dt and ν̃_i = a_im dt, eq. 13) is formed once per call: the
same numbers for every row. Rows that need the rare branch (`_kernels.redo_wide`) and the search for
the first bad row (`_kernels.status`) are done after the loop, outside it.
"""

from __future__ import annotations

import numpy as np

from velscale._jit import njit, refresh_stale_cache
from velscale.scaling._kernels import (
    _ONE,
    _TWO,
    _WIDE,
    MEMORY,
    OK,
    dt_ok,
    method_one_row,
    method_two_row,
    redo_wide,
    sample_constants,
    status,
)

_kernel = njit(inline="always", error_model="numpy")


@_kernel
def _rows(code, memory, c, prev, lim, dt, out, diag):
    """Method I (`code` = `_ONE`) or II on every row, through the law's one body
    (`_kernels.method_one_row` / `method_two_row`, which the row kernels call too); `code`
    and `memory` are constants at each call, so the loop has no branch left.
    Returns (all rows valid but for dt, some row needs the rare branch)."""
    k = sample_constants(lim, dt)  # the same numbers for every row
    nu = k[0]
    ok = True
    wide = False
    for r in range(diag.s_v.shape[0]):
        j = 4 * r
        for i in range(4):
            x = c[j + i]
            p = prev[j + i]
            ok &= np.isfinite(x) & ((abs(p) <= nu[i]) if memory else np.isfinite(p))
        cj = (c[j], c[j + 1], c[j + 2], c[j + 3])
        pj = (prev[j], prev[j + 1], prev[j + 2], prev[j + 3])
        if code == _ONE:
            o, s_v, s_a, amp, rate, big = method_one_row(cj, pj, k)
        else:
            o, s_v, s_a, amp, rate, big = method_two_row(cj, pj, k)
        for i in range(4):
            out[j + i] = o[i]
        wide |= big
        diag.s_v[r] = _WIDE if big else s_v
        diag.s_a[r] = s_a
        diag.amp[r] = amp
        diag.rate[r] = rate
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
            j = 4 * k
            redo_wide(code, c[j : j + 4], prev[j : j + 4], lim, dt, out[j : j + 4], diag, k)
    return -1, 0


# `law_batch_flat` inlines kernels of `velscale.scaling._kernels`: keep its cache in step with them.
refresh_stale_cache([law_batch_flat], ("velscale.scaling._kernels", "velscale._jit"))
