"""The record, the validation and the registry entry of the "I-jerk" law (`velscale.scaling.jerk`).

`check_memory` and the interval rule `dt_message` / `check_dt` (the shared rule of
`velscale.scaling._checks` on this law's rates) read the law's packed limits (`rows_of`), so they
serve a `velscale.scaling.jerk.JerkLimits` and a `velscale.scaling.ScalingLimits` with ``j_max``
alike. `block` is the law's `LawBlock` for the
registry: the compiled entries of `velscale.scaling._jerk` that `VelocityScaler(method="I-jerk")`
calls, and the checks of its limits and memory.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from velscale._validate import FloatArray, finite_array
from velscale.errors import ValidationError
from velscale.scaling import _jerk as JK
from velscale.scaling._checks import Rate
from velscale.scaling._checks import check_dt as shared_check_dt
from velscale.scaling._checks import dt_message as shared_dt_message
from velscale.scaling.limits import AXES, RATE_UNITS, VELOCITY_UNITS, ScalingLimits

__all__ = ["JerkStep", "block_limits", "check_dt", "check_memory", "dt_message", "rows_of"]

#: Relative slack of the check that a given memory is stoppable at the walls (round-off of (J3)).
WALL_SLACK = JK.WALL_SLACK
_ULPS = JK._ULPS


class JerkStep(NamedTuple):
    """Result of one "I-jerk" sample (or a batch, or a sequence of them); a new, immutable record.

    Attributes
    ----------
    nu_s : numpy.ndarray, shape (..., 4)
        Scaled command ν̄_s = [u, p, q, r], [m/s, rad/s].
    a_s : numpy.ndarray, shape (..., 4)
        Its rate a_s = (ν̄_s − ν̄_s(t − τ_s))/τ_s, the memory for the next sample, [m/s², rad/s²].
    s_v : float or numpy.ndarray, shape (...)
        Amplitude factor of eq. (14) in (0, 1].
    s_a : float or numpy.ndarray, shape (...)
        Planned progress σ' τ_s along Δ* (J2): ν̄_s = ν̄_s(t − τ_s) + s_a Δ* while the rate lies along
        Δ*; ≤ 0 while a rate pointing away is braked.
    amp_mask : int or numpy.ndarray, shape (...)
        Bit i set when |ν_ic| > ν_im (eq. 9) on reduced axis i.
    rate_mask : int or numpy.ndarray, shape (...)
        Bit i set when axis i did not reach ν*_ic this sample (a rate, jerk or braking bound held it).
    dt : float or numpy.ndarray, shape (...)
        Interval τ_s used, s.
    """

    nu_s: FloatArray
    a_s: FloatArray
    s_v: Any
    s_a: Any
    amp_mask: Any
    rate_mask: Any
    dt: Any

    def __eq__(self, other: object) -> bool:
        return self is other

    def __ne__(self, other: object) -> bool:
        return self is not other

    def __hash__(self) -> int:
        return id(self)


def _real(name: str, value: Any, unit: str) -> FloatArray:
    raw = np.asarray(value)
    if raw.dtype.kind in ("b", "c"):
        raise ValidationError(f"{name} must be real numbers, got dtype {raw.dtype} ({unit})")
    return finite_array(name, raw, unit=unit)


def _vec4(name: str, value: Any, unit: str) -> FloatArray:
    arr = _real(name, value, unit)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValidationError(f"{name} must have shape (..., 4) [u, p, q, r], got {arr.shape}")
    return arr


def _where(name: str, idx: tuple[int, ...]) -> str:
    return f"{name}[{', '.join(str(i) for i in idx)}]"


def rows_of(limits: Any) -> FloatArray:
    """The packed limits of a `velscale.scaling.jerk.JerkLimits` or a `ScalingLimits` with j_max."""
    rows = getattr(limits, "_lim3", None)
    return block_limits(limits) if rows is None else rows


def check_memory(limits: Any, nu: FloatArray, rate: FloatArray, names: tuple[str, str]) -> None:
    """Reject a memory (ν̄_s, a_s) the law cannot continue from (arrays (..., 4), finite).

    Rules: nu_min,i ≤ ν_is ≤ ν_im (eq. 9); |a_is| ≤ a_i = min(a_im, a_decel,i) (eq. 10,
    `block_limits`); the rate can stop before the wall it points to, a_is² ≤ 2 j_im (ν_im − ν_is) for
    a_is > 0, a_is² ≤ 2 j_im (ν_is − nu_min,i) for a_is < 0 (J3), up to a relative slack
    `WALL_SLACK` and 4 ulp of ν_im in the distance.
    """
    nu_name, rate_name = names
    rows = rows_of(limits)
    m, a, j, lo = rows[0], rows[1], rows[2], rows[3]
    bad = (nu > m) | (nu < lo)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        i = idx[-1]
        raise ValidationError(
            f"{_where(nu_name, idx)} = {float(nu[idx])!r} must lie in the amplitude box "
            f"[{float(lo[i])!r}, {float(m[i])!r}] ({AXES[i]}, {VELOCITY_UNITS[i]}; eq. 9)"
        )
    bad = np.abs(rate) > a
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        i = idx[-1]
        raise ValidationError(
            f"{_where(rate_name, idx)} = {float(rate[idx])!r} must lie in [-{float(a[i])!r}, "
            f"{float(a[i])!r}] ({AXES[i]}, {RATE_UNITS[i]}; eq. 10)"
        )
    room = np.where(rate < 0.0, nu - lo, m - nu)  # distance to the wall the rate points to
    # slack: relative WALL_SLACK plus 4 ulp of ν_im (a block output at the wall is exact to an ulp)
    bad = rate * rate > 2.0 * j * (room + _ULPS * m) * (1.0 + WALL_SLACK)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        i = idx[-1]
        raise ValidationError(
            f"{_where(rate_name, idx)} = {float(rate[idx])!r} cannot stop before the amplitude limit: "
            f"rate^2 must be <= 2 j_max (distance to that wall) = {float(2.0 * j[i] * room[idx])!r} "
            f"({AXES[i]}, {RATE_UNITS[i]}; with {nu_name} = {float(nu[idx])!r} {VELOCITY_UNITS[i]})"
        )


def _jerk_rates(limits: Any) -> tuple[FloatArray, tuple[Rate, ...]]:
    """The rates of the interval rule for "I-jerk": a_i = min(a_im, a_decel,i), and the jerk bound."""
    rows = rows_of(limits)
    return rows[1], (("j_max", rows[2], RATE_UNITS, "the jerk bound of one interval"),)


def dt_message(label: str, dt: float, limits: Any) -> str | None:
    """The shared interval rule's message (`velscale.scaling._checks.dt_message`) on the law's
    rates: a_i dt (eq. 13) and the jerk bound j_im dt; None when `dt` is valid."""
    a, more = _jerk_rates(limits)
    return shared_dt_message(label, dt, a, VELOCITY_UNITS, more=more)


def check_dt(dt: Any, limits: Any) -> FloatArray:
    """`dt` (scalar or array, s) as float64 after checking every entry against the law's interval
    rule (`velscale.scaling._checks.check_dt`)."""
    a, more = _jerk_rates(limits)
    return shared_check_dt(dt, a, "dt", VELOCITY_UNITS, more=more)


def block_limits(limits: ScalingLimits) -> FloatArray:
    """The packed limits of the compiled "I-jerk" entries, (`JK.ROWS`, 4) read-only rows
    [ν_max; a; j_max; nu_min; deadband] (`velscale.scaling._jerk.JerkKernelLimits`), after checking
    that the law can use `limits` (`j_max` given).

    Issue 8's fields: the box D_ν = ×_i [nu_min,i, ν_im] (its walls are the braking points of (J3)),
    the deadband before the prescale (J0), and one rate bound per axis a_i = min(a_im, a_decel,i)
    in both directions — conservative: |Δν_is| ≤ a_i τ_s satisfies the bound of a growing |ν_is|
    (a_im) and of a shrinking one (a_decel,i), through 0 as well (`_kernels.rate_interval`), and a
    bound that switched with the direction of motion would jump, which the jerk bound forbids.

    Raises
    ------
    velscale.errors.ValidationError
        ``method = 'I-jerk' needs ScalingLimits(..., j_max=...)``.
    """
    if limits.jerk_packed is None:
        raise ValidationError(
            "method = 'I-jerk' needs a jerk bound: ScalingLimits(..., j_max=...) "
            "(m/s^3, rad/s^3; j_max > 0 per axis u, p, q, r)"
        )
    if limits.custom or limits.groups:
        what = "norm groups" if limits.groups else f"the axes {list(limits.axes)!r}"
        raise ValidationError(
            f"method = 'I-jerk' works on the paper's axes [u, p, q, r] without norm groups; the "
            f"limits have {what} (use method I or II, or drop them)"
        )
    a = np.minimum(limits.a_max, limits.a_decel)
    rows = np.stack([limits.nu_max, a, limits.jerk_packed[2], limits.nu_min, limits.deadband])
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    rows.setflags(write=False)
    return rows
