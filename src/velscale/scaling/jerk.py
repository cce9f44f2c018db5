r"""The jerk-limited scaling law "I-jerk": method I's direction, plus a bound on the change of the rate.

A new law (issue 11), not in the paper; it builds on the paper's amplitude prescale (eq. 14-15), its
discrete rate limit (eq. 12-13) and method I's single step along Δ* (eq. 16-19). Everything below is
this project's derivation.

Theory
------
*Memory and limits.* The block keeps its output ν̄_s and its rate a_s = (ν̄_s(t) − ν̄_s(t − τ_s))/τ_s
(τ_s = dt, eq. 13). Each sample, on every reduced axis i,

* |ν_is| ≤ ν_im (eq. 9),  |a_is| ≤ a_im (eq. 10, in the discrete form of eq. 12-13),
* |a_is(t) − a_is(t − τ_s)| ≤ j_im τ_s (the jerk bound, j_im > 0).

*Issue 8's limits.* With an asymmetric box the walls are nu_min,i ≤ 0 < ν_im (D_ν = ×_i [nu_min,i,
ν_im]; the "±ν_im" below read as these two walls); a deceleration limit a_decel makes the rate bound
a_i = min(a_im, a_decel,i) in both directions (conservative: it satisfies the bound of a growing and
of a shrinking |ν_is|, also through 0; a bound that switched with the direction of motion would
jump, which the jerk bound cannot follow), read as a_im below; the deadband zeroes |ν_ic| ≤ db_i
before (J0), and the prescale (J0) takes the wall on the command's side (eq. 14 on the asymmetric
box, as `velscale.scaling._kernels._general`). The guarantees below hold unchanged
(``tests/property/test_scaling_jerk_general_properties.py``).

*(J1) Braking without overshoot, exact for any sampling.* Treat one axis as a double integrator: the
distance to a point, e ≥ 0, shrinks by a τ each sample, and a may drop by at most j τ. If a² ≤ 2 j e
holds after a sample, the axis can stop at the point without passing it, **whatever the later
intervals are**: braking at the jerk limit gives a_n = max(0, a − j T_n) with T_n the elapsed time,
and the distance it covers, Σ a_n τ_n, is a right Riemann sum of the decreasing a − j t, hence at most
∫ = a²/(2j) ≤ e. The set a² ≤ 2 j e is invariant under that braking step (with a' = a − jτ ≥ 0 and
e' = e − a'τ, 2 j e' − a'² ≥ j²τ² ≥ 0), and it is the exact set for unknown intervals: as τ → 0 the
discrete motion tends to the continuous one, whose stopping distance is a²/(2j). The largest rate
admissible *this* sample is therefore the root of v² = 2 j (e − v τ):
``brake_rate(e, j, τ) = 2 j e / (j τ + sqrt((j τ)² + 2 j e))``, and then also v τ ≤ e. Close to the
point this rule converges quadratically (e' ≈ e²/(2 j τ²)), so the approach ends in a few samples and
does not creep.

*(J2) One s-curve along the step (phase synchronisation).* Prescale as method I,
ν̄*_c = s_v ν̄_c ∈ D_ν (eq. 14-15), and write the remaining step Δ* = ν̄*_c − ν̄_s(t − τ_s) (eq. 16)
with a scalar progress σ ∈ [0, 1]: ν̄ = ν̄_s(t − τ_s) + σ Δ*, so a_i = σ' Δ*_i. The per-axis limits
become scalar ones, A_σ = min_i a_im/|Δ*_i| and J_σ = min_i j_im/|Δ*_i|, and the current rate has the
progress rate β = ⟨a_s, Δ*⟩_W / ⟨Δ*, Δ*⟩_W (W = diag(1/ν_im²), so axes of different units mix
without a unit). The plan is the one-dimensional rule (J1) on σ, re-planned every sample:
σ' = clip(brake_rate(1, J_σ, τ), β − J_σ τ, min(A_σ, β + J_σ τ)), the desired rate σ' Δ*, and the
reported s_a = σ' τ (ν̄_s = ν̄_s(t − τ_s) + s_a Δ* as in eq. 19 while the rate lies along Δ*). The
lower end brakes at the jerk limit a progress rate that can no longer stop.

*(J3) The admissible interval per axis.* lo_i ≤ a_is ≤ hi_i with the jerk box a_is(t − τ_s) ± j_im τ,
the rate box ±a_im, and the amplitude walls ±ν_im as braking points (J1):
a_is ≤ brake_rate(ν_im − ν_is, j_im, τ), a_is ≥ −brake_rate(ν_im + ν_is, j_im, τ). So eq. (9) holds
at every sample and the walls stay stoppable.

*(J4) No overshoot.* Toward ν*_ic, a_is ≤ brake_rate(|Δ*_i|, j_im, τ) while that is reachable
within the jerk box, else the axis brakes at the jerk limit (overshoot is then unavoidable: the
command changed under a rate that can no longer stop); and an axis whose rate is zero or points to
ν*_ic keeps a rate of that sign (0 ≤ sign(Δ*_i) a_is), so it never turns back.

*(J5)* a_is = clip(σ' Δ*_i, lo_i, hi_i), ν_is = ν_is(t − τ_s) + a_is τ, clamped to D_ν and, while
the axis can stop at ν*_ic, to the near side of ν*_ic (both clamps remove round-off only).

*Guarantees.* (a) The interval of (J3)-(J4) is never empty: braking each axis toward a zero rate
(a → sign(a) max(|a| − jτ, 0)) satisfies every bound (it keeps the sign of a, and brake_rate ≥ 0)
when the memory is stoppable at the walls (an invariant of (J3), checked for a given memory). So the amplitude, rate and jerk limits hold at every
sample, for any command and any interval sequence. (b) Toward a constant target, once an axis is
stoppable there (in particular from rest, or after it has turned toward the target), it approaches
monotonically and never passes the target (J4 is invariant by (J1)); a target 0 is therefore
approached without a sign change (no backing up, the ros_controllers #359 failure). More generally an
axis never leaves the hull of its start and the targets it was stoppable toward: a noisy command keeps
the output inside the band of its samples and the start (no limit cycle, the control_toolbox #240
failure). (c) From rest (a_s = 0, any ν̄_s in D_ν) toward a constant command, a_s stays parallel to Δ*: the plan (J2) meets
every bound of (J3)-(J4), since J_σ |Δ*_i| ≤ j_im, A_σ |Δ*_i| ≤ a_im and the scalar braking condition
scales to each axis, so the clip is inactive and ν̄_s stays on the segment from the start to ν̄*_c
(method I's property, eq. 19). (d) With a rate not along the new Δ* (the command changed mid-motion)
the clip may act; the direction is then not kept during the transient, but (a) and the per-axis (b)
still hold. The time to reach a target from rest is that of the time-optimal phase-synchronised
s-curve (the scalar problem with A_σ, J_σ; the two may bind on different axes), plus a few samples
(the discrete rule lands by quadratic convergence).

API
---
`JerkLimits`
    Validated, frozen ν_m, a_m, j_m.
`scale_jerk`
    The pure law ``scale_jerk(nubar_c, nubar_s_prev, rate_prev, limits, dt) -> JerkStep``; batches
    (..., 4) give the same results as rows.
The stateful block is `velscale.scaling.VelocityScaler` with ``method="I-jerk"`` (the registered law:
memory (ν̄_s, a_s), ``reset(t0, nubar_s0, rate0)``, ``step``, ``run``, ``on_invalid``), and the
compiled cascade runs the same kernel (`velscale.control._kernels.scale`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.scaling import _jerk as JK
from velscale.scaling._checks import limit_vector
from velscale.scaling._jerk_support import (
    JerkStep,
    _vec4,
    block_limits,
    check_dt,
    check_memory,
)
from velscale.scaling.limits import (
    JERK_UNITS,
    RATE_UNITS,
    VELOCITY_UNITS,
    ScalingLimits,
)

__all__ = ["JerkLimits", "JerkStep", "check_memory", "scale_jerk"]

_ndarray = np.ndarray
_F64 = np.dtype(np.float64)
_SHAPE4 = (4,)
_empty = np.empty
_new = tuple.__new__
_law_row = JK.law_row


def _is_row(x: Any) -> bool:
    return type(x) is _ndarray and x.shape == _SHAPE4 and x.dtype is _F64


@dataclass(frozen=True, slots=True, eq=False, init=False)
class JerkLimits:
    """Amplitude, rate and jerk limits of ν̄ = [u, p, q, r] for the "I-jerk" law.

    Parameters
    ----------
    nu_max : float or array_like, shape (4,)
        ν_im > 0 (eq. 9), [m/s, rad/s, rad/s, rad/s]; a scalar applies to all four.
    a_max : float or array_like, shape (4,)
        a_im > 0 (eq. 10), [m/s², rad/s²].
    j_max : float or array_like, shape (4,)
        j_im > 0, the bound on the change of the rate, |Δa_is| ≤ j_im τ_s, [m/s³, rad/s³].

    Raises
    ------
    velscale.errors.ValidationError
        An entry not finite and > 0, or below the smallest normal float, e.g.
        ``j_max[1] = -2.0 must be finite and > 0 (rad/s^3)``.

    Examples
    --------
    >>> lim = JerkLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=1.0, j_max=2.0)
    >>> lim.j_max
    array([2., 2., 2., 2.])
    """

    nu_max: FloatArray
    a_max: FloatArray
    j_max: FloatArray
    _lim3: FloatArray = field(init=False, repr=False)

    def __init__(self, nu_max: Any, a_max: Any, j_max: Any) -> None:
        rows = []
        for name, value, units in (
            ("nu_max", nu_max, VELOCITY_UNITS),
            ("a_max", a_max, RATE_UNITS),
            ("j_max", j_max, JERK_UNITS),
        ):
            rows.append(limit_vector(name, value, units))  # finite, >= TINY, real (no bool)
        rows += [-rows[0], np.zeros(4)]  # the symmetric box D_ν, no deadband (`JK.ROWS`)
        lim3 = np.ascontiguousarray(np.stack(rows))
        lim3.setflags(write=False)
        named = JK.JerkKernelLimits(*lim3)  # views of the rows, by name
        for name in ("nu_max", "a_max", "j_max"):
            object.__setattr__(self, name, getattr(named, name))
        object.__setattr__(self, "_lim3", lim3)

    @classmethod
    def from_scaling(cls, limits: ScalingLimits, j_max: Any = None) -> JerkLimits:
        """The limits of a `velscale.scaling.ScalingLimits` plus a jerk bound `j_max` [m/s³, rad/s³]
        (default: ``limits.j_max``, which must then be given)."""
        if not isinstance(limits, ScalingLimits):
            raise ValidationError(
                f"limits must be a velscale.scaling.ScalingLimits, got {type(limits).__name__}"
            )
        if limits.kernel.general:
            raise ValidationError(
                "JerkLimits keeps the symmetric box without a_decel or deadband: pass the "
                "ScalingLimits (with j_max) itself to scale_jerk or VelocityScaler"
            )
        if j_max is None:
            block_limits(limits)
            j_max = limits.j_max
        return cls(limits.nu_max, limits.a_max, j_max)

    @classmethod
    def _of_rows(cls, rows: FloatArray) -> JerkLimits:
        """The law's packed limits `rows` (`block_limits`) as a record (no validation; a_max is then
        the rate bound min(a_max, a_decel); the pure law's general path)."""
        self = object.__new__(cls)
        for name, value in (("nu_max", rows[0]), ("a_max", rows[1]), ("j_max", rows[2])):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_lim3", rows)
        return self

    @property
    def scaling(self) -> ScalingLimits:
        """The amplitude and rate limits alone, as a `velscale.scaling.ScalingLimits` (for method I)."""
        return ScalingLimits(self.nu_max, self.a_max)

    @property
    def kernel(self) -> JK.JerkKernelLimits:
        """The named record the row kernel `velscale.scaling._jerk.jerk_row` reads."""
        return JK.JerkKernelLimits(*self._lim3)

    def __repr__(self) -> str:
        return (
            f"JerkLimits(nu_max={self.nu_max.tolist()}, a_max={self.a_max.tolist()}, "
            f"j_max={self.j_max.tolist()})"
        )


# --------------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------------


def _check_limits(limits: Any) -> JerkLimits:
    if isinstance(limits, ScalingLimits) and limits.j_max is not None:
        return JerkLimits._of_rows(block_limits(limits))
    if not isinstance(limits, JerkLimits):
        got = type(limits).__name__ + (
            " without j_max" if isinstance(limits, ScalingLimits) else ""
        )
        raise ValidationError(
            "limits must be a velscale.scaling.jerk.JerkLimits or a velscale.scaling.ScalingLimits "
            f"with j_max, got {got}"
        )
    return limits


# --------------------------------------------------------------------------------------------------
# the pure law
# --------------------------------------------------------------------------------------------------


def scale_jerk(
    nubar_c: Any, nubar_s_prev: Any, rate_prev: Any, limits: JerkLimits, dt: Any
) -> JerkStep:
    """The "I-jerk" law: amplitude (eq. 9), rate (eq. 10) and jerk bounds, direction of method I.

    Parameters
    ----------
    nubar_c : array_like, shape (..., 4)
        Commanded ν̄_c = [u, p, q, r], [m/s, rad/s].
    nubar_s_prev : array_like, shape (..., 4)
        Previous output ν̄_s(t − τ_s), inside D_ν (eq. 9).
    rate_prev : array_like, shape (..., 4)
        Previous rate a_s(t − τ_s) [m/s², rad/s²]: inside the rate box and stoppable before the
        amplitude walls (see `check_memory`); zeros from rest.
    limits : JerkLimits or ScalingLimits
        A `velscale.scaling.ScalingLimits` must have ``j_max`` (issue 8's nu_min, a_decel and
        deadband are read as in the module notes); a `JerkLimits` takes the one-row fast path.
    dt : float or array_like, shape (...)
        Interval τ_s, s (eq. 13); finite, with dt, a_im dt and j_im dt normal floats.

    Returns
    -------
    JerkStep
        Batches come back with the broadcast batch shape; row k equals the law on row k.

    Raises
    ------
    velscale.errors.ValidationError
        Wrong shapes, non-finite entries, a memory outside the rules of `check_memory`, a bad dt.

    Notes
    -----
    The algorithm (J0)-(J5) and its guarantees are in the module docstring.

    Examples
    --------
    >>> lim = JerkLimits(nu_max=1.0, a_max=1.0, j_max=10.0)
    >>> step = scale_jerk([1.0, 0.0, 0.0, 0.0], np.zeros(4), np.zeros(4), lim, 0.01)
    >>> step.a_s  # the rate may grow by at most j_max dt = 0.1
    array([0.1, 0. , 0. , 0. ])
    """
    if (
        type(dt) is float
        and type(limits) is JerkLimits
        and _is_row(nubar_c)
        and _is_row(nubar_s_prev)
        and _is_row(rate_prev)
    ):  # one row of float64: validation and law in one compiled call
        out = _empty(8)
        st, s_v, s_a, amp, rate = _law_row(
            limits._lim3, nubar_c, nubar_s_prev, rate_prev, dt, out[:4], out[4:]
        )
        if not st:
            return _new(JerkStep, (out[:4], out[4:], s_v, s_a, amp, rate, dt))
    lim = _check_limits(limits)  # the general path (also builds the message of a bad row)
    c = _vec4("nubar_c", nubar_c, "m/s, rad/s")
    p = _vec4("nubar_s_prev", nubar_s_prev, "m/s, rad/s")
    r = _vec4("rate_prev", rate_prev, "m/s^2, rad/s^2")
    d = check_dt(dt, lim)
    try:
        shape = np.broadcast_shapes(c.shape[:-1], p.shape[:-1], r.shape[:-1], d.shape)
    except ValueError as exc:
        raise ValidationError(
            f"batch shapes do not broadcast: nubar_c {c.shape}, nubar_s_prev {p.shape}, "
            f"rate_prev {r.shape}, dt {d.shape}"
        ) from exc
    check_memory(lim, p, r, ("nubar_s_prev", "rate_prev"))
    n = int(np.prod(shape))
    cf = np.ascontiguousarray(np.broadcast_to(c, (*shape, 4)).reshape(n, 4))
    pf = np.ascontiguousarray(np.broadcast_to(p, (*shape, 4)).reshape(n, 4))
    rf = np.ascontiguousarray(np.broadcast_to(r, (*shape, 4)).reshape(n, 4))
    df = np.ascontiguousarray(np.broadcast_to(d, shape).reshape(n))
    out = _empty((n, 4))
    out_rate = _empty((n, 4))
    s_v = _empty(n)
    s_a = _empty(n)
    amp = _empty(n, dtype=np.int64)
    rate = _empty(n, dtype=np.int64)
    JK.jerk_batch(cf, pf, rf, lim.kernel, df, out, out_rate, s_v, s_a, amp, rate)
    if shape == ():
        return JerkStep(
            out[0],
            out_rate[0],
            float(s_v[0]),
            float(s_a[0]),
            int(amp[0]),
            int(rate[0]),
            float(df[0]),
        )
    return JerkStep(
        out.reshape(*shape, 4),
        out_rate.reshape(*shape, 4),
        s_v.reshape(shape),
        s_a.reshape(shape),
        amp.astype(np.uint8).reshape(shape),
        rate.astype(np.uint8).reshape(shape),
        df.reshape(shape),
    )
