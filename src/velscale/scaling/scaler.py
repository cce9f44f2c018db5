"""`VelocityScaler`, the stateful scaling block that sits between the kinematic and dynamic loops.

It keeps the law's memory (ν̄_s(t − τ_s); for "I-jerk" also the rate a_s, `Law.memory_fields`) and the
time of the previous sample, takes *absolute* time and derives τ_s = t − t_prev itself (eq. 13,
Remark 3). The law is the compiled kernel the pure functions call, with the sample's validation folded
in; for a built-in law on 4 axes a C call when `velscale.scaling._cstep` was built (same bits).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from velscale._validate import FloatArray, finite_scalar
from velscale.errors import ValidationError
from velscale.scaling import _entries as E
from velscale.scaling import _kernels as K
from velscale.scaling._axes import REDUCED_INDEX, expand, reduced
from velscale.scaling._scaler_general import GeneralSteps
from velscale.scaling.laws import axis_message, check_limits, diagnostics
from velscale.scaling.limits import AXES, RATE_UNITS, ScalingLimits, real_array
from velscale.scaling.registry import four_axes_only, get_law
from velscale.scaling.step import ScalingStep

__all__ = ["VelocityScaler"]

_ndarray = np.ndarray
_BOOLS = (bool, np.bool_)  # Numba's dispatch would read them as 0.0 and 1.0: `step` refuses them
_empty = np.empty  # module globals: one lookup each on the 1 kHz path
_new = tuple.__new__


def _timeout(value: Any) -> float:
    """A timeout in s: a real number ≥ 0 (inf allowed: never brake)."""
    v = float(real_array("timeout", value, "s"))
    if not v >= 0.0:  # also NaN
        raise ValidationError(f"timeout = {v!r} must be >= 0 (s; inf: never brake)")
    return v


class VelocityScaler(GeneralSteps):
    """The stateful velocity-scaling block of the paper's Fig. 2.

    Parameters
    ----------
    limits : ScalingLimits
        ν_m and a_m.
    method : str
        A law of `velscale.scaling.registry` (case-insensitive, aliases of `canonical_method`):
        "I" (eq. 14-19, `scale_method_one`), "II" (eq. 20-22 corrected, `scale_method_two`),
        "saturation" (no rate limit), "none" (ν̄_s = ν̄_c, for debugging), "I-jerk" (method I plus
        the jerk bound ``limits.j_max``; `velscale.scaling.jerk`, issue 11) or a registered law.
    on_invalid : {"raise", "hold"}
        What `step` and `run` do with an invalid sample (a non-finite command, also v or w of a
        6-vector, a wrong shape, a time not finite or not later than the previous one, an interval
        breaking the dt rule of `velscale.scaling.limits.dt_message`). "raise" (default) raises a
        `velscale.errors.ValidationError` and leaves the state untouched. "hold" returns the last
        valid output, sets ``held`` and increments ``faults``; a valid time still advances the
        clock, the memory (for "I-jerk" also a_s) is unchanged. Amplitude and rate limits hold at
        every sample; the jerk bound not across a held sample.
    t0 : float
        Time of the initial output, s (see `reset`).
    timeout : float, optional
        Seconds without a fresh command after which `tick` targets 0 and brakes at the deceleration
        limits (e.g. a lost link); ``math.inf`` never brakes. None (default): no `tick`.
    nubar_s0 : array_like, shape (4,) or (6,), optional
        Initial output ν̄_s(t0), inside D_ν; default zeros.
    rate0 : array_like, shape (4,) or (6,), optional
        Initial rate a_s(t0) of "I-jerk" (see `reset`); default zeros.

    Raises
    ------
    velscale.errors.ValidationError
        An unknown method, bad limits for the law (e.g. "I-jerk" without ``j_max``), a bad option
        or initial memory.

    Notes
    -----
    *6-vectors.* `step`, `run` and `reset` accept ν = [u, v, w, p, q, r] as well as ν̄ = [u, p, q, r];
    the record then carries a 6-vector with v = w = 0 (paper eq. 6-8). The state is the 4-vector.

    *Named axes and norm groups (issue 8).* With ``ScalingLimits(axes=...)`` commands, `nubar_s0`
    and the state have exactly n = ``limits.n`` entries; groups are kept as by the pure laws
    (docs/limits.md). "I-jerk" and 4-axis user laws refuse n ≠ 4 or groups.

    *"I-jerk".* ``s_a`` is the planned progress σ' τ_s along Δ*, ``rate_mask`` marks the axes that
    did not reach ν̄*_c, the rate is `rate_s`; row by row equal to `scale_jerk`, bit for bit.

    Examples
    --------
    >>> import numpy as np
    >>> block = VelocityScaler(ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=1.0), "II")
    >>> block.step(0.1, np.array([2.0, 0.5, 0.0, 0.0])).nu_s
    array([0.1, 0.1, 0. , 0. ])
    >>> block.step(0.25, np.array([2.0, 0.5, 0.0, 0.0])).nu_s  # τ_s = 0.15 s
    array([0.25, 0.25, 0.  , 0.  ])
    """

    __slots__ = (
        "_cstep",
        "_fast",
        "_hold",
        "_law",
        "_limit_arg",
        "_limits",
        "_n",
        "_row",
        "_run",
        "_state",
        "_step",
        "_timeout",
        "_ws",
    )

    def __init__(
        self,
        limits: ScalingLimits,
        method: str = "I",
        *,
        on_invalid: Literal["raise", "hold"] = "raise",
        t0: float = 0.0,
        nubar_s0: Any = None,
        timeout: float | None = None,
        rate0: Any = None,
    ) -> None:
        self._limits = check_limits(limits)
        self._law = law = get_law(method)
        if (refusal := four_axes_only(law, self._limits)) is not None:
            raise ValidationError(refusal)
        if on_invalid not in ("raise", "hold"):
            raise ValidationError(f"on_invalid = {on_invalid!r} must be 'raise' or 'hold'")
        self._hold = on_invalid == "hold"
        self._ws = self._fast = self._cstep = None
        block = law.block
        if block is None:  # memory [t_prev, ν̄_s] (`_entries.ScalerMemory`)
            builtin = law.code is not None
            self._row = law.kernel_arg  # what the compiled step takes for this law
            self._step = E.scaler_step if builtin else E.scaler_step_with
            self._run = E.scaler_run if builtin else E.scaler_run_with
            self._state = np.zeros(1 + self._limits.n)
            if builtin and self._limits.n == 4:  # the lean call (C when built) on a workspace
                self._fast, self._cstep = E.fast_step(), E.c_step()
            self._use(self._limits.packed)
        else:  # a law with its own entries (memory [t_prev, *law.memory_fields]), same arguments
            self._row, self._step, self._run = 0, block.step, block.run
            self._state = np.zeros(law.state_size)
            self._use(block.limits(self._limits))
        self._timeout = None if timeout is None else _timeout(timeout)
        self._faults = 0
        self.reset(t0, nubar_s0, rate0)

    # ---------------------------------------------------------------------------------------------
    def _use(self, packed: Any) -> None:
        """Take `packed`, the limits as the compiled entries take them (`ScalingLimits.packed` or the
        law block's), and rebuild the lean call's workspace (`_entries.workspace`) if the block has
        one: `_state` is then a view of it, so `reset` and `run`, writing `_state`, keep it current."""
        self._limit_arg = packed
        self._n = int(packed.shape[-1])  # the number of axes: the columns of the packed limits
        code = self._law.code
        if self._fast is not None and code is not None:
            size = self._state.shape[0]
            ws = self._ws = E.workspace(code, self._hold, self._state, packed)
            self._state = ws[E.WS_HEADER : E.WS_HEADER + size]

    @property
    def limits(self) -> ScalingLimits:
        """The limits (change them with `set_limits`)."""
        return self._limits

    def set_limits(self, limits: ScalingLimits) -> None:
        """Change the limits in flight (e.g. entering a slow zone); the memory is kept.

        From a last output outside the new box the outputs ramp toward it along the law's step at
        the new rate limits (no jump, no overshoot, the distance never grows): (9) holds again once
        the box is reached, (12) at every sample; saturation clips at once. For "I-jerk" the memory
        (ν̄_s, a_s) must satisfy the new limits (`velscale.scaling.jerk.check_memory`), else the
        limits are not changed.

        Parameters
        ----------
        limits : ScalingLimits
            The new limits, used from the next `step` or `run` on.

        Raises
        ------
        velscale.errors.ValidationError
            Not a `ScalingLimits`; for "I-jerk", limits the law cannot use or a memory they reject.
        """
        limits = check_limits(limits)
        if limits.axes != self._limits.axes:
            raise ValidationError(
                f"limits.axes = {list(limits.axes)!r} must be the block's axes "
                f"{list(self._limits.axes)!r} (the memory has one entry per axis)"
            )
        block = self._law.block
        if block is None:
            packed = limits.packed
        else:
            packed = block.limits(limits)
            block.check_memory(limits, self._state[1:5], self._state[5:9], ("nubar_s", "rate_s"))
        self._limits = limits
        self._use(packed)

    @property
    def method(self) -> str:
        """The canonical name of the law ("I", "II", "saturation", "none" or a registered one)."""
        return self._law.name

    @property
    def on_invalid(self) -> str:
        """ "raise" or "hold"."""
        return "hold" if self._hold else "raise"

    @property
    def t(self) -> float:
        """Time of the last valid sample (or of the reset), s."""
        return float(self._state[0])

    @property
    def nubar_s(self) -> FloatArray:
        """A copy of the last output ν̄_s = [u, p, q, r], [m/s, rad/s] (n entries for named axes)."""
        return self._state[1 : 1 + self._n].copy()

    @property
    def rate_s(self) -> FloatArray | None:
        """A copy of the last rate a_s [m/s², rad/s²] for a law that keeps it ("I-jerk"), else None."""
        return self._state[5:9].copy() if self._law.block is not None else None

    @property
    def faults(self) -> int:
        """Invalid samples held since the last reset (always 0 with ``on_invalid="raise"``)."""
        return self._faults

    def __setstate__(self, state: Any) -> None:
        """`copy.deepcopy` and `pickle`: the slots, then `_state` a view of the workspace again."""
        for name, value in state[1].items():
            object.__setattr__(self, name, value)
        if self._ws is not None:  # copied apart from the workspace it was a view of (`_use`)
            self._state = self._ws[E.WS_HEADER : E.WS_HEADER + self._state.shape[0]]

    def __repr__(self) -> str:
        rate = self.rate_s
        extra = "" if rate is None else f", rate_s={rate.tolist()}"
        return (
            f"VelocityScaler({self._limits!r}, method={self.method!r}, "
            f"on_invalid={self.on_invalid!r}, t={self.t!r}, nubar_s={self.nubar_s.tolist()}{extra})"
        )

    # ---------------------------------------------------------------------------------------------
    def reset(self, t0: float, nubar_s0: Any = None, rate0: Any = None) -> None:
        """Restart the block at time `t0` with output `nubar_s0` and clear the fault count.

        Parameters
        ----------
        t0 : float
            Time of the initial output, s; the first `step` must come later.
        nubar_s0 : array_like, shape (4,) or (6,), optional
            Initial output ν̄_s(t0) [m/s, rad/s], finite and inside D_ν (and the groups' balls);
            default zeros, as in the paper.
        rate0 : array_like, shape (4,) or (6,), optional
            Initial rate a_s(t0) [m/s², rad/s²] of "I-jerk" (e.g. the vehicle's acceleration for a
            bumpless start), in the rate box and able to stop before the amplitude wall
            (`velscale.scaling.jerk.check_memory`). Default zeros; an error for other laws.

        Raises
        ------
        velscale.errors.ValidationError
            Non-finite `t0`, a wrong shape, a non-finite entry or an entry outside D_ν; a `rate0`
            for a law without a rate memory or one the law cannot continue from.
        """
        t = finite_scalar("t0", t0, unit="s")
        lim = self._limits
        n = self._n
        x = np.zeros(n)
        if nubar_s0 is not None:
            x, six = reduced("nubar_s0", nubar_s0, limits=lim)
            if x.shape != (n,):
                shapes = f"({n},)" if lim.custom else "(4,) or (6,)"
                raise ValidationError(
                    f"nubar_s0 must have shape {shapes}, got {np.shape(nubar_s0)}"
                )
            x = np.array(x)  # finite, in the box D_ν (eq. 9) and in the groups' balls
            if st := E.check_row(K.MEMORY, x, x, lim.packed, 1.0):
                raise ValidationError(axis_message(st, "nubar_s0", nubar_s0, x, (), six, lim))
        r = self._reset_rate(x, rate0)
        self._state[0] = t
        self._state[1 : 1 + n] = x
        if r is not None:
            self._state[5:9] = r
        self._faults = 0
        self._fresh = (t, x.copy())  # no fresh command yet: `tick` holds the initial output

    def _reset_rate(self, x: FloatArray, rate0: Any) -> FloatArray | None:
        """The checked initial rate of a law that keeps one (zeros by default), else None."""
        block = self._law.block
        if block is None:
            if rate0 is not None:
                raise ValidationError(
                    f"rate0 = {rate0!r}: method = {self.method!r} keeps no rate "
                    f"(memory {self._law.memory_fields!r}; only 'I-jerk' takes rate0)"
                )
            return None
        r = np.zeros(4)
        if rate0 is not None:
            r, six = reduced("rate0", rate0)
            if r.shape != (4,):
                raise ValidationError(f"rate0 must have shape (4,) or (6,), got {np.shape(rate0)}")
            for i in range(4):
                if not np.isfinite(r[i]):
                    k = REDUCED_INDEX[i] if six else i
                    raise ValidationError(
                        f"rate0[{k}] = {float(r[i])!r} must be finite ({AXES[i]}, {RATE_UNITS[i]})"
                    )
        block.check_memory(self._limits, x, r, ("nubar_s0", "rate0"))
        return r

    def step(self, t: float, nubar_c: Any) -> ScalingStep:
        """Scale the command of the sample at absolute time `t` (τ_s = t − t_prev, eq. 13).

        Parameters
        ----------
        t : float
            Sample time, s; must be finite and later than the previous sample.
        nubar_c : array_like, shape (4,) or (6,)
            Commanded velocity ν̄_c(t) = [u, p, q, r] or ν_c(t) = [u, v, w, p, q, r], [m/s, rad/s].

        Returns
        -------
        ScalingStep
            A new record; ``nu_s`` has the length of `nubar_c`.

        Raises
        ------
        velscale.errors.ValidationError
            Invalid sample with ``on_invalid="raise"``; the state is unchanged.
        """
        cstep = self._cstep
        if cstep is not None:  # the C call of the same compiled step (`E.c_step`); None: not taken
            r = cstep(self._ws, nubar_c, t, self._faults)
            if r.__class__ is ScalingStep:
                if self._timeout is not None:  # only a block that can time out keeps commands
                    self._fresh = (t, nubar_c.copy())
                return r
            if r is not None:  # an invalid sample: (status, out, dt)
                return self._invalid(r[0], t, nubar_c, r[1], r[2], False)
        fast = self._fast
        if fast is not None and type(nubar_c) is _ndarray and type(t) not in _BOOLS:
            out = _empty(self._n)
            try:  # Numba's dispatch tests the types (`velscale.scaling._entries.fast_step`)
                st, s_v, s_a, amp, rate, dt = fast(self._ws, nubar_c, t, out)
            except TypeError:  # not a C-contiguous, writable float64 vector and a real t
                return self._step_general(t, nubar_c)
            if not st:
                if self._timeout is not None:  # only a block that can time out keeps commands
                    self._fresh = (t, nubar_c.copy())
                return _new(ScalingStep, (out, s_v, s_a, amp, rate, dt, False, self._faults, False))
            if st == E.BAD_LENGTH:  # e.g. a 6-vector; nothing was changed
                return self._step_general(t, nubar_c)
            return self._invalid(st, t, nubar_c, out, dt, False)
        return self._step_block(t, nubar_c)

    def tick(self, t: float) -> ScalingStep:
        """Advance the block to time `t` without a fresh command (issue 8, stale commands).

        The target is the last command of `step` (or the reset output); `timeout` seconds after it,
        0, braking at the deceleration limits, with ``timed_out`` set in the record.

        Parameters
        ----------
        t : float
            Sample time, s.

        Returns
        -------
        ScalingStep
            As `step`, with ``timed_out``.
        """
        if self._timeout is None:
            raise ValidationError(
                "tick needs a block made with VelocityScaler(..., timeout=T) (math.inf: never brake)"
            )
        fresh = self._fresh  # a tick is not a fresh command
        stale = float(t) - fresh[0] >= self._timeout
        try:
            st = self.step(t, np.zeros(self._n) if stale else fresh[1])
        finally:
            self._fresh = fresh
        return st._replace(timed_out=True) if stale else st

    # ---------------------------------------------------------------------------------------------
    def run(self, t: Any, nubar_c: Any) -> ScalingStep:
        """``[self.step(t[k], nubar_c[k]) for k in range(n)]`` stacked into one record, in one
        compiled loop from the current state (e.g. a logged stream).

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample times, s, each later than the previous one (and than the current state's time).
        nubar_c : array_like, shape (n, 4) or (n, 6)
            Commanded velocities, [m/s, rad/s].

        Returns
        -------
        ScalingStep
            Arrays of length n (``nu_s`` (n, 4) or (n, 6)); ``faults`` is the count after the run.

        Raises
        ------
        velscale.errors.ValidationError
            Wrong shapes, or with ``on_invalid="raise"`` the first invalid sample (its index is in the
            message); the state is then left as it was before the call.
        """
        tt = real_array("t", t, "s")
        if tt.ndim != 1:
            raise ValidationError(f"t must have shape (n,), got {tt.shape}")
        c, six = reduced("nubar_c", nubar_c, vw="poison", limits=self._limits)
        n = tt.shape[0]
        axes = self._n
        if c.shape != (n, axes):
            shapes = f"({n}, {axes})" if self._limits.custom else f"({n}, 4) or ({n}, 6)"
            raise ValidationError(
                f"nubar_c must have shape {shapes} to match t, got {np.shape(nubar_c)}"
            )
        c = np.ascontiguousarray(c)
        out = np.empty((n, axes))
        diag = diagnostics((n,), axes)
        status = np.zeros(n, dtype=np.int64)
        dt = np.empty(n)
        saved = self._state.copy()
        args = (self._row, self._limit_arg, self._state, c, tt, self._hold, out, diag, status, dt)
        k = self._run(*args)
        if k >= 0:
            t_prev = float(self._state[0])  # the last valid sample before k
            self._state[:] = saved
            arr = np.asarray(nubar_c, dtype=np.float64)[k]
            msg = self._message(int(status[k]), float(tt[k]), arr, float(dt[k]), six, t_prev)
            raise ValidationError(f"sample {k}: {msg}")
        held = status != 0
        self._faults += int(held.sum())
        if self._timeout is not None and (~held).any():
            last = int(np.flatnonzero(~held)[-1])
            self._fresh = (float(tt[last]), c[last].copy())
        # the time (or its interval) was invalid
        dt[held & ((status == K.BAD_DT) | (status == K.BAD_TIME))] = np.nan
        return ScalingStep(expand(out, six), *diag, dt, held, self._faults)
