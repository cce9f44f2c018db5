"""The pure scaling laws: saturation, method I (eq. 14-19) and method II (eq. 20-22, corrected).

Each law maps the commanded reduced velocity ν̄_c(t), the previous scaled output ν̄_s(t − τ_s), the
limits and the interval τ_s to ν̄_s(t), and returns a `ScalingStep`. The maths lives once, in the
compiled row kernels of `velscale.scaling._kernels`; the functions here only validate and dispatch
(one compiled call per row or per batch, with the checks folded into the same call).

Shapes: ``nubar_c`` and ``nubar_s_prev`` are (..., 4) in the order [u, p, q, r], or (..., 6) in the
order [u, v, w, p, q, r] (v and w are not commanded, paper eq. 6-8: they are checked for finiteness,
not scaled, and come back as 0). ``dt`` is a scalar or broadcastable to the batch shape (...).
Results are identical, bit for bit, to calling the law row by row.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.scaling import _kernels as K
from velscale.scaling.limits import AXES, VELOCITY_UNITS, ScalingLimits, dt_error, real_array
from velscale.scaling.step import ScalingStep

__all__ = ["scale_method_one", "scale_method_two", "scale_saturation"]

#: Positions of [u, p, q, r] inside a 6-vector [u, v, w, p, q, r] (paper eq. 6-8).
REDUCED_INDEX = (0, 3, 4, 5)
_REDUCED = np.array(REDUCED_INDEX)

_ndarray = np.ndarray
_F64 = np.dtype(np.float64)
_F64_SCALAR = np.float64
_SHAPE4 = (4,)
_empty = np.empty
_new = tuple.__new__
_law_row = K.law_row


# --------------------------------------------------------------------------------------------------
# input preparation shared by the laws, the QP and the stateful block
# --------------------------------------------------------------------------------------------------


def _vector(name: str, value: Any, *, finite_six: bool = True) -> tuple[FloatArray, bool]:
    """(..., 4) float64 array from a (..., 4) or (..., 6) input, and whether it was a 6-vector.

    The v and w of a 6-vector are not commanded (eq. 6-8) and are dropped here, so they are checked
    for finiteness first (unless `finite_six` is false: `VelocityScaler.run` holds such samples).
    """
    arr = _as_float(name, value)
    n = arr.shape[-1]
    if n == 4:
        return arr, False
    if n == 6:
        if finite_six:
            bad = ~np.isfinite(arr)
            if bad.any():
                raise ValidationError(six_finite_message(name, arr, np.argwhere(bad)[0]))
        return arr[..., _REDUCED], True
    raise ValidationError(
        f"{name} must have shape (..., 4) [u, p, q, r] or (..., 6) [u, v, w, p, q, r], "
        f"got {arr.shape}"
    )


#: Names and units of the six components of ν = [u, v, w, p, q, r].
_SIX_AXES = ("u", "v", "w", "p", "q", "r")
_SIX_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")


def six_finite_message(name: str, arr: FloatArray, idx: Any) -> str:
    """``name[idx] = value must be finite (axis, unit)`` for an entry of a (..., 6) array."""
    where = tuple(int(i) for i in idx)
    comp = where[-1]
    v = float(arr[where])
    return f"{_fmt(name, where)} = {v!r} must be finite ({_SIX_AXES[comp]}, {_SIX_UNITS[comp]})"


def _as_float(name: str, value: Any) -> FloatArray:
    arr = real_array(name, value)
    if arr.ndim == 0:
        raise ValidationError(
            f"{name} must have shape (..., 4) [u, p, q, r] or (..., 6) [u, v, w, p, q, r], "
            f"got a scalar {value!r}"
        )
    return arr


def _fmt(name: str, idx: tuple[int, ...]) -> str:
    return f"{name}[{', '.join(str(i) for i in idx)}]"


def _source_index(idx: tuple[int, ...], shape: tuple[int, ...]) -> tuple[int, ...]:
    """Index into an input of batch `shape` that was broadcast to the full batch shape of `idx`."""
    lead = len(idx) - len(shape)
    return tuple(0 if s == 1 else idx[lead + j] for j, s in enumerate(shape))


def _expand(nu4: FloatArray) -> FloatArray:
    """[u, p, q, r] (..., 4) → [u, 0, 0, p, q, r] (..., 6) (paper eq. 8)."""
    out = np.zeros((*nu4.shape[:-1], 6))
    out[..., _REDUCED] = nu4
    return out


def _flat(x: FloatArray, shape: tuple[int, ...], n: int, tail: tuple[int, ...]) -> FloatArray:
    """A (n, *tail) view of `x` broadcast to `shape + tail` (a copy only when no view exists)."""
    b = np.broadcast_to(x, shape + tail)
    return b.reshape((n, *tail))


def _check_limits(limits: Any) -> ScalingLimits:
    if not isinstance(limits, ScalingLimits):
        raise ValidationError(
            f"limits must be a velscale.scaling.ScalingLimits, got {type(limits).__name__}"
        )
    return limits


class _Batch(NamedTuple):
    """Inputs of one law call, converted and with a checked batch shape (see `_prepare`)."""

    method: int
    limits: ScalingLimits
    c: FloatArray  # (..., 4)
    p: FloatArray  # (..., 4)
    d: FloatArray  # dt, broadcastable to `shape`
    shape: tuple[int, ...]  # the batch shape (...)
    six_c: bool
    six_p: bool

    def flat(self) -> tuple[int, FloatArray, FloatArray, FloatArray]:
        """(n, c (n, 4), p (n, 4), dt (n,)) as views broadcast to the batch."""
        n = int(np.prod(self.shape))
        return (
            n,
            _flat(self.c, self.shape, n, (4,)),
            _flat(self.p, self.shape, n, (4,)),
            _flat(self.d, self.shape, n, ()),
        )

    def error(self, status: int, k: int) -> ValidationError:
        """The message for the kernel status code of the (flat) row `k`."""
        idx = tuple(int(i) for i in np.unravel_index(k, self.shape)) if self.shape else ()
        if status == K.STATUS_BAD_DT:
            where = _source_index(idx, self.d.shape)
            label = _fmt("dt", where) if where else "dt"
            return dt_error(label, float(self.d[where]), self.limits.a_max)
        kind, i = divmod(status - 1, 4)
        name = "nubar_c" if kind == 0 else "nubar_s_prev"
        arr, six = (self.c, self.six_c) if kind == 0 else (self.p, self.six_p)
        src = _source_index(idx, arr.shape[:-1])
        where = (*src, REDUCED_INDEX[i] if six else i)
        v = float(arr[(*src, i)])
        unit = VELOCITY_UNITS[i]
        if kind in (0, 1):
            return ValidationError(
                f"{_fmt(name, where)} = {v!r} must be finite ({AXES[i]}, {unit})"
            )
        m = float(self.limits.nu_max[i])
        return ValidationError(
            f"{_fmt(name, where)} = {v!r} must lie in the amplitude box [-{m!r}, {m!r}] "
            f"({AXES[i]}, {unit}; eq. 9)"
        )

    def dt_out(self) -> Any:
        """dt for the record: a float for a scalar dt, else an array of the batch shape (...)."""
        if self.d.ndim == 0:
            return float(self.d)
        return self.d if self.d.shape == self.shape else np.broadcast_to(self.d, self.shape).copy()


def _prepare(method: int, nubar_c: Any, nubar_s_prev: Any, limits: Any, dt: Any) -> _Batch:
    """Convert the inputs and fix the batch shape: that of nubar_c and nubar_s_prev broadcast together.

    ``dt`` must broadcast to that shape (it never enlarges the batch). Values are checked later, in
    the compiled kernels (`law_batch` for the laws, `check_batch` for the QP): the same rules for both.
    """
    limits = _check_limits(limits)
    uses_prev = method in (K.METHOD_ONE, K.METHOD_TWO)
    c, six_c = _vector("nubar_c", nubar_c)
    if uses_prev:
        p, six_p = _vector("nubar_s_prev", nubar_s_prev)
        d = real_array("dt", dt, "s")
    else:
        p, six_p = c, six_c
        d = np.ones(())
    try:
        shape = np.broadcast_shapes(c.shape[:-1], p.shape[:-1])
    except ValueError:
        raise ValidationError(
            f"cannot broadcast nubar_c {c.shape[:-1]}, nubar_s_prev {p.shape[:-1]} and dt "
            f"{d.shape} to one batch shape"
        ) from None
    try:
        ok = np.broadcast_shapes(shape, d.shape) == shape
    except ValueError:
        ok = False
    if not ok:
        raise ValidationError(
            f"cannot broadcast nubar_c {c.shape[:-1]}, nubar_s_prev {p.shape[:-1]} and dt "
            f"{d.shape} to one batch shape: dt must be a scalar or broadcast to the batch shape "
            f"{shape} of nubar_c and nubar_s_prev (it never enlarges the batch)"
        )
    return _Batch(method, limits, c, p, d, shape, six_c, six_p)


def _apply(method: int, nubar_c: Any, nubar_s_prev: Any, limits: Any, dt: Any) -> ScalingStep:
    """Validate, broadcast and run the checked compiled law on one row or a whole batch."""
    b = _prepare(method, nubar_c, nubar_s_prev, limits, dt)
    uses_prev = method in (K.METHOD_ONE, K.METHOD_TWO)
    nu_max, a_max = b.limits.nu_max, b.limits.a_max
    if b.shape == ():
        out = _empty(4)
        st, s_v, s_a, amp, rate = _law_row(method, b.c, b.p, nu_max, a_max, float(b.d), out)
        if st:
            raise b.error(st, 0)
        return _new(
            ScalingStep,
            (
                _expand(out) if b.six_c else out,
                s_v,
                s_a,
                amp,
                rate,
                float(b.d) if uses_prev else dt,
                False,
                0,
            ),
        )
    shape = b.shape
    n, c, p, d = b.flat()
    out = _empty((*shape, 4))
    s_v_b = _empty(shape)
    s_a_b = _empty(shape)
    amp_b = _empty(shape, dtype=np.uint8)
    rate_b = _empty(shape, dtype=np.uint8)
    k, st = K.law_batch(
        method,
        c,
        p,
        nu_max,
        a_max,
        d,
        out.reshape(n, 4),
        s_v_b.reshape(n),
        s_a_b.reshape(n),
        amp_b.reshape(n),
        rate_b.reshape(n),
    )
    if st:
        raise b.error(st, k)
    return _new(
        ScalingStep,
        (
            _expand(out) if b.six_c else out,
            s_v_b,
            s_a_b,
            amp_b,
            rate_b,
            b.dt_out() if uses_prev else dt,
            False,
            0,
        ),
    )


def _make_law(method: int) -> Callable[[Any, Any, Any, Any], ScalingStep]:
    """A law with a fast path for the common case (4-vectors of float64 and a float dt)."""

    def law(nubar_c: Any, nubar_s_prev: Any, limits: Any, dt: Any) -> ScalingStep:
        if (
            type(nubar_c) is _ndarray
            and type(nubar_s_prev) is _ndarray
            and (type(dt) is float or type(dt) is _F64_SCALAR)
            and type(limits) is ScalingLimits
            and nubar_c.shape == _SHAPE4
            and nubar_s_prev.shape == _SHAPE4
            and nubar_c.dtype is _F64
            and nubar_s_prev.dtype is _F64
        ):
            out = _empty(4)
            st, s_v, s_a, amp, rate = _law_row(
                method, nubar_c, nubar_s_prev, limits.nu_max, limits.a_max, dt, out
            )
            if not st:
                return _new(ScalingStep, (out, s_v, s_a, amp, rate, dt, False, 0))
        return _apply(method, nubar_c, nubar_s_prev, limits, dt)

    return law


_method_one = _make_law(K.METHOD_ONE)
_method_two = _make_law(K.METHOD_TWO)


def scale_saturation(
    nubar_c: Any, nubar_s_prev: Any, limits: ScalingLimits, dt: Any = None
) -> ScalingStep:
    """Per-component saturation ν_is = clip(ν_ic, −ν_im, ν_im), the paper's baseline (§4; spec §5.1).

    There is no rate limit: `nubar_s_prev` and `dt` are accepted for the common signature and ignored
    (they may be None).

    Parameters
    ----------
    nubar_c : array_like, shape (..., 4) or (..., 6)
        Commanded velocity ν̄_c = [u, p, q, r] (or ν_c = [u, v, w, p, q, r]), [m/s, rad/s].
    nubar_s_prev : array_like or None
        Ignored.
    limits : ScalingLimits
        Only ``nu_max`` is used.
    dt : float or None
        Ignored (stored as given in the record).

    Returns
    -------
    ScalingStep
        ``nu_s`` of the shape of `nubar_c`; ``s_v = s_a = 1``; ``amp_mask`` marks the clipped axes.

    Raises
    ------
    velscale.errors.ValidationError
        Wrong shape or a non-finite command.
    """
    if (
        type(nubar_c) is _ndarray
        and type(limits) is ScalingLimits
        and nubar_c.shape == _SHAPE4
        and nubar_c.dtype is _F64
    ):
        out = _empty(4)
        st, s_v, s_a, amp, rate = _law_row(
            K.METHOD_SATURATION, nubar_c, nubar_c, limits.nu_max, limits.a_max, 1.0, out
        )
        if not st:
            return _new(ScalingStep, (out, s_v, s_a, amp, rate, dt, False, 0))
    return _apply(K.METHOD_SATURATION, nubar_c, None, limits, dt)


def scale_method_one(
    nubar_c: Any, nubar_s_prev: Any, limits: ScalingLimits, dt: Any
) -> ScalingStep:
    r"""Velocity scaling method I (paper eq. 14-19): two scalar factors, direction kept.

    .. math::

        s_v &= [\max\{1, \max_i |ν_{ic}|/ν_{im}\}]^{-1},\quad ν̄^*_c = s_v ν̄_c ∈ D_ν
            && (14), (15) \\
        Δ^* &= ν̄^*_c − ν̄_s(t−τ_s),\quad
        s_a = [\max\{1, \max_i |Δ^*_i|/ν̃_i\}]^{-1},\quad ν̃_i = a_{im} τ_s && (16), (17), (13) \\
        ν̄_s(t) &= ν̄_s(t−τ_s) + s_a Δ^* = s_a s_v ν̄_c + (1 − s_a) ν̄_s(t−τ_s) && (18), (19)

    ν̄_s is a convex combination of two points of the convex box D_ν, so the amplitude limit (9)
    holds, and |ν_is(t) − ν_is(t−τ_s)| = s_a |Δ*_i| ≤ ν̃_i, so the rate limit (12) holds. The step is
    parallel to Δ*: all axes are slowed by the same factor.

    Parameters
    ----------
    nubar_c : array_like, shape (..., 4) or (..., 6)
        Commanded velocity ν̄_c(t) = [u, p, q, r] (or [u, v, w, p, q, r]), [m/s, rad/s].
    nubar_s_prev : array_like, shape (..., 4) or (..., 6)
        Previous scaled output ν̄_s(t − τ_s), inside D_ν, [m/s, rad/s].
    limits : ScalingLimits
        ν_m and a_m.
    dt : float or array_like, shape (...)
        Interval τ_s(t) > 0 since the previous output, s (may vary from call to call, Remark 3).

    Returns
    -------
    ScalingStep
        ``nu_s`` (..., 4) (or (..., 6) with v = w = 0 for a 6-vector command), ``s_v``, ``s_a``,
        ``amp_mask`` (axes with |ν_ic| > ν_im), ``rate_mask`` (axes with |Δ*_i| > ν̃_i).

    Raises
    ------
    velscale.errors.ValidationError
        Wrong or incompatible shapes, a non-finite entry, ``dt <= 0`` or non-finite, or a previous
        output outside D_ν; the message names the argument, the index, the value and the unit.

    Notes
    -----
    A last clamp of ν̄_s to D_ν removes floating-point round-off only; in exact arithmetic it is a
    no-op.

    Examples
    --------
    >>> import numpy as np
    >>> lim = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=1.0)
    >>> st = scale_method_one(np.array([2.0, 0.5, 0.0, 0.0]), np.zeros(4), lim, 0.1)
    >>> print(st.s_v, st.s_a)
    0.5 0.1
    >>> st.nu_s
    array([0.1  , 0.025, 0.   , 0.   ])
    """
    return _method_one(nubar_c, nubar_s_prev, limits, dt)


def scale_method_two(
    nubar_c: Any, nubar_s_prev: Any, limits: ScalingLimits, dt: Any
) -> ScalingStep:
    r"""Velocity scaling method II (paper eq. 20-22, as corrected in spec §5.3), in closed form.

    After the prescale of method I, ν̄*_c = s_v ν̄_c (eq. 14-15), method II returns the point nearest
    to ν̄*_c that satisfies both limits:

    .. math::

        ν̄_s(t) = \arg\min_x \tfrac12 \|x − ν̄^*_c\|^2
        \quad\text{s.t.}\quad |x_i| ≤ ν_{im},\ |x_i − ν_{is}(t−τ_s)| ≤ ν̃_i = a_{im}τ_s .

    **Why the QP is a per-component clip.** Write p = ν̄_s(t−τ_s) and c = ν̄*_c.
    (a) Both constraint sets are boxes whose faces are normal to the coordinate axes, and so is their
    intersection: x_i ∈ [ℓ_i, υ_i] with ℓ_i = max(−ν_im, p_i − ν̃_i), υ_i = min(ν_im, p_i + ν̃_i).
    Because p lies in D_ν (checked on input; by induction from the reset value for the stateful block),
    ℓ_i ≤ p_i ≤ υ_i, so the box is not empty.
    (b) The cost ½Σ_i (x_i − c_i)² is a sum of terms that each involve one coordinate, and the
    constraints restrict each coordinate on its own. Minimising the sum is therefore the same as
    minimising each term over its own interval: four independent one-dimensional problems.
    (c) On an interval, the parabola ½(x_i − c_i)² decreases towards its vertex c_i and increases past
    it, so its minimiser is c_i itself when c_i ∈ [ℓ_i, υ_i] and the nearer end point otherwise:
    x_i = min(max(c_i, ℓ_i), υ_i). The Lagrange multipliers confirm it: c_i − υ_i ≥ 0 on the upper
    bound, ℓ_i − c_i ≥ 0 on the lower one, zero in between, so the KKT conditions hold, and a strictly
    convex cost has only one minimiser. Hence the QP solution is the Euclidean projection of ν̄*_c on
    D_ν ∩ (p + D_a), computed by one clip per axis. Since c ∈ D_ν as well, the amplitude bounds never
    bind in exact arithmetic: method II is a per-axis rate limiter applied after s_v. ∎

    Consequences: method II does not keep the direction of the step, and starting from the same p each
    of its components is at least as close to ν*_c as method I's (|clip(Δ*_i, ±ν̃_i)| ≥ s_a|Δ*_i|).

    Parameters
    ----------
    nubar_c : array_like, shape (..., 4) or (..., 6)
        Commanded velocity ν̄_c(t), [m/s, rad/s].
    nubar_s_prev : array_like, shape (..., 4) or (..., 6)
        Previous scaled output ν̄_s(t − τ_s), inside D_ν, [m/s, rad/s].
    limits : ScalingLimits
        ν_m and a_m.
    dt : float or array_like, shape (...)
        Interval τ_s(t) > 0, s.

    Returns
    -------
    ScalingStep
        ``nu_s``; ``s_v`` of eq. (14); ``s_a = 1`` (there is no common rate factor);
        ``rate_mask`` marks the axes clipped by the rate box.

    Raises
    ------
    velscale.errors.ValidationError
        As `scale_method_one`.

    See Also
    --------
    scale_method_two_qp : the same problem handed to the DAQP solver (the test oracle).

    Notes
    -----
    Deviation from the printed paper (controller spec §5.3): eq. (21) minimises over
    Δν̄*_s(t) = ν̄*_c(t) − ν̄_s(t−τ_s), which is data, not an unknown, and eq. (22) centres the rate box
    on ν*_ic(t−τ_s), which does not enforce (10): after a jump of the command the second sample could
    move by the whole jump. Here the unknown is ν̄_s(t), the cost ½‖ν̄_s(t) − ν̄*_c(t)‖² and the box is
    centred on the previous *output* ν̄_s(t−τ_s); the redundant |x_i| ≤ ν_im is kept. Pinned by
    ``tests/unit/test_scaling_laws.py::test_method_two_rate_box_is_centred_on_the_previous_output``.
    """
    return _method_two(nubar_c, nubar_s_prev, limits, dt)
