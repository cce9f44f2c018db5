"""The limits of a `velscale.sim.Scenario` as plain data, and its limit schedule (issue 8 item 6).

`limits_dict` writes the ``[limits]`` table that `velscale.scaling.limits_from_mapping` (the one reader,
used by `velscale.sim._schema`) reads back; `check_schedule` validates `Scenario.limit_schedule`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from velscale.errors import ValidationError
from velscale.scaling.limits import ScalingLimits
from velscale.sim._config import number

__all__ = ["check_reduced", "check_schedule", "limits_dict"]


def limits_dict(
    limits: ScalingLimits, schedule: tuple[tuple[float, ScalingLimits], ...]
) -> dict[str, Any]:
    """The ``[limits]`` table of `limits` (the keys of `velscale.scaling.limits_from_mapping`; the
    optional ones only where they differ from their defaults) and its ``schedule``."""

    def table(lim: ScalingLimits) -> dict[str, Any]:
        out: dict[str, Any] = {"nu_max": lim.nu_max.tolist(), "a_max": lim.a_max.tolist()}
        if not np.array_equal(lim.nu_min, -lim.nu_max):
            out["nu_min"] = lim.nu_min.tolist()
        if not np.array_equal(lim.a_decel, lim.a_max):
            out["a_decel"] = lim.a_decel.tolist()
        if lim.deadband.any():
            out["deadband"] = lim.deadband.tolist()
        if lim.custom:
            out["axes"], out["units"] = list(lim.axes), list(lim.units)
        if lim.groups:  # [[limits.groups]] (issue 8 item 4)
            out["groups"] = [
                {"axes": list(g.axes), "nu_max": g.nu_max, "a_max": g.a_max} for g in lim.groups
            ]
        return out

    out = table(limits)
    if schedule:
        out["schedule"] = [{"t": t, **table(lim)} for t, lim in schedule]
    return out


def check_reduced(limits: ScalingLimits, where: str) -> None:
    """The closed loop scales the reduced axes [u, p, q, r] (paper eq. 6-8): `limits` must have them
    (``axes`` None or exactly those); norm groups on them are allowed."""
    if limits.axes != ("u", "p", "q", "r"):
        raise ValidationError(
            f"{where}.axes = {list(limits.axes)!r}: a scenario's limits are on the reduced axes "
            "['u', 'p', 'q', 'r'] (axes None or exactly those; norm groups on them are allowed)"
        )


def check_schedule(schedule: Any, t_end: float) -> tuple[tuple[float, ScalingLimits], ...]:
    """`Scenario.limit_schedule` as a tuple of (t_i, ScalingLimits), t_i strictly increasing in
    [0, t_end] (s)."""
    if isinstance(schedule, str | bytes) or not hasattr(schedule, "__iter__"):
        raise ValidationError(
            f"limit_schedule must be a sequence of (t, ScalingLimits), got {type(schedule).__name__}"
        )
    out: list[tuple[float, ScalingLimits]] = []
    for i, entry in enumerate(schedule):
        if not isinstance(entry, tuple | list) or len(entry) != 2:
            raise ValidationError(f"limit_schedule[{i}] = {entry!r} must be a pair (t, limits)")
        t = number(f"limit_schedule[{i}].t", entry[0], unit="s", nonnegative=True)
        if t > t_end:
            raise ValidationError(f"limit_schedule[{i}].t = {t!r} must be <= t_end = {t_end!r} (s)")
        if out and not t > out[-1][0]:
            raise ValidationError(
                f"limit_schedule[{i}].t = {t!r} must be > the previous entry's t = "
                f"{out[-1][0]!r} (s): times strictly increasing"
            )
        if not isinstance(entry[1], ScalingLimits):
            got = type(entry[1]).__name__
            raise ValidationError(f"limit_schedule[{i}].limits must be a ScalingLimits, got {got}")
        check_reduced(entry[1], f"limit_schedule[{i}].limits")
        out.append((t, entry[1]))
    return tuple(out)
