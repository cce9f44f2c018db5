"""The record, the validation and the registry entry of the "I-jerk" law (`velscale.scaling.jerk`).

`check_memory` and the interval rule `dt_message` read ``limits.nu_max``, ``limits.a_max`` and
``limits.j_max``, so they serve a `velscale.scaling.jerk.JerkLimits` and a
`velscale.scaling.ScalingLimits` with ``j_max`` alike. `block` is the law's `LawBlock` for the
registry: the compiled entries of `velscale.scaling._jerk` that `VelocityScaler(method="I-jerk")`
calls, and the checks of its limits and memory.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from velscale._validate import FloatArray, finite_array
from velscale.errors import ValidationError
from velscale.scaling import _jerk as JK
from velscale.scaling.limits import AXES, RATE_UNITS, VELOCITY_UNITS, ScalingLimits

__all__ = ["JerkStep", "block_limits", "check_memory", "dt_message"]

#: Relative slack of the check that a given memory is stoppable at the walls (round-off of (J3)).
WALL_SLACK = JK.WALL_SLACK
_ULPS = JK._ULPS


def _reject_bool(name: str, value: Any, units: tuple[str, ...]) -> None:
    vals = value if isinstance(value, list | tuple) else [value]
    for i, v in enumerate(vals):
        if isinstance(v, bool | np.bool_ | complex | np.complexfloating):
            where = f"{name}[{i}]" if isinstance(value, list | tuple) else name
            raise ValidationError(f"{where} = {v!r} must be a real number ({units[i % 4]})")
    if isinstance(value, np.ndarray) and value.dtype.kind in ("b", "c"):
        raise ValidationError(f"{name} must be a real array, got dtype {value.dtype} ({units[0]})")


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


def check_memory(limits: Any, nu: FloatArray, rate: FloatArray, names: tuple[str, str]) -> None:
    """Reject a memory (ν̄_s, a_s) the law cannot continue from (arrays (..., 4), finite).

    Rules: |ν_is| ≤ ν_im (eq. 9); |a_is| ≤ a_im (eq. 10); the rate can stop before the wall it points
    to, a_is² ≤ 2 j_im (ν_im − sign(a_is) ν_is) (J3), up to a relative slack `WALL_SLACK` and 4 ulp
    of ν_im in the distance.
    """
    nu_name, rate_name = names
    m, a, j = limits.nu_max, limits.a_max, limits.j_max
    bad = np.abs(nu) > m
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        i = idx[-1]
        raise ValidationError(
            f"{_where(nu_name, idx)} = {float(nu[idx])!r} must lie in the amplitude box "
            f"[-{float(m[i])!r}, {float(m[i])!r}] ({AXES[i]}, {VELOCITY_UNITS[i]}; eq. 9)"
        )
    bad = np.abs(rate) > a
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        i = idx[-1]
        raise ValidationError(
            f"{_where(rate_name, idx)} = {float(rate[idx])!r} must lie in [-{float(a[i])!r}, "
            f"{float(a[i])!r}] ({AXES[i]}, {RATE_UNITS[i]}; eq. 10)"
        )
    room = m - np.sign(rate) * nu  # distance to the wall the rate points to
    # slack: relative WALL_SLACK plus 4 ulp of ν_im (a block output at the wall is exact to an ulp)
    bad = rate * rate > 2.0 * j * (room + _ULPS * m) * (1.0 + WALL_SLACK)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        i = idx[-1]
        raise ValidationError(
            f"{_where(rate_name, idx)} = {float(rate[idx])!r} cannot stop before the amplitude limit: "
            f"rate^2 must be <= 2 j_max (nu_max - |nu|) = {float(2.0 * j[i] * room[idx])!r} "
            f"({AXES[i]}, {RATE_UNITS[i]}; with {nu_name} = {float(nu[idx])!r} {VELOCITY_UNITS[i]})"
        )


def _dt_message(label: str, dt: float, limits: Any) -> str | None:
    if not (math.isfinite(dt) and dt > 0.0):
        return f"{label} = {dt!r} must be finite and > 0 (s)"
    if dt < JK.TINY:
        return f"{label} = {dt!r} must be >= {JK.TINY!r} (s; a normal float)"
    for name, arr, units in (
        ("a_max", limits.a_max, VELOCITY_UNITS),
        ("j_max", limits.j_max, RATE_UNITS),
    ):
        for i, v in enumerate(arr.tolist()):
            if not v * dt >= JK.TINY:
                return (
                    f"{label} = {dt!r} s: {name}[{i}]*dt = {v * dt!r} must be >= {JK.TINY!r} "
                    f"({units[i]}; a normal float)"
                )
    return None


def _check_dt(dt: Any, limits: Any) -> FloatArray:
    raw = np.asarray(dt)
    if raw.dtype.kind in ("b", "c"):
        raise ValidationError(f"dt must be real numbers, got dtype {raw.dtype} (s)")
    d = np.asarray(raw, dtype=np.float64)
    flat = d.reshape(-1)
    for k in range(flat.shape[0]):
        msg = _dt_message("dt", float(flat[k]), limits)
        if msg is not None:
            if d.ndim:
                idx = tuple(int(i) for i in np.unravel_index(k, d.shape))
                msg = msg.replace("dt =", f"{_where('dt', idx)} =", 1)
            raise ValidationError(msg)
    return d


dt_message = _dt_message


def block_limits(limits: ScalingLimits) -> FloatArray:
    """`limits.jerk_packed` for the compiled entries of "I-jerk", after checking that the law can use
    the limits: `j_max` given, and none of issue 8's `nu_min`, `a_decel`, `deadband` (the law keeps
    the symmetric box of eq. 9 and one rate bound per axis; a limit it would ignore is an error).

    Raises
    ------
    velscale.errors.ValidationError
        ``method = 'I-jerk' needs ScalingLimits(..., j_max=...)`` or naming the unsupported field.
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
    if limits.kernel.general:
        for name, value, default in (
            ("nu_min", limits.nu_min, -limits.nu_max),
            ("a_decel", limits.a_decel, limits.a_max),
            ("deadband", limits.deadband, np.zeros(4)),
        ):
            if not np.array_equal(value, default):
                raise ValidationError(
                    f"{name} = {value.tolist()} is not supported by method = 'I-jerk' yet "
                    "(it keeps the symmetric box nu_min = -nu_max, a_decel = a_max, no deadband)"
                )
    return limits.jerk_packed
