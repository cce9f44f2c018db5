"""The names and units of the axes a `velscale.scaling.ScalingLimits` limits.

The paper's reduced axes ν̄ = [u, p, q, r] (eq. 6-8) with their units, the rule that derives a rate or
jerk unit from a velocity unit, and the check of a custom axis set (issue 8 item 1: ``axes=``,
``units=``).
"""

from __future__ import annotations

from typing import Any

from velscale.errors import ValidationError

__all__ = [
    "AXES",
    "JERK_UNITS",
    "MAX_AXES",
    "RATE_UNITS",
    "VELOCITY_UNITS",
    "axes_units",
    "derived_unit",
    "sequence",
]

#: Names of the reduced axes ν̄ = [u, p, q, r] (paper eq. 6-8), in kernel order.
AXES = ("u", "p", "q", "r")
#: Units of ν̄ and of its rate, per reduced axis.
VELOCITY_UNITS = ("m/s", "rad/s", "rad/s", "rad/s")
RATE_UNITS = ("m/s^2", "rad/s^2", "rad/s^2", "rad/s^2")
JERK_UNITS = ("m/s^3", "rad/s^3", "rad/s^3", "rad/s^3")

#: Velocity units of the paper's axis names (a custom axis set without `units` uses them for these
#: names, "" (unnamed) for any other name).
_KNOWN_UNITS = {"u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s"}
#: The most axes a command may have (the masks are 64-bit integers, bit i = axis i).
MAX_AXES = 63


def derived_unit(unit: str, power: int) -> str:
    """The unit of the `power`-th time derivative's limit: "m/s" → "m/s^2" (power 2), "rad/s^3"
    (power 3); a unit not ending in "/s" gets "/s" (power 2) or "/s^2" (power 3) appended; "" stays."""
    if not unit:
        return ""
    if unit.endswith("/s"):
        return f"{unit}^{power}"
    return f"{unit}/s" if power == 2 else f"{unit}/s^{power - 1}"


def sequence(name: str, value: Any, what: str) -> tuple[Any, ...]:
    """`value` as a tuple; a str, bytes or non-iterable is an error saying it must be `what`."""
    if isinstance(value, str | bytes) or not hasattr(value, "__iter__"):
        raise ValidationError(f"{name} = {value!r} must be {what}")
    return tuple(value)


def axes_units(axes: Any, units: Any) -> tuple[tuple[str, ...], tuple[str, ...], bool]:
    """(names, velocity units, custom): the paper's [u, p, q, r] for ``axes=None``.

    Raises
    ------
    velscale.errors.ValidationError
        `units` without `axes` (unless the paper's units), not 1 to `MAX_AXES` names, an empty or
        repeated name, or not one str unit per axis.
    """
    if axes is None:
        if units is not None and tuple(units) != VELOCITY_UNITS:
            raise ValidationError(
                f"units = {units!r} needs axes (the paper's axes u, p, q, r have the units "
                f"{list(VELOCITY_UNITS)!r})"
            )
        return AXES, VELOCITY_UNITS, False
    names = sequence("axes", axes, "a sequence of axis names (str)")
    if not 1 <= len(names) <= MAX_AXES:
        raise ValidationError(f"axes has {len(names)} names; it must have 1 to {MAX_AXES}")
    for i, a in enumerate(names):
        if not isinstance(a, str) or not a.strip():
            raise ValidationError(f"axes[{i}] = {a!r} must be a non-empty str (the axis name)")
        if a in names[:i]:
            raise ValidationError(f"axes[{i}] = {a!r} is repeated (axis names must be distinct)")
    if units is None:
        return names, tuple(_KNOWN_UNITS.get(a, "") for a in names), True
    vel = sequence("units", units, "a sequence of str, one per axis")
    if len(vel) != len(names):
        raise ValidationError(
            f"units has {len(vel)} entries but axes has {len(names)} "
            f"({', '.join(names)}): one unit per axis"
        )
    for i, u in enumerate(vel):
        if not isinstance(u, str):
            raise ValidationError(f"units[{i}] = {u!r} must be a str ({names[i]})")
    return names, vel, True
