"""The checks of the scaling block's inputs: real numbers, limit vectors and the sampling interval.

`real_array` rejects bools, complex numbers and strings before a float conversion would accept them
silently; `limit_vector` and `vector` check a field of `velscale.scaling.ScalingLimits` entry by
entry; `dt_message` words the one rule every sampling interval must satisfy (the compiled rule,
which decides, is `velscale.scaling._kernels.interval_ok`), `check_dt` and `dt_error` apply it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.scaling._kernels import TINY, interval_ok, intervals_ok
from velscale.scaling._names import VELOCITY_UNITS

__all__ = [
    "TINY",
    "Rate",
    "check_dt",
    "dt_error",
    "dt_message",
    "limit_vector",
    "rate_floor",
    "real_array",
    "vector",
]


def real_array(name: str, value: Any, unit: str = "m/s, rad/s") -> FloatArray:
    """`value` as a float64 array; bools, complex numbers, strings and other objects are an error.

    ``np.asarray(value, dtype=float64)`` would turn True into 1.0, '0.5' into 0.5 and drop an
    imaginary part with only a warning; an input like that is a bug in the caller, so it is rejected.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} = {value!r} is not numeric ({unit})") from exc
    kind = raw.dtype.kind
    if kind == "f" or kind in "iu":
        return raw if raw.dtype == np.float64 else raw.astype(np.float64)
    if kind not in "bc":
        what = "a str" if kind in "US" else f"of type {raw.dtype}"
        raise ValidationError(f"{name} = {value!r} is not numeric ({unit}): {what}, not a number")
    what = "a bool" if kind == "b" else "complex"
    flat = raw.reshape(-1)
    k = int(np.argmax(flat.imag != 0)) if kind == "c" and flat.size else 0
    idx = tuple(int(i) for i in np.unravel_index(k, raw.shape)) if raw.ndim else ()
    label = f"{name}[{', '.join(map(str, idx))}]" if idx else name
    v = raw[idx].item() if raw.size else value
    raise ValidationError(f"{label} = {v!r} must be a real number, not {what} ({unit})")


def vector(name: str, value: Any, units: tuple[str, ...], rule: str, n: int = 4) -> FloatArray:
    """A real, finite scalar (broadcast) or n entries; a read-only float64 array. `rule` is the
    field's rule, quoted when an entry is not finite; `units` labels each entry's message."""
    if isinstance(value, list | tuple):
        for i, v in enumerate(value):
            if not isinstance(v, str):
                real_array(f"{name}[{i}]", v, units[min(i, len(units) - 1)])
    arr = real_array(name, value, ", ".join(dict.fromkeys(units)))
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValidationError(f"{name} must be a scalar or have length {n}, got shape {arr.shape}")
    for i, v in enumerate(arr.tolist()):
        if not math.isfinite(v):
            raise ValidationError(f"{name}[{i}] = {v!r} {rule} ({units[i]})")
    out = np.array(arr, dtype=np.float64)
    out.setflags(write=False)
    return out


def limit_vector(name: str, value: Any, units: tuple[str, ...], n: int = 4) -> FloatArray:
    """A real scalar (broadcast) or n entries, each finite and ≥ `TINY` (a subnormal limit would make
    1/limit overflow in the kernels); a read-only float64 array."""
    arr = vector(name, value, units, "must be finite and > 0", n)
    for i, v in enumerate(arr.tolist()):
        if not v > 0.0:
            raise ValidationError(f"{name}[{i}] = {v!r} must be finite and > 0 ({units[i]})")
        if v < TINY:
            raise ValidationError(
                f"{name}[{i}] = {v!r} must be >= {TINY!r}, a normal float ({units[i]})"
            )
    return arr


#: A further rate an interval rule applies to (`dt_message`'s `more`): (field name, values per axis,
#: units of value·dt per axis, what the product is).
Rate = tuple[str, FloatArray, tuple[str, ...], str]


def rate_floor(*rates: FloatArray) -> float:
    """min(1, every entry of `rates`): the `floor` of the compiled interval rule `interval_ok`."""
    return min([1.0, *(float(r.min()) for r in rates if r.size)])


def dt_message(
    label: str,
    dt: float,
    a_max: FloatArray,
    units: tuple[str, ...] | None = None,
    *,
    more: Sequence[Rate] = (),
) -> str | None:
    """The part of the interval rule `dt` breaks, as a message naming it `label`; None when valid.

    The rule is the compiled `velscale.scaling._kernels.interval_ok` (which decides here too): dt
    finite and > 0, dt itself and every rate bound ν̃_i = a_im dt (eq. 13) normal floats (≥ `TINY`),
    so that 1/dt and 1/ν̃_i are finite; a law with further rates (the jerk bound j_im dt of
    "I-jerk") passes them in `more`, checked the same way.

    Parameters
    ----------
    label : str
        How the message names the interval (``"dt"``, ``"t[3] - t[2]"``).
    dt : float
        The interval, s.
    a_max : numpy.ndarray, shape (n,)
        The rates the rule applies to: min(a_max, a_decel, the group's a_max) per axis
        (`velscale.scaling.ScalingLimits.rate_floors`), m/s², rad/s².
    units : tuple of str, optional
        Velocity units per axis (of a_max·dt), for the message; default the paper's.
    more : sequence of (name, values, units, what), optional
        Further rates of the law (`Rate`), named `name` in the message.
    """
    dt = float(dt)
    if interval_ok(rate_floor(a_max, *(r[1] for r in more)), dt):
        return None
    if not (math.isfinite(dt) and dt > 0.0):
        return f"{label} = {dt!r} must be finite and > 0 (s)"
    if not dt >= TINY:
        return f"{label} = {dt!r} must be >= {TINY!r} (s; a normal float)"
    rates: tuple[Rate, ...] = (
        ("a_max", a_max, units or VELOCITY_UNITS, "the rate bound of eq. 13"),
        *more,
    )
    for name, values, unit, what in rates:
        for i, a in enumerate(values.tolist()):
            if not a * dt >= TINY:
                return (
                    f"{label} = {dt!r} s: {name}[{i}]*dt = {a * dt!r} must be >= {TINY!r} "
                    f"({unit[i] or 'unnamed unit'}; a normal float, {what})"
                )
    return f"{label} = {dt!r} is not a valid interval (s)"  # unreachable: `interval_ok` is exact


def dt_error(
    label: str,
    dt: float,
    a_max: FloatArray,
    units: tuple[str, ...] | None = None,
    *,
    more: Sequence[Rate] = (),
) -> ValidationError:
    """`dt_message` as an exception (for a `dt` known to break the rule)."""
    msg = dt_message(label, dt, a_max, units, more=more)
    return ValidationError(msg or f"{label} = {dt!r} is not valid")


def check_dt(
    dt: Any,
    a_max: FloatArray,
    label: str = "dt",
    units: tuple[str, ...] | None = None,
    *,
    more: Sequence[Rate] = (),
) -> FloatArray:
    """`dt` (scalar or array, s) as float64 after checking every entry against the interval rule
    (`dt_message`; the entries are tested by the compiled `intervals_ok`)."""
    d = real_array(label, dt, "s")
    flat = np.ascontiguousarray(d).reshape(-1)
    ok = intervals_ok(rate_floor(a_max, *(r[1] for r in more)), flat)
    if not ok.all():
        k = int(np.argmin(ok))
        idx = tuple(int(i) for i in np.unravel_index(k, d.shape))
        where = f"{label}[{', '.join(map(str, idx))}]" if idx else label
        raise dt_error(where, float(flat[k]), a_max, units, more=more)
    return d
