"""The one map between the reduced axes ν̄ = [u, p, q, r] and the 6-vector ν = [u, v, w, p, q, r].

The vehicle is not commanded in sway and heave (paper eq. 6-8): a 6-vector input is reduced to its
[u, p, q, r] entries (v and w are checked for finiteness, never scaled), and an output is expanded back
with v = w = 0. Messages about an entry name its index in the array the caller passed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.scaling.limits import AXES, VELOCITY_UNITS, real_array

#: Positions of [u, p, q, r] inside [u, v, w, p, q, r] (paper eq. 6-8).
REDUCED_INDEX = (0, 3, 4, 5)
_REDUCED = np.array(REDUCED_INDEX)
SIX_AXES = ("u", "v", "w", "p", "q", "r")
SIX_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
_SHAPES = "(..., 4) [u, p, q, r] or (..., 6) [u, v, w, p, q, r]"


def reduced(name: str, value: Any, *, vw: str = "check") -> tuple[FloatArray, bool]:
    """(..., 4) float64 array from a (..., 4) or (..., 6) input, and whether it was a 6-vector.

    With ``vw="check"`` a non-finite v or w is a ValidationError; with ``vw="poison"`` (the stateful
    block, which may hold such a sample) the row's u becomes NaN so that the kernel rejects the row
    like a bad u, and `entry_message` then names the v or w.
    """
    arr = real_array(name, value)
    if arr.ndim == 0:
        raise ValidationError(f"{name} must have shape {_SHAPES}, got a scalar {value!r}")
    n = arr.shape[-1]
    if n == 4:
        return arr, False
    if n != 6:
        raise ValidationError(f"{name} must have shape {_SHAPES}, got {arr.shape}")
    if vw == "check":
        bad = ~np.isfinite(arr)
        if bad.any():
            first = np.argwhere(bad)[0]
            raise ValidationError(entry_message(name, arr, first[:-1], 4, True))
        return arr[..., _REDUCED], True
    c = arr[..., _REDUCED]
    c[~np.isfinite(arr[..., 1:3]).all(axis=-1), 0] = np.nan
    return c, True


def expand(nu4: FloatArray, six: bool) -> FloatArray:
    """[u, p, q, r] (..., 4) → [u, 0, 0, p, q, r] (..., 6) when `six` (paper eq. 8), else `nu4`."""
    if not six:
        return nu4
    out = np.zeros((*nu4.shape[:-1], 6))
    out[..., _REDUCED] = nu4
    return out


def label(name: str, idx: Any) -> str:
    """``name[i, j, ...]`` (or `name` for an empty index)."""
    return f"{name}[{', '.join(str(int(i)) for i in idx)}]" if len(idx) else name


def entry_message(name: str, arr: Any, batch_idx: Any, axis: int, six: bool) -> str:
    """``name[idx] = value must be finite (axis, unit)`` for reduced `axis` of row `batch_idx`.

    `arr` is the array as passed ((..., 4) or (..., 6)); for a 6-vector, `axis` = 4 means "the first
    non-finite entry of the row" (a v or w that poisoned it).
    """
    a = np.asarray(arr, dtype=np.float64)
    row = tuple(int(i) for i in batch_idx)
    names: tuple[str, ...] = SIX_AXES if six else AXES
    units: tuple[str, ...] = SIX_UNITS if six else VELOCITY_UNITS
    comp = axis
    if six:
        comp = REDUCED_INDEX[axis] if axis < 4 else int(np.argmax(~np.isfinite(a[row])))
    v = float(a[(*row, comp)])
    return f"{label(name, (*row, comp))} = {v!r} must be finite ({names[comp]}, {units[comp]})"


def box_message(
    name: str, batch_idx: Any, axis: int, six: bool, v: float, m: float, lo: float | None = None
) -> str:
    """``name[idx] = v must lie in the amplitude box [lo, m] (axis, unit; eq. 9)``; lo = −m unless given
    (the asymmetric box of ``nu_min``)."""
    comp = REDUCED_INDEX[axis] if six else axis
    where = label(name, (*(int(i) for i in batch_idx), comp))
    low = f"-{m!r}" if lo is None or lo == -m else repr(lo)
    return (
        f"{where} = {v!r} must lie in the amplitude box [{low}, {m!r}] "
        f"({AXES[axis]}, {VELOCITY_UNITS[axis]}; eq. 9)"
    )
