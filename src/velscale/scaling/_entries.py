"""The compiled entry points of the scaling package for Python: one row, a batch, the stateful block.

Each takes the code of a built-in law (`velscale.scaling.registry`; cached on disk) or, in its
``*_with`` twin, a user's compiled row kernel (compiled once per process: a kernel argument cannot
be cached). Validation happens in the same call (`velscale.scaling._kernels.status`); the limits
come as `ScalingLimits.packed`, the block's memory as its state vector [t_prev, ν̄_s(t_prev)], both
turned into named records at once.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from velscale._jit import njit, refresh_stale_cache
from velscale.scaling._kernels import (
    _NONE,
    _ONE,
    _SAT,
    _TWO,
    _WIDE,
    BAD_DT,
    BAD_TIME,
    MEMORY,
    OK,
    KernelLimits,
    _common,
    apply_law,
    axis_status,
    dt_ok,
    redo_wide,
    registers_packed,
    status,
    unpack_limits,
    valid,
)

_kernel = njit(inline="always", error_model="numpy")


class ScalerMemory(NamedTuple):
    """The memory of the stateful block: views of its state vector [t, ν̄_s] (1 + n entries)."""

    t: Any  #: (1,) time of the previous sample, s
    nu_s: Any  #: (n,) previous output ν̄_s, m/s and rad/s (n = 4 for the paper's axes)


class RowDiagnostics(NamedTuple):
    """Per-row outputs of `law_batch` and `scaler_run`, shape (n,) each."""

    s_v: Any
    s_a: Any
    amp: Any
    rate: Any


@_kernel
def _memory(state):
    return ScalerMemory(state[:1], state[1:])


@_kernel
def _t4(v):
    return (v[0], v[1], v[2], v[3])


@_kernel
def _registers(lim):
    """`lim` with 4-tuples for arrays (values in registers for a loop)."""
    return KernelLimits(
        _t4(lim.nu_max),
        _t4(lim.a_max),
        _t4(lim.inv_nu_max),
        _t4(lim.inv_a_max),
        _t4(lim.nu_min),
        _t4(lim.a_decel),
        _t4(lim.deadband),
        lim.a_floor,
        lim.general,
        lim.group,
        lim.g_nu_max,
        lim.g_a_max,
    )


@_kernel
def _call_row(row, c, prev, lim, dt, out):
    """A user's row kernel `row` on one row (the `call` of `_bodies` for a user's law)."""
    return row(c, prev, lim, dt, out)


def _bodies(call: Any) -> tuple[Any, Any, Any, Any]:
    """The one-row, one-sample, sequence and batch bodies around ``call(law, c, prev, lim, dt, out)``:
    made with `apply_law` (`law` a built-in code) and with `_call_row` (a user's row kernel)."""

    @_kernel
    def row(law, checks, c, prev, lim, dt, out):
        """Check one row, then apply the law: ``(status, s_v, s_a, amp, rate)``; `out` untouched on
        error."""
        st = status(checks, c, prev, lim, dt)
        if st != OK:
            return st, 1.0, 1.0, 0, 0
        s_v, s_a, amp, rate = call(law, c, prev, lim, dt, out)
        return OK, s_v, s_a, amp, rate

    @_kernel
    def step(law, lim, mem, c, t, hold, out):
        """One sample of the block: dt = t − t_prev (eq. 13), the law, the memory advances:
        ``(status, s_v, s_a, amp, rate, dt)``.

        Invalid input keeps the memory; with `hold`, `out` gets the last valid output (t_prev
        advances if t and dt were valid). `BAD_TIME`: t not finite or not after t_prev; `BAD_DT`:
        dt breaks `dt_ok`.
        """
        dt = t - mem.t[0]
        time_ok = np.isfinite(t) and dt > 0.0
        dt_good = time_ok and dt_ok(lim, dt)
        st = OK
        n = len(lim.nu_max)  # 4 (a constant) for the paper's limits in registers
        for i in range(n):
            if not np.isfinite(c[i]):
                st = axis_status(0, i)
                break
        if st == OK and not dt_good:
            st = BAD_TIME if not time_ok else BAD_DT
        if st != OK:
            if hold:
                for i in range(n):
                    out[i] = mem.nu_s[i]
                if dt_good:
                    mem.t[0] = t
            return st, 1.0, 1.0, 0, 0, dt
        s_v, s_a, amp, rate = call(law, c, mem.nu_s, lim, dt, out)
        mem.t[0] = t
        for i in range(n):
            mem.nu_s[i] = out[i]
        return OK, s_v, s_a, amp, rate, dt

    @_kernel
    def run(law, lim, mem, c, t, hold, out, diag, st, dt):
        """`step` over a time-major sequence `c` (n, 4), `t` (n,), filling `diag`, `st` and `dt`:
        -1, or without `hold` the index of the first invalid sample (later ones not computed)."""
        for k in range(c.shape[0]):
            st[k], diag.s_v[k], diag.s_a[k], diag.amp[k], diag.rate[k], dt[k] = step(
                law, lim, mem, c[k], t[k], hold, out[k]
            )
            if st[k] != OK and not hold:
                return k
        return -1

    @_kernel
    def batch(law, checks, c, prev, lim, dt, out, diag):
        """`row` over the rows of (n, m) `c`, `prev` and (n,) `dt`, filling `out` and `diag`:
        ``(-1, 0)``, or ``(k, status)`` of the first bad row (later rows are not computed)."""
        for k in range(c.shape[0]):
            st, diag.s_v[k], diag.s_a[k], diag.amp[k], diag.rate[k] = row(
                law, checks, c[k], prev[k], lim, dt[k], out[k]
            )
            if st != OK:
                return k, st
        return -1, 0

    return row, step, run, batch


_row, _step, _run, _batch_general = _bodies(apply_law)  # `_batch_general`: limits of `_general`
_row_user, _step_user, _run_user, _batch_user = _bodies(_call_row)


@njit
def law_row(code, checks, c, prev, packed, dt, out):
    """`_row` for a built-in law, limits as `ScalingLimits.packed` (the cheapest call from Python);
    4 axes in registers, n ≠ 4 as views of the rows of `packed` (issue 8)."""
    if packed.shape[1] == 4:
        return _row(code, checks, c, prev, registers_packed(packed), dt, out)
    return _row(code, checks, c, prev, unpack_limits(packed), dt, out)


@njit
def law_row_with(row, checks, c, prev, packed, dt, out):
    """`law_row` for a user's row kernel (compiled once per process)."""
    return _row_user(row, checks, c, prev, unpack_limits(packed), dt, out)


@_kernel
def _batch(code, checks, c, prev, lim, dt, out, diag):
    """`batch` of a built-in law on 4 axes in registers; rows marked for the rare branch are redone
    in a second pass, outside the row loop (one dt and contiguous rows take `_flat.law_batch_flat`)."""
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
    if wide == _WIDE:  # the rare branch, row by row (`_kernels.redo_wide`)
        for k in range(c.shape[0]):
            redo_wide(code, c[k], prev[k], lim, dt[k], out[k], diag, k)
    return -1, 0


@njit
def law_batch(code, checks, c, prev, lim, dt, out, diag):
    """`_batch` over a built-in law; the code is fixed outside the row loop (one branch per call)."""
    if lim.general and (code != _NONE or len(lim.nu_max) != 4):
        return _batch_general(code, checks, c, prev, lim, dt, out, diag)
    if code == _ONE:
        if checks == MEMORY:
            return _batch(_ONE, MEMORY, c, prev, lim, dt, out, diag)
        return _batch(_ONE, checks, c, prev, lim, dt, out, diag)
    if code == _TWO:
        if checks == MEMORY:
            return _batch(_TWO, MEMORY, c, prev, lim, dt, out, diag)
        return _batch(_TWO, checks, c, prev, lim, dt, out, diag)
    if code == _SAT:
        return _batch(_SAT, checks, c, prev, lim, dt, out, diag)
    return _batch(_NONE, checks, c, prev, lim, dt, out, diag)


@njit
def law_batch_with(row, checks, c, prev, lim, dt, out, diag):
    """`law_batch` for a user's row kernel (compiled once per process; no rare branch)."""
    return _batch_user(row, checks, c, prev, lim, dt, out, diag)


@njit
def check_batch(checks, c, prev, lim, dt):
    """The validation of `law_batch` without a law (for the QP formulation): ``(k, status)``."""
    for k in range(c.shape[0]):
        st = status(checks, c[k], prev[k], lim, dt[k])
        if st != OK:
            return k, st
    return -1, 0


@njit
def check_row(checks, c, prev, packed, dt):
    """`check_batch` of one row, limits as `ScalingLimits.packed`: the status (`OK` when valid)."""
    return status(checks, c, prev, unpack_limits(packed), dt)


@njit
def scaler_step(code, packed, state, c, t, hold, out):
    """`_step` from Python for a built-in law: `packed` is `ScalingLimits.packed` (n axes, as in
    `law_row`), `state` the block's vector [t_prev, ν̄_s(t_prev)] (1 + n entries)."""
    if packed.shape[1] == 4:
        return _step(code, registers_packed(packed), _memory(state), c, t, hold, out)
    return _step(code, unpack_limits(packed), _memory(state), c, t, hold, out)


@njit
def scaler_step_with(row, packed, state, c, t, hold, out):
    """`scaler_step` for a user's row kernel (compiled once per process)."""
    return _step_user(row, unpack_limits(packed), _memory(state), c, t, hold, out)


@njit
def scaler_run(code, packed, state, c, t, hold, out, diag, st, dt):
    """`scaler_step` over a time-major sequence (see `_bodies`)."""
    mem = _memory(state)
    if packed.shape[1] == 4:
        return _run(code, registers_packed(packed), mem, c, t, hold, out, diag, st, dt)
    return _run(code, unpack_limits(packed), mem, c, t, hold, out, diag, st, dt)


@njit
def scaler_run_with(row, packed, state, c, t, hold, out, diag, st, dt):
    """`scaler_run` for a user's row kernel (compiled once per process)."""
    return _run_user(row, unpack_limits(packed), _memory(state), c, t, hold, out, diag, st, dt)


# --------------------------------------------------------------------------------------------------
# the block's lean call: one workspace vector, the sample, a new output
# --------------------------------------------------------------------------------------------------

#: Header of a block's workspace (`workspace`): law code, hold flag (1.0: hold), number of axes n,
#: length of the state, rows of the packed limits; then the state and `ScalingLimits.packed`.
WS_CODE, WS_HOLD, WS_AXES, WS_STATE, WS_ROWS, WS_HEADER = 0, 1, 2, 3, 4, 5

#: Status of `scaler_fast` for a command whose length is not n (e.g. a 6-vector); nothing changed.
BAD_LENGTH = 15


def workspace(code: int, hold: bool, state: Any, packed: Any) -> Any:
    """A block's workspace for `scaler_fast`: header, a copy of `state`, a copy of `packed` (R, n)."""
    size, (rows, n) = state.shape[0], packed.shape
    ws = np.empty(WS_HEADER + size + rows * n)
    ws[:WS_HEADER] = code, float(hold), n, size, rows
    ws[WS_HEADER : WS_HEADER + size] = state
    ws[WS_HEADER + size :] = packed.reshape(-1)
    return ws


@njit
def scaler_fast(ws, c, t, out):
    """`scaler_step` of a built-in law with everything but the sample in one vector (`workspace`),
    the cheapest call to dispatch; same statuses and result, plus `BAD_LENGTH`."""
    n = c.shape[0]
    size = int(ws[WS_STATE])
    end = WS_HEADER + size
    if n != int(ws[WS_AXES]) or out.shape[0] != n:
        return BAD_LENGTH, 1.0, 1.0, 0, 0, 0.0
    packed = ws[end : end + int(ws[WS_ROWS]) * n].reshape((int(ws[WS_ROWS]), n))
    lim = registers_packed(packed)
    return _step(int(ws[WS_CODE]), lim, _memory(ws[WS_HEADER:end]), c, t, ws[WS_HOLD] != 0.0, out)


_FAST_SIGNATURE = (
    "Tuple((int64, float64, float64, int64, int64, float64))"
    "(float64[::1], float64[::1], float64, float64[::1])"
)


def fast_step() -> Any:
    """`scaler_fast` compiled for its one signature (C-contiguous float64 vectors, a float t) with
    compilation disabled: other input raises TypeError (the caller's general path). None without
    the JIT."""
    fast: Any = scaler_fast
    if not hasattr(fast, "compile"):
        return None
    if not fast.signatures:
        fast.compile(_FAST_SIGNATURE)  # from the on-disk cache after the first time
        fast.disable_compile()
    return fast


#: Set to any non-empty value to keep `VelocityScaler.step` on its Numba call path (`c_step`).
NO_C_STEP_ENV = "VELSCALE_NO_C_STEP"

_C_STEP: Any = ...  # `c_step`'s answer, once resolved


def c_step() -> Any:
    """The C call path of the block's lean step (`velscale.scaling._cstep.step`, bound to the
    ``@cfunc`` `velscale.scaling._ckernel.step_kernel`), or None (no JIT, extension not built, or
    ``VELSCALE_NO_C_STEP`` set at the first block): the block then uses `fast_step`, same bits."""
    global _C_STEP
    if _C_STEP is ...:
        _C_STEP = _load_c_step()
    return _C_STEP


def _load_c_step() -> Any:
    import importlib
    import os

    if os.environ.get(NO_C_STEP_ENV) or fast_step() is None:
        return None
    try:
        _cstep = importlib.import_module("velscale.scaling._cstep")
    except ImportError:  # built without a compiler: optional
        return None
    if getattr(_cstep, "ABI", None) != C_STEP_ABI:  # a stale build of another version
        return None
    from velscale.scaling._ckernel import step_kernel
    from velscale.scaling.step import ScalingStep

    _cstep.bind(step_kernel.address, ScalingStep)
    return _cstep.step


#: The interface version of `velscale.scaling._cstep` this module expects (its ``ABI``).
C_STEP_ABI = 1


# These kernels call those of `velscale.scaling._kernels`: keep their on-disk cache in step with
# that file (see `velscale._jit.refresh_stale_cache`).
refresh_stale_cache(
    [
        law_row,
        law_batch,
        check_batch,
        check_row,
        scaler_step,
        scaler_run,
        scaler_fast,
    ],
    ("velscale.scaling._kernels", "velscale._jit"),
)
