"""Norm groups (issue 8 item 4; not in the paper): Euclidean balls on sets of axes of a limits record.

`NormGroup` is the validated group as a user gives it; `bind_groups` resolves the axes of a sequence
of groups (`NormGroup` or TOML/JSON tables) against the axes of a `velscale.scaling.ScalingLimits`
and checks that they are disjoint, with messages prefixed ``groups[k].``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from velscale.errors import ValidationError
from velscale.scaling._checks import TINY, real_array
from velscale.scaling._names import derived_unit, sequence

__all__ = ["NormGroup", "bind_groups", "check_keys"]


def check_keys(
    where: str, table: Any, keys: tuple[str, ...], required: tuple[str, ...], needs: str
) -> None:
    """Refuse a key of `table` not in `keys` or a missing `required` one; `needs` says what the
    table needs (``{where}.a_max is missing (the table needs nu_max and a_max)``)."""
    unknown = [k for k in table if k not in keys]
    if unknown:
        raise ValidationError(f"{where}.{unknown[0]}: unknown key (allowed: {', '.join(keys)})")
    for key in required:
        if key not in table:
            raise ValidationError(f"{where}.{key} is missing ({needs})")


@dataclass(frozen=True, slots=True, init=False)
class NormGroup:
    """A Euclidean-norm limit on a set of axes (issue 8 item 4): ‖ν_g‖ ≤ nu_max, ‖Δν_g‖ ≤ a_max τ_s.

    The amplitude ball keeps a diagonal command from running √n over a per-axis limit (e.g. PX4's
    horizontal speed, a ball on the angular rates); the rate ball bounds the norm of the change per
    sample, ‖ν_g(t) − ν_g(t − τ_s)‖ ≤ a_max τ_s (the ball form of eq. 12-13). Not in the paper.

    Parameters
    ----------
    axes : sequence of str or int
        The axes of the group, by name (as in `ScalingLimits.axes`) or index; at least 2, distinct.
    nu_max : float
        Radius of the amplitude ball, > 0 (the units of the axes).
    a_max : float
        Radius of the rate ball per second, > 0 (their rate units).

    Attributes
    ----------
    index : tuple of int
        The axes' indices, resolved by the `ScalingLimits` the group is bound to (empty before).

    Raises
    ------
    velscale.errors.ValidationError
        Fewer than 2 axes, a repeated axis, an axis that is neither a str nor an int, or a radius
        that is not finite and > 0; `ScalingLimits` prefixes ``groups[k].`` and checks the names.
    """

    axes: tuple[str | int, ...]
    nu_max: float
    a_max: float
    index: tuple[int, ...]

    def __init__(self, axes: Any, nu_max: Any, a_max: Any, *, index: tuple[int, ...] = ()) -> None:
        names = sequence("axes", axes, "a sequence of axis names or indices (>= 2 axes)")
        for i, a in enumerate(names):
            ok = isinstance(a, str) or (
                isinstance(a, int | np.integer) and not isinstance(a, bool | np.bool_)
            )
            if not ok:
                raise ValidationError(
                    f"axes[{i}] = {a!r} must be an axis name (str) or index (int)"
                )
        names = tuple(a if isinstance(a, str) else int(a) for a in names)
        if len(names) < 2:
            raise ValidationError(
                f"axes = {list(names)!r} must name >= 2 axes (a single axis is its box limit)"
            )
        for i, a in enumerate(names):
            if a in names[:i]:
                raise ValidationError(f"axes[{i}] = {a!r} is repeated (axes = {list(names)!r})")
        for key, value in (("nu_max", nu_max), ("a_max", a_max)):
            v = real_array(key, value, "")
            if v.ndim != 0:
                raise ValidationError(f"{key} = {value!r} must be a scalar, got shape {v.shape}")
            f = float(v)
            if not (math.isfinite(f) and f > 0.0):
                raise ValidationError(f"{key} = {f!r} must be finite and > 0")
            if f < TINY:
                raise ValidationError(f"{key} = {f!r} must be >= {TINY!r}, a normal float")
            object.__setattr__(self, key, f)
        object.__setattr__(self, "axes", names)
        object.__setattr__(self, "index", tuple(int(i) for i in index))

    def __repr__(self) -> str:
        return f"NormGroup(axes={self.axes!r}, nu_max={self.nu_max!r}, a_max={self.a_max!r})"


def _bind(k: int, value: Any, axes: tuple[str, ...], units: tuple[str, ...]) -> NormGroup:
    """`value` (a `NormGroup` or a mapping with axes, nu_max, a_max) bound to `axes`: its index
    resolved; messages prefixed ``groups[k].`` and naming the axes and units."""
    where = f"groups[{k}]"
    if isinstance(value, NormGroup):  # its axes are str or int (checked when it was made)
        g = value
    elif hasattr(value, "keys"):
        keys = ("axes", "nu_max", "a_max")
        check_keys(where, value, keys, keys, "a group needs axes, nu_max, a_max")
        try:
            g = NormGroup(value["axes"], value["nu_max"], value["a_max"])
        except ValidationError as exc:
            raise ValidationError(
                f"{where}.{exc}{_radius_units(exc, value, axes, units)}"
            ) from None
    else:
        raise ValidationError(
            f"{where} = {value!r} must be a NormGroup or a table with axes, nu_max, a_max"
        )
    index = []
    for i, a in enumerate(g.axes):
        if isinstance(a, str):
            if a not in axes:
                raise ValidationError(
                    f"{where}.axes[{i}] = {a!r} is not an axis of the limits "
                    f"(axes: {', '.join(axes)})"
                )
            j = axes.index(a)
        else:
            if not 0 <= a < len(axes):
                raise ValidationError(
                    f"{where}.axes[{i}] = {a!r} is not an axis index (0 <= index < {len(axes)}; "
                    f"axes: {', '.join(axes)})"
                )
            j = a
        if j in index:
            raise ValidationError(f"{where}.axes[{i}] = {a!r} repeats axis {axes[j]!r} (index {j})")
        index.append(j)
    return NormGroup(tuple(axes[j] for j in index), g.nu_max, g.a_max, index=tuple(index))


def _radius_units(exc: Exception, value: Any, axes: tuple[str, ...], units: tuple[str, ...]) -> str:
    """`` (vx, vy; m/s)``: the axes and units a bad group radius is in (a message's suffix)."""
    text = str(exc)
    power = 1 if text.startswith("nu_max") else 2 if text.startswith("a_max") else 0
    if not power:
        return ""
    idx = []
    for a in value["axes"]:
        if isinstance(a, str) and a in axes:
            idx.append(axes.index(a))
        elif isinstance(a, int) and not isinstance(a, bool) and 0 <= a < len(axes):
            idx.append(a)
    us = ", ".join(
        dict.fromkeys(derived_unit(units[j], power) if power > 1 else units[j] for j in idx)
    )
    names = ", ".join(axes[j] for j in idx)
    return f" ({names}; {us})" if us else f" ({names})" if names else ""


def bind_groups(
    groups: Any, names: tuple[str, ...], units: tuple[str, ...]
) -> tuple[NormGroup, ...]:
    """The groups bound to `names`, checked disjoint; their radii's messages name the units."""
    if groups is None:
        return ()
    if isinstance(groups, NormGroup) or hasattr(groups, "keys"):
        groups = (groups,)
    out: list[NormGroup] = []
    owner: dict[int, int] = {}
    for k, value in enumerate(sequence("groups", groups, "a sequence of NormGroup or tables")):
        g = _bind(k, value, names, units)
        for i, j in enumerate(g.index):
            if j in owner:
                raise ValidationError(
                    f"groups[{k}].axes[{i}] = {names[j]!r} is already in groups[{owner[j]}] "
                    "(groups must be disjoint)"
                )
            owner[j] = k
        out.append(g)
    return tuple(out)
