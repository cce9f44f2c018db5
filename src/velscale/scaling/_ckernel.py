"""The block's lean step as a C callable: `scaler_fast` behind a Numba ``@cfunc`` on raw pointers.

`velscale.scaling._cstep` calls it through its address, so that one `VelocityScaler.step` is one C
call instead of a Numba dispatch. The body wraps the pointers as arrays and calls the compiled
`velscale.scaling._entries.scaler_fast` the Numba path calls: the same maths, the same bits. Imported
when a block makes its lean call; cached on disk like every kernel.
"""

from __future__ import annotations

from typing import Any

from numba import carray, cfunc, types
from numba.core.caching import FunctionCache

from velscale._jit import refresh_stale_cache
from velscale.scaling._entries import WS_AXES, WS_HEADER, WS_ROWS, WS_STATE, scaler_fast

#: Slots of the scalar output of `step_kernel`: s_v, s_a, amp_mask, rate_mask, dt, and a flag set to
#: 1.0 when the body ran to its end (a Numba error inside a cfunc is only printed, never raised: the
#: caller then takes the Numba path, which raises it).
SC_SV, SC_SA, SC_AMP, SC_RATE, SC_DT, SC_DONE, SC_SIZE = 0, 1, 2, 3, 4, 5, 6

_P = types.CPointer(types.float64)


def _step_kernel(ws, c, t, out, scalars):  # pragma: no cover - compiled, called from C
    """``scaler_fast(ws, c, t, out)`` on pointers: the status; s_v, s_a, masks, dt in `scalars`.

    `ws` is a block's workspace (`velscale.scaling._entries.workspace`), `c` and `out` n-vectors
    with n = ``ws[WS_AXES]`` (the caller checks the command's length against it).
    """
    head = carray(ws, WS_HEADER)
    n = int(head[WS_AXES])
    size = WS_HEADER + int(head[WS_STATE]) + int(head[WS_ROWS]) * n
    st, s_v, s_a, amp, rate, dt = scaler_fast(carray(ws, size), carray(c, n), t, carray(out, n))
    res = carray(scalars, SC_SIZE)
    res[SC_SV] = s_v
    res[SC_SA] = s_a
    res[SC_AMP] = amp
    res[SC_RATE] = rate
    res[SC_DT] = dt
    res[SC_DONE] = 1.0
    return st


class _CacheOf:
    """The on-disk cache of `_step_kernel` before it is compiled, for `refresh_stale_cache`."""

    def __init__(self, func: Any) -> None:
        self._cache = FunctionCache(func)


# A cfunc is compiled (or loaded from its cache) when it is made, and its machine code contains
# `scaler_fast` and the kernels of `_kernels`, which Numba's cache does not track: flush a stale
# cache first (`velscale._jit.refresh_stale_cache`), then compile.
refresh_stale_cache(
    [_CacheOf(_step_kernel)],
    ("velscale.scaling._entries", "velscale.scaling._kernels", "velscale._jit"),
)
step_kernel = cfunc(types.int64(_P, _P, types.float64, _P, _P), cache=True)(_step_kernel)
