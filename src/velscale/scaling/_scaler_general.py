"""The paths of `VelocityScaler.step` for samples its lean call does not take, and invalid samples.

`velscale.scaling.scaler.VelocityScaler` inherits them (`GeneralSteps`): the lean call (C or Numba,
`velscale.scaling._entries.c_step` / `fast_step`) hands a sample here when it is not a C-contiguous
float64 vector of the block's length with a real time (another dtype or layout, a list, a 6-vector
[u, v, w, p, q, r], named axes), or when the law has its own entries ("I-jerk", a user's row
kernel); and an invalid sample comes here for its error message or its hold record.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.scaling import _kernels as K
from velscale.scaling._axes import entry_message, expand, reduced
from velscale.scaling.limits import ScalingLimits, dt_message, real_array
from velscale.scaling.registry import Law
from velscale.scaling.step import ScalingStep

__all__ = ["GeneralSteps"]

_F64 = np.dtype(np.float64)
_F64_SCALAR = np.float64
_ndarray = np.ndarray
_empty = np.empty
_new = tuple.__new__


class GeneralSteps:
    """The general and invalid-sample paths of `VelocityScaler.step` (a mixin: the block's state is
    in the slots of `velscale.scaling.scaler.VelocityScaler`)."""

    __slots__ = ("_faults", "_fresh")  # the state it writes (the rest: `VelocityScaler.__slots__`)

    _faults: int
    _fresh: tuple[float, FloatArray]
    _hold: bool
    _law: Law
    _limit_arg: Any  # the packed limits (`VelocityScaler._use`)
    _limits: ScalingLimits
    _n: int
    _row: Any
    _state: FloatArray
    _step: Any
    _timeout: float | None

    def _step_block(self, t: Any, nubar_c: Any) -> ScalingStep:
        """`step` of a law with its own block entries or a user's row kernel (or without the JIT):
        a float64 n-vector and a float go straight to the law's compiled step."""
        if (
            type(nubar_c) is _ndarray
            and (type(t) is float or type(t) is _F64_SCALAR)
            and nubar_c.shape == (self._n,)
            and nubar_c.dtype is _F64
        ):
            return self._compiled_step(t, nubar_c)
        return self._step_general(t, nubar_c)

    def _compiled_step(self, t: float, c: Any, raw: Any = None, six: bool = False) -> ScalingStep:
        """One call of the law's compiled step for a contiguous float64 n-vector `c` and a float `t`
        (`raw`: the command as passed, for messages; `six`: it was a 6-vector)."""
        out = _empty(self._n)
        st, s_v, s_a, amp, rate, dt = self._step(
            self._row, self._limit_arg, self._state, c, t, self._hold, out
        )
        if st:
            return self._invalid(st, t, c if raw is None else raw, out, dt, six)
        if self._timeout is not None:
            self._fresh = (t, c.copy())
        nu_s = expand(out, True) if six else out
        return _new(ScalingStep, (nu_s, s_v, s_a, amp, rate, dt, False, self._faults, False))

    def _step_general(self, t: Any, nubar_c: Any) -> ScalingStep:
        """`step` of any input: read `t` and `nubar_c` (4-, 6- or n-vector), then the compiled step."""
        lim = self._limits
        six = np.shape(nubar_c)[-1:] == (6,) and not lim.custom
        try:
            if isinstance(t, complex | np.complexfloating | bool | np.bool_):
                raise TypeError
            tf = float(t)
        except (TypeError, ValueError):
            return self._reject(f"t = {t!r} is not a number (s)", six)
        try:
            arr = real_array("nubar_c", nubar_c)
            if lim.custom:
                if arr.shape != (lim.n,):
                    raise ValidationError(
                        f"nubar_c must have shape ({lim.n},) [{', '.join(lim.axes)}] (the limits' "
                        f"axes), got {arr.shape}"
                    )
            elif arr.shape not in ((4,), (6,)):
                raise ValidationError(
                    f"nubar_c must have shape (4,) [u, p, q, r] or (6,) [u, v, w, p, q, r], "
                    f"got {arr.shape}"
                )
            c, six = reduced("nubar_c", arr, vw="poison", limits=lim)
        except ValidationError as exc:
            return self._reject(str(exc), six)
        return self._compiled_step(tf, np.ascontiguousarray(c), nubar_c, six)

    def _message(
        self, status: int, t: float, arr: Any, dt: float, six: bool, t_prev: float | None = None
    ) -> str:
        t = float(t)
        t_prev = float(self._state[0]) if t_prev is None else t_prev
        if status == K.BAD_TIME:
            if not np.isfinite(t):
                return f"t = {t!r} must be finite (s)"
            return (
                f"t = {t!r} must be later than the previous sample t = {t_prev!r} "
                f"(time must increase; dt = {dt!r} s)"
            )
        if status == K.BAD_DT:
            block = self._law.block
            if block is None:
                lim = self._limits
                rule = dt_message("dt = t - t_prev", dt, lim.rate_floors, lim.units)
            else:
                rule = block.dt_message("dt = t - t_prev", dt, self._limits)
            return f"t = {t!r} (previous sample t = {t_prev!r}): {rule}"
        # a bad v or w poisoned u: report the first non-finite entry of the 6-vector
        axis = K.decode_status(status)[1]
        return entry_message("nubar_c", arr, (), 4 if six else axis, six, self._limits)

    def _invalid(
        self, status: int, t: float, arr: Any, out: FloatArray, dt: float, six: bool
    ) -> ScalingStep:
        if not self._hold:
            raise ValidationError(self._message(status, t, arr, dt, six))
        self._faults += 1
        d = float("nan") if status in (K.BAD_DT, K.BAD_TIME) else dt
        return ScalingStep(expand(out, six), 1.0, 1.0, 0, 0, d, True, self._faults)

    def _reject(self, message: str, six: bool) -> ScalingStep:
        """A sample that cannot even be read: raise, or hold without touching the clock."""
        if not self._hold:
            raise ValidationError(message)
        self._faults += 1
        out = self._state[1 : 1 + self._n].copy()
        return ScalingStep(expand(out, six), 1.0, 1.0, 0, 0, float("nan"), True, self._faults)
