"""The one map between the reduced axes ν̄ = [u, p, q, r] and the 6-vector ν = [u, v, w, p, q, r].

The vehicle is not commanded in sway and heave (paper eq. 6-8): a 6-vector input is reduced to its
[u, p, q, r] entries (v and w are checked for finiteness, never scaled), and an output is expanded back
with v = w = 0. Messages about an entry name its index in the array the caller passed. The map itself,
`REDUCED_INDEX`, is the compiled constant of `velscale.scaling._kernel_base` (which the compiled
cascade reads too); this module re-exports it and `to_reduced` applies it to arrays.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.scaling._kernel_base import REDUCED_INDEX
from velscale.scaling.limits import AXES, VELOCITY_UNITS, real_array

if TYPE_CHECKING:
    from velscale.scaling.limits import ScalingLimits

_REDUCED = np.array(REDUCED_INDEX)  # for NumPy's indexing (a tuple would index several dimensions)
_REDUCED.setflags(write=False)
SIX_AXES = ("u", "v", "w", "p", "q", "r")
SIX_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
_SHAPES = "(..., 4) [u, p, q, r] or (..., 6) [u, v, w, p, q, r]"


def reduced(
    name: str, value: Any, *, vw: str = "check", limits: ScalingLimits | None = None
) -> tuple[FloatArray, bool]:
    """(..., 4) float64 array from a (..., 4) or (..., 6) input, and whether it was a 6-vector.

    With ``vw="check"`` a non-finite v or w is a ValidationError; with ``vw="poison"`` (the stateful
    block, which may hold such a sample) the row's u becomes NaN so that the kernel rejects the row
    like a bad u, and `entry_message` then names the v or w. With `limits` of named axes
    (``ScalingLimits(axes=...)``) the input must be (..., n), n = limits.n, and is returned as is
    (no 6-vector convention).
    """
    if limits is not None and limits.custom:
        arr = real_array(name, value, ", ".join(dict.fromkeys(u for u in limits.units if u)))
        n = limits.n
        if arr.ndim == 0 or arr.shape[-1] != n:
            got = f"a scalar {value!r}" if arr.ndim == 0 else str(arr.shape)
            raise ValidationError(
                f"{name} must have shape (..., {n}) [{', '.join(limits.axes)}] (the limits' axes), "
                f"got {got}"
            )
        return arr, False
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


def to_reduced(nu: Any) -> FloatArray:
    """ν̄ = [u, p, q, r] (..., 4), a new array, of ν = [u, v, w, p, q, r] (..., 6) (paper eq. 6-8);
    no check (for arrays the caller built, e.g. a controller's ν_c or the observer's ν̂)."""
    return np.asarray(nu)[..., _REDUCED]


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


def axis_label(axis: int, limits: ScalingLimits | None) -> str:
    """``axis, unit`` of reduced `axis` (the paper's names without `limits`); ``axis`` when the unit
    is unnamed."""
    names = AXES if limits is None else limits.axes
    units = VELOCITY_UNITS if limits is None else limits.units
    return f"{names[axis]}, {units[axis]}" if units[axis] else names[axis]


def entry_message(
    name: str, arr: Any, batch_idx: Any, axis: int, six: bool, limits: ScalingLimits | None = None
) -> str:
    """``name[idx] = value must be finite (axis, unit)`` for reduced `axis` of row `batch_idx`.

    `arr` is the array as passed ((..., 4), (..., 6) or (..., n) for `limits` of named axes); for a
    6-vector, `axis` = 4 means "the first non-finite entry of the row" (a v or w that poisoned it).
    """
    a = np.asarray(arr, dtype=np.float64)
    row = tuple(int(i) for i in batch_idx)
    if limits is not None and limits.custom:
        v = float(a[(*row, axis)])
        where = label(name, (*row, axis))
        return f"{where} = {v!r} must be finite ({axis_label(axis, limits)})"
    names: tuple[str, ...] = SIX_AXES if six else AXES
    units: tuple[str, ...] = SIX_UNITS if six else VELOCITY_UNITS
    comp = axis
    if six:
        comp = REDUCED_INDEX[axis] if axis < 4 else int(np.argmax(~np.isfinite(a[row])))
    v = float(a[(*row, comp)])
    return f"{label(name, (*row, comp))} = {v!r} must be finite ({names[comp]}, {units[comp]})"


def box_message(
    name: str,
    batch_idx: Any,
    axis: int,
    six: bool,
    v: float,
    m: float,
    lo: float | None = None,
    limits: ScalingLimits | None = None,
) -> str:
    """``name[idx] = v must lie in the amplitude box [lo, m] (axis, unit; eq. 9)``; lo = −m unless given
    (the asymmetric box of ``nu_min``)."""
    comp = REDUCED_INDEX[axis] if six else axis
    where = label(name, (*(int(i) for i in batch_idx), comp))
    low = f"-{m!r}" if lo is None or lo == -m else repr(lo)
    lim = limits if limits is not None and limits.custom else None
    return (
        f"{where} = {v!r} must lie in the amplitude box [{low}, {m!r}] "
        f"({axis_label(axis, lim)}; eq. 9)"
    )


def ball_message(
    name: str, batch_idx: Any, axis: int, six: bool, row: Any, limits: ScalingLimits
) -> str:
    """``name[idx][j, k] has norm x > nu_max = m of groups[g] (axes; units)`` for the group whose
    first axis is `axis`; `row` is the reduced row (n entries)."""
    k = next(i for i, g in enumerate(limits.groups) if g.index[0] == axis)
    g = limits.groups[k]
    x = np.asarray(row, dtype=np.float64)
    norm = float(np.sqrt(np.sum(x[list(g.index)] ** 2)))
    comps = [REDUCED_INDEX[j] if six else j for j in g.index]
    where = label(name, tuple(int(i) for i in batch_idx))
    units = ", ".join(dict.fromkeys(limits.units[j] for j in g.index if limits.units[j]))
    return (
        f"{where}[{', '.join(map(str, comps))}] has norm {norm!r} > groups[{k}].nu_max = "
        f"{g.nu_max!r}: it must lie in the group's amplitude ball ({', '.join(map(str, g.axes))}"
        f"{'; ' + units if units else ''})"
    )
