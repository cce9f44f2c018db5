"""The pure scaling laws: saturation, method I (eq. 14-19) and method II (eq. 20-22, corrected).

Each law maps the command ν̄_c(t), the previous output ν̄_s(t − τ_s), the limits and the interval τ_s
to ν̄_s(t) in a `ScalingStep`. The maths lives once, in the compiled kernels of
`velscale.scaling._kernels`; `scale_law` validates, broadcasts and makes one compiled call for a row
or a batch, for any law of `velscale.scaling.registry`.

Shapes: ``nubar_c``, ``nubar_s_prev`` (..., 4) [u, p, q, r] or (..., 6) [u, v, w, p, q, r]
(`velscale.scaling._axes`), or exactly (..., n) for named axes (issue 8); ``dt`` a scalar or
broadcastable to the batch shape. A batch equals its rows bit for bit. Norm groups: method I folds
the balls into s_v and s_a, method II projects onto boxes ∩ balls, saturation scales each group onto
its ball (`velscale.scaling._general`; docs/limits.md).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.scaling import _entries as E
from velscale.scaling import _kernels as K
from velscale.scaling._axes import ball_message, box_message, entry_message, expand, label, reduced
from velscale.scaling._flat import law_batch_flat
from velscale.scaling.limits import ScalingLimits, dt_error, real_array
from velscale.scaling.registry import Law, four_axes_only, get_law
from velscale.scaling.step import ScalingStep

__all__ = ["scale_law", "scale_method_one", "scale_method_two", "scale_saturation"]


def check_limits(limits: Any) -> ScalingLimits:
    """`limits` itself, after checking that it is a `ScalingLimits`."""
    if not isinstance(limits, ScalingLimits):
        raise ValidationError(
            f"limits must be a velscale.scaling.ScalingLimits, got {type(limits).__name__}"
        )
    return limits


def _source_index(idx: tuple[int, ...], shape: tuple[int, ...]) -> tuple[int, ...]:
    """Index into an input of batch `shape` that was broadcast to the full batch shape of `idx`."""
    lead = len(idx) - len(shape)
    return tuple(0 if s == 1 else idx[lead + j] for j, s in enumerate(shape))


class Batch(NamedTuple):
    """Inputs of one law call, converted, with a checked batch shape (see `prepare`)."""

    limits: ScalingLimits
    c: FloatArray  # (..., 4)
    p: FloatArray  # (..., 4)
    d: FloatArray  # dt, broadcastable to `shape`
    shape: tuple[int, ...]  # the batch shape (...)
    raw: tuple[Any, Any]  # nubar_c and nubar_s_prev as passed (for messages)
    six: tuple[bool, bool]

    def flat(self) -> tuple[int, FloatArray, FloatArray, FloatArray]:
        """(k, c (k, n), p (k, n), dt (k,)) as views broadcast to the batch (copies only if needed);
        n = 4 for the paper's axes, limits.n for named ones."""
        k = int(np.prod(self.shape))
        n = self.c.shape[-1]
        c = np.broadcast_to(self.c, (*self.shape, n)).reshape(k, n)
        p = np.broadcast_to(self.p, (*self.shape, n)).reshape(k, n)
        return k, c, p, np.broadcast_to(self.d, self.shape).reshape(k)

    def error(self, status: int, k: int) -> ValidationError:
        """The message for the kernel status code of the (flat) row `k`."""
        idx = tuple(int(i) for i in np.unravel_index(k, self.shape)) if self.shape else ()
        lim = self.limits
        if status == K.BAD_DT:
            where = _source_index(idx, self.d.shape)
            d = float(self.d[where])
            return dt_error(label("dt", where), d, lim.rate_floors, lim.units)
        which = min(K.decode_status(status)[0], 1)  # 0: the command, 1: the previous output
        arr = self.p if which else self.c
        src = _source_index(idx, arr.shape[:-1])
        name = "nubar_s_prev" if which else "nubar_c"
        msg = axis_message(status, name, self.raw[which], arr[src], src, self.six[which], lim)
        return ValidationError(msg)

    def dt_out(self) -> Any:
        """dt for the record: a float for a scalar dt, else an array of the batch shape (...)."""
        if self.d.ndim == 0:
            return float(self.d)
        return self.d if self.d.shape == self.shape else np.broadcast_to(self.d, self.shape).copy()


def axis_message(
    status: int, name: str, raw: Any, row: FloatArray, idx: Any, six: bool, lim: ScalingLimits
) -> str:
    """The message of an axis status (`velscale.scaling._kernels.axis_status`) about `name`: an entry
    not finite, outside the amplitude box (eq. 9) or outside its group's ball; `raw` is the input as
    passed, `row` its reduced row `idx`."""
    kind, i = K.decode_status(status)
    if kind < K.PREV_BOX:
        return entry_message(name, raw, idx, i, six, lim)
    if kind == K.PREV_BALL:
        return ball_message(name, idx, i, six, row, lim)
    v, m, lo = float(row[i]), float(lim.nu_max[i]), float(lim.nu_min[i])
    return box_message(name, idx, i, six, v, m, lo, lim)


def prepare(law: Law, nubar_c: Any, nubar_s_prev: Any, limits: Any, dt: Any) -> Batch:
    """Convert the inputs and fix the batch shape: nubar_c's and nubar_s_prev's broadcast together.

    ``dt`` must broadcast to it (never enlarging it); for a law without memory neither
    `nubar_s_prev` nor `dt` (either may be None) may enlarge `nubar_c`'s. Values are checked in the
    compiled call (`velscale.scaling._kernels.status`).
    """
    limits = check_limits(limits)
    if (refusal := four_axes_only(law, limits)) is not None:
        raise ValidationError(refusal)
    c, six_c = reduced("nubar_c", nubar_c, limits=limits)
    if nubar_s_prev is None and not law.memory:
        p, six_p = c, six_c
    else:
        p, six_p = reduced("nubar_s_prev", nubar_s_prev, limits=limits)
    d = np.ones(()) if dt is None and not law.memory else real_array("dt", dt, "s")
    shape: tuple[int, ...] | None = None
    try:
        shape = np.broadcast_shapes(c.shape[:-1], p.shape[:-1])
        ok = np.broadcast_shapes(shape, d.shape) == shape
        ok &= law.memory or shape == c.shape[:-1]
    except ValueError:
        ok = False
    if not ok or shape is None:
        hint = (
            ""
            if shape is None
            else (
                f": dt must be a scalar or broadcast to the batch shape {shape} of nubar_c and "
                "nubar_s_prev (it never enlarges the batch)"
            )
        )
        raise ValidationError(
            f"cannot broadcast nubar_c {c.shape[:-1]}, nubar_s_prev {p.shape[:-1]} and dt "
            f"{d.shape} to one batch shape{hint}"
        )
    return Batch(limits, c, p, d, shape, (nubar_c, nubar_s_prev), (six_c, six_p))


def mask_dtype(n: int) -> type:
    """dtype of a batch of masks (bit i = axis i): uint8 for n ≤ 8 axes, uint64 beyond."""
    return np.uint8 if n <= 8 else np.uint64


def diagnostics(shape: tuple[int, ...], n: int) -> E.RowDiagnostics:
    """Empty `velscale.scaling._entries.RowDiagnostics` of batch `shape` for n axes."""
    mask = mask_dtype(n)
    return E.RowDiagnostics(*(np.empty(shape, k) for k in (float, float, mask, mask)))


def _checks(law: Law, nubar_s_prev: Any, dt: Any, ramp: bool = False) -> int:
    """What the kernel checks besides the command (`velscale.scaling._kernels.MEMORY`, ...)."""
    if law.memory:
        return K.PREV_DT if ramp else K.MEMORY
    return K.COMMAND if nubar_s_prev is None and dt is None else K.PREV_DT


#: Laws with a flat, vectorised batch loop (`velscale.scaling._flat.law_batch_flat`).
_FLAT_CODES = (get_law("I").code, get_law("II").code)


def _flat_batch(b: Batch, lim: Any, c: FloatArray, p: FloatArray) -> bool:
    """True when a batch can take `law_batch_flat`: the paper's limits (not `general`), one dt for
    every row and C-contiguous rows of c and p (chosen once per call, not per row)."""
    return (
        not lim.general
        and c.shape[0] > 0
        and c.shape[-1] == 4
        and b.d.size == 1
        and c.flags.c_contiguous
        and p.flags.c_contiguous
    )


_F64 = np.dtype(np.float64)
_METHOD_I, _METHOD_II, _SATURATION = get_law("I"), get_law("II"), get_law("saturation")


def scale_law(
    method: Any,
    nubar_c: Any,
    nubar_s_prev: Any,
    limits: Any,
    dt: Any = None,
    *,
    ramp: bool = False,
) -> ScalingStep:
    """Apply the registered law `method` (name, alias or `Law`) to one row or a whole batch.

    The common signature of every law; `scale_method_one` etc. are this with the law fixed. See
    `scale_method_one` for the shapes, the errors and `ramp`.
    """
    law = get_law(method)
    # one float64 row of a built-in law: straight to the compiled call (benchmarks/bench_fast_paths)
    if (
        type(nubar_c) is np.ndarray
        and type(nubar_s_prev) is np.ndarray
        and (type(dt) is float or type(dt) is np.float64)
        and type(limits) is ScalingLimits
        and nubar_c.shape == (4,)
        and nubar_s_prev.shape == (4,)
        and nubar_c.dtype is _F64
        and nubar_s_prev.dtype is _F64
        and law.code is not None
        and not ramp
    ):
        out = np.empty(4)
        checks = K.MEMORY if law.memory else K.PREV_DT
        st, s_v, s_a, amp, rate = E.law_row(
            law.code, checks, nubar_c, nubar_s_prev, limits.packed, dt, out
        )
        if not st:
            return tuple.__new__(ScalingStep, (out, s_v, s_a, amp, rate, dt, False, 0, False))
    return _scale(law, nubar_c, nubar_s_prev, limits, dt, ramp)


def _scale(
    law: Law, nubar_c: Any, nubar_s_prev: Any, limits: Any, dt: Any, ramp: bool = False
) -> ScalingStep:
    if law.block is not None:  # memory beyond ν̄_s (e.g. "I-jerk"): not the common signature
        raise ValidationError(
            f"method = {law.name!r} keeps the memory {law.memory_fields!r}, not only the previous "
            f"output: the pure laws cannot take it; use {law.block.pure} or VelocityScaler"
        )
    b = prepare(law, nubar_c, nubar_s_prev, limits, dt)
    checks = _checks(law, nubar_s_prev, dt, bool(ramp))
    dt_rec = None if dt is None and not law.memory else b.dt_out()
    n = b.c.shape[-1]
    if b.shape == ():
        out = np.empty(n)
        d1 = float(b.d)
        if law.code is None:
            args = (law.row, checks, b.c, b.p, b.limits.packed, d1, out)
            st, s_v, s_a, amp, rate = E.law_row_with(*args)
        else:
            args = (law.code, checks, b.c, b.p, b.limits.packed, d1, out)
            st, s_v, s_a, amp, rate = E.law_row(*args)
        if st:
            raise b.error(st, 0)
        return ScalingStep(expand(out, b.six[0]), s_v, s_a, amp, rate, dt_rec, False, 0)
    rows, c, p, d = b.flat()
    out = np.empty((*b.shape, n))
    diag = diagnostics(b.shape, n)
    flat = E.RowDiagnostics(*(a.reshape(rows) for a in diag))
    lim = b.limits.kernel
    if law.code is None:
        k, st = E.law_batch_with(law.row, checks, c, p, lim, d, out.reshape(rows, n), flat)
    elif law.code in _FLAT_CODES and _flat_batch(b, lim, c, p):
        cf, pf, of = c.reshape(-1), p.reshape(-1), out.reshape(-1)
        k, st = law_batch_flat(law.code, checks, cf, pf, lim, float(d[0]), of, flat)
    else:
        k, st = E.law_batch(law.code, checks, c, p, lim, d, out.reshape(rows, n), flat)
    if st:
        raise b.error(st, k)
    return ScalingStep(expand(out, b.six[0]), *diag, dt_rec, False, 0)


def scale_saturation(
    nubar_c: Any, nubar_s_prev: Any, limits: ScalingLimits, dt: Any = None
) -> ScalingStep:
    """Per-component saturation ν_is = clip(ν_ic, −ν_im, ν_im), the paper's baseline (§4; spec §5.1).

    No rate limit: `nubar_s_prev` and `dt` (either may be None) are not used, but when given must be
    finite (dt: a valid interval), so that a NaN memory or dt = −1 is never accepted silently.

    Parameters
    ----------
    nubar_c : array_like, shape (..., 4) or (..., 6)
        Commanded velocity ν̄_c = [u, p, q, r] (or ν_c = [u, v, w, p, q, r]), [m/s, rad/s].
    nubar_s_prev : array_like or None
        Not used; finite when given.
    limits : ScalingLimits
        Only ``nu_max`` is used.
    dt : float, array_like or None
        Not used; a valid interval when given (stored in the record; None stays None).

    Returns
    -------
    ScalingStep
        ``nu_s`` of the shape of `nubar_c`; ``s_v = s_a = 1``; ``amp_mask`` marks the clipped axes.

    Raises
    ------
    velscale.errors.ValidationError
        Wrong shape, a non-finite command or previous output, or an invalid dt.
    """
    return scale_law(_SATURATION, nubar_c, nubar_s_prev, limits, dt)


def scale_method_one(
    nubar_c: Any, nubar_s_prev: Any, limits: ScalingLimits, dt: Any, *, ramp: bool = False
) -> ScalingStep:
    r"""Velocity scaling method I (paper eq. 14-19): two scalar factors, direction kept.

    .. math::

        s_v &= [\max\{1, \max_i |ν_{ic}|/ν_{im}\}]^{-1},\quad ν̄^*_c = s_v ν̄_c ∈ D_ν
            && (14), (15) \\
        Δ^* &= ν̄^*_c − ν̄_s(t−τ_s),\quad
        s_a = [\max\{1, \max_i |Δ^*_i|/ν̃_i\}]^{-1},\quad ν̃_i = a_{im} τ_s && (16), (17), (13) \\
        ν̄_s(t) &= ν̄_s(t−τ_s) + s_a Δ^* = s_a s_v ν̄_c + (1 − s_a) ν̄_s(t−τ_s) && (18), (19)

    ν̄_s is a convex combination of two points of the box D_ν, so (9) holds, and
    |ν_is(t) − ν_is(t−τ_s)| = s_a |Δ*_i| ≤ ν̃_i, so (12) holds; the step is parallel to Δ*.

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
    ramp : bool
        Accept a previous output outside D_ν (limits lowered since): the output moves toward D_ν
        along the step at most at the rate limits (12). Default False: such a memory is an error.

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
    A last clamp to D_ν removes round-off only. Ratios beyond 2¹⁰⁰⁰ take the kernels' rare branch,
    so (9) and (12) hold for any finite input.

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
    return scale_law(_METHOD_I, nubar_c, nubar_s_prev, limits, dt, ramp=ramp)


def scale_method_two(
    nubar_c: Any, nubar_s_prev: Any, limits: ScalingLimits, dt: Any, *, ramp: bool = False
) -> ScalingStep:
    r"""Velocity scaling method II (paper eq. 20-22, as corrected in spec §5.3), in closed form.

    After the prescale of method I, ν̄*_c = s_v ν̄_c (eq. 14-15), method II returns the point nearest
    to ν̄*_c that satisfies both limits:

    .. math::

        ν̄_s(t) = \arg\min_x \tfrac12 \|x − ν̄^*_c\|^2
        \quad\text{s.t.}\quad |x_i| ≤ ν_{im},\ |x_i − ν_{is}(t−τ_s)| ≤ ν̃_i = a_{im}τ_s .

    **Why the QP is a per-component clip.** Write p = ν̄_s(t−τ_s), c = ν̄*_c. Both constraint sets are
    boxes with faces normal to the axes, so their intersection is x_i ∈ [ℓ_i, υ_i],
    ℓ_i = max(−ν_im, p_i − ν̃_i), υ_i = min(ν_im, p_i + ν̃_i), not empty because p ∈ D_ν (checked on
    input; by induction for the block). Cost and constraints separate by coordinate, and on an
    interval the parabola ½(x_i − c_i)² is minimised at x_i = min(max(c_i, ℓ_i), υ_i) (KKT: the
    multipliers c_i − υ_i ≥ 0 and ℓ_i − c_i ≥ 0 on the active bound; the cost is strictly convex, so
    the minimiser is unique). Since c ∈ D_ν the amplitude bounds never bind in exact arithmetic:
    method II is a per-axis rate limiter after s_v, it does not keep the direction of the step, and
    from the same p each component is at least as close to ν*_c as method I's
    (|clip(Δ*_i, ±ν̃_i)| ≥ s_a|Δ*_i|). ∎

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
    ramp : bool
        As `scale_method_one`: from a previous output outside D_ν, each axis moves toward its target
        at most at its rate limit, and is clamped to D_ν once it is inside.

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
    Δν̄*_s = ν̄*_c − ν̄_s(t−τ_s), which is data, and eq. (22) centres the rate box on ν*_ic(t−τ_s),
    which does not enforce (10). Here the unknown is ν̄_s(t), the cost ½‖ν̄_s(t) − ν̄*_c(t)‖², the box
    centred on the previous *output*; the redundant |x_i| ≤ ν_im is kept. Pinned by
    ``tests/unit/test_scaling_laws.py::test_method_two_rate_box_is_centred_on_the_previous_output``.
    """
    return scale_law(_METHOD_II, nubar_c, nubar_s_prev, limits, dt, ramp=ramp)
