"""Input validation shared by every public entry point.

All checks raise `velscale.errors.ValidationError` with a message that names the field, index, value,
rule and unit. Numerical cores never call these; the public wrappers do, once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from velscale.errors import ValidationError

FloatArray = NDArray[np.float64]


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def _fmt_index(idx: tuple[int, ...]) -> str:
    return "[" + ", ".join(str(i) for i in idx) + "]"


def finite_array(
    name: str,
    value: Any,
    *,
    shape: Sequence[int | None] | None = None,
    unit: str = "",
    min_ndim: int = 0,
) -> FloatArray:
    """Convert `value` to a float64 array and check its shape and finiteness.

    Parameters
    ----------
    name : str
        Field name used in messages.
    value : array_like
        The value to check.
    shape : sequence of int or None, optional
        Required trailing shape; ``None`` entries match any size.
    unit : str
        Unit shown in messages.
    min_ndim : int
        Minimum number of dimensions.

    Returns
    -------
    numpy.ndarray
        A float64 array (a copy only when a conversion was needed).
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} = {value!r} is not numeric{_unit(unit)}") from exc
    if arr.ndim < min_ndim:
        raise ValidationError(
            f"{name} must have at least {min_ndim} dimension(s), got shape {arr.shape}"
        )
    if shape is not None:
        want = tuple(shape)
        tail = arr.shape[arr.ndim - len(want) :] if arr.ndim >= len(want) else None
        if tail is None or any(w is not None and w != s for w, s in zip(want, tail, strict=True)):
            pretty = "(..., " + ", ".join("*" if w is None else str(w) for w in want) + ")"
            raise ValidationError(f"{name} must have shape {pretty}, got {arr.shape}")
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        idx = tuple(int(i) for i in bad)
        raise ValidationError(
            f"{name}{_fmt_index(idx)} = {float(arr[idx])!r} must be finite{_unit(unit)}"
        )
    return arr


def positive_vector(
    name: str, value: Any, *, size: int, unit: Sequence[str] | str = ""
) -> FloatArray:
    """A positive finite scalar (broadcast to `size`) or a length-`size` sequence; read-only copy."""
    units = [unit] * size if isinstance(unit, str) else list(unit)
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} = {value!r} is not numeric") from exc
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValidationError(
            f"{name} must be a scalar or have length {size}, got shape {arr.shape}"
        )
    for i, v in enumerate(arr.tolist()):
        if not (math.isfinite(v) and v > 0.0):
            raise ValidationError(f"{name}[{i}] = {v!r} must be finite and > 0{_unit(units[i])}")
    arr.setflags(write=False)
    return arr


def finite_scalar(
    name: str, value: Any, *, unit: str = "", positive: bool = False, nonnegative: bool = False
) -> float:
    """A finite float, optionally > 0 or >= 0."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} = {value!r} is not a number{_unit(unit)}") from exc
    if not math.isfinite(v):
        raise ValidationError(f"{name} = {v!r} must be finite{_unit(unit)}")
    if positive and not v > 0.0:
        raise ValidationError(f"{name} = {v!r} must be > 0{_unit(unit)}")
    if nonnegative and not v >= 0.0:
        raise ValidationError(f"{name} = {v!r} must be >= 0{_unit(unit)}")
    return v


def readonly(arr: FloatArray) -> FloatArray:
    """Return a read-only copy of `arr`."""
    out = np.array(arr, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


def positive_int(name: str, value: Any, *, minimum: int = 1) -> int:
    """`value` as an int ≥ `minimum`: integers and integral finite floats; bools, strings and
    non-integral or non-finite floats are a `ValidationError` ."""
    if isinstance(value, bool | np.bool_):
        raise ValidationError(f"{name} = {value!r} must be an integer >= {minimum}, not a bool")
    if isinstance(value, int | np.integer):
        iv = int(value)
    else:
        if not isinstance(value, float | np.floating):
            raise ValidationError(f"{name} = {value!r} must be an integer >= {minimum}")
        fv = float(value)
        if not (math.isfinite(fv) and fv == math.floor(fv)):
            raise ValidationError(
                f"{name} = {value!r} must be a finite integer >= {minimum} (got a non-integral or "
                "non-finite value)"
            )
        iv = int(fv)
    if iv < minimum:
        raise ValidationError(f"{name} = {value!r} must be an integer >= {minimum}")
    return iv
