"""The seam between the log and link tools and the scaling block: limits from TOML, named axes.

Everything in `velscale.logs` and `velscale.guard` that depends on what the block can do goes through
this module:

- `load_block_toml` / `block_spec` build a `BlockSpec` from the limits file (the keys of issue 9);
  the limits are read by `velscale.scaling.limits_from_mapping`, the one reader of a limits table
  (``axes``, ``units``, ``nu_max``, ``a_max``, ``nu_min``, ``a_decel``, ``deadband``, ``j_max`` and
  the norm groups ``[[limits.groups]]``, issue 8 items 1 and 4). The block runs on the stream's own
  named axes (1 to 63 of them; `velscale.scaling.ScalingLimits` with ``axes=``), so its messages name
  the axis and its unit, e.g. ``a_max[2] = -1.0 must be finite and > 0 (vz, m/s^2)``;
- `make_block` builds the `velscale.scaling.VelocityScaler` of a spec;
- `restart` restarts a block at an output inside the amplitude set (the box [nu_min, nu_max] of
  eq. 9 and the groups' balls), `feasible` projects a logged value there (the saturation law), and
  `start_braking` / ``block.tick(t)`` advance a block without a fresh command (the guard's
  stale-command braking at the deceleration limits ``a_decel``, issue 8 item 7).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ConfigError, ValidationError
from velscale.scaling import NormGroup, ScalingLimits, VelocityScaler, canonical_method
from velscale.scaling.laws import scale_saturation
from velscale.scaling.limits import MAX_AXES, derived_unit, limits_from_mapping
from velscale.scaling.step import ScalingStep

__all__ = [
    "BlockSpec",
    "block_spec",
    "feasible",
    "load_block_toml",
    "make_block",
    "restart",
    "spec_from_options",
    "start_braking",
]

#: Units guessed from well-known field names (PX4 topics, MAVLink messages, the paper's axes).
_SPEEDS = ("u", "v", "w", "vx", "vy", "vz", "velocity[0]", "velocity[1]", "velocity[2]")
_RATES = ("p", "q", "r", "yaw_rate", "yawspeed", "roll", "pitch", "yaw")
KNOWN_UNITS = {**dict.fromkeys(_SPEEDS, "m/s"), **dict.fromkeys(_RATES, "rad/s")}

#: The per-axis limit vectors of a table.
LIMIT_FIELDS = ("nu_max", "a_max", "nu_min", "a_decel", "deadband", "j_max")
_LIMIT_KEYS = {"axes", "units", "groups", *LIMIT_FIELDS}
_TOP_KEYS = {"method", "timeout", "limits"}


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BlockSpec:
    """What the log and link tools need to build the block: method, limits per named axis, timeout.

    Parameters
    ----------
    axes : tuple of str
        Axis names, one per commanded field (1 to 63).
    units : tuple of str
        Velocity unit of each axis (the rate unit is derived: "m/s" → "m/s^2").
    nu_max, a_max : numpy.ndarray, shape (k,)
        Amplitude (eq. 9) and rate (eq. 10) limits per axis, in `units` and their rate units.
    nu_min : numpy.ndarray, shape (k,), optional
        Lower amplitude limits (issue 8 item 2), <= 0; default -nu_max.
    a_decel : numpy.ndarray, shape (k,), optional
        Rate limits while a magnitude shrinks (issue 8 item 3); default a_max.
    deadband : numpy.ndarray, shape (k,), optional
        Commands with |c| <= deadband are taken as 0 (issue 8 item 5); default 0.
    j_max : numpy.ndarray, shape (k,), optional
        Jerk bounds per axis, `units`/s² (method "I-jerk", issue 11); default none.
    groups : tuple of NormGroup or mapping
        Norm groups on the axes (issue 8 item 4): ‖ν_g‖ <= nu_max and ‖Δν_g‖ <= a_max τ_s, e.g. the
        horizontal speed on (vx, vy); mappings ``{"axes": [...], "nu_max": x, "a_max": y}``.
    method : str
        Canonical method name ("I", "II", "saturation", "none", "I-jerk").
    timeout : float or None
        Seconds without a setpoint after which the guard brakes; None never.

    Raises
    ------
    velscale.errors.ValidationError
        Limits that `velscale.scaling.ScalingLimits` refuses (the message names the axis).
    """

    axes: tuple[str, ...]
    units: tuple[str, ...]
    nu_max: FloatArray
    a_max: FloatArray
    nu_min: FloatArray | None = None
    a_decel: FloatArray | None = None
    deadband: FloatArray | None = None
    j_max: FloatArray | None = None
    groups: tuple[Any, ...] = ()
    method: str = "I"
    timeout: float | None = None
    _limits: ScalingLimits = field(init=False, repr=False)

    def __post_init__(self) -> None:
        given = {k: getattr(self, k) for k in LIMIT_FIELDS if getattr(self, k) is not None}
        # the jerk law runs on the paper's four axes [u, p, q, r] only: a 4-field stream without
        # groups maps onto them in order (same kernel, same numbers); otherwise its own message
        paper = self.method == "I-jerk" and len(self.axes) == 4 and not self.groups
        limits = _block_limits(given, self.axes, self.units, self.groups, "limits", paper=paper)
        object.__setattr__(self, "_limits", limits)
        object.__setattr__(self, "groups", limits.groups)

    @property
    def limits(self) -> ScalingLimits:
        """The block's limits on the named axes (with the groups bound to them)."""
        return self._limits

    @property
    def lower(self) -> FloatArray:
        """nu_min per axis (k,), -nu_max when not given."""
        return self._limits.nu_min

    @property
    def decel(self) -> FloatArray:
        """a_decel per axis (k,), a_max when not given."""
        return self._limits.a_decel

    @property
    def band(self) -> FloatArray:
        """deadband per axis (k,), 0 when not given."""
        return self._limits.deadband

    def limit_table(self) -> dict[str, Any]:
        """The limits per axis as a JSON-ready table (every field given or defaulted; j_max only
        when given, since only the jerk law has one; ``groups`` only when there are any)."""
        lim = self._limits
        table: dict[str, Any] = {
            key: v.tolist() for key in LIMIT_FIELDS if (v := getattr(lim, key)) is not None
        }
        if lim.groups:  # axes by name, radii
            table["groups"] = [
                {"axes": [lim.axes[i] for i in g.index], "nu_max": g.nu_max, "a_max": g.a_max}
                for g in lim.groups
            ]
        return table


def _block_limits(
    given: dict[str, Any],
    axes: tuple[str, ...],
    units: tuple[str, ...],
    groups: Any,
    where: str,
    error: type[ValidationError] = ValidationError,
    *,
    paper: bool = False,
) -> ScalingLimits:
    """The `ScalingLimits` of per-axis vectors `given` (k entries each) on the named `axes`, read by
    `limits_from_mapping` (its messages name the key, index, axis and unit); with `paper`, on the
    paper's axes [u, p, q, r] instead (k = 4)."""
    table: dict[str, Any] = {
        key: np.asarray(value, dtype=np.float64).reshape(-1).tolist()
        for key, value in given.items()
    }
    if not paper:
        table.update(axes=list(axes), units=list(units))
    if groups:
        table["groups"] = list(groups)
    try:
        return limits_from_mapping(table, where=where)
    except ValidationError as exc:
        raise error(str(exc)) from None


def _vector(where: str, value: Any, k: int, axes: tuple[str, ...]) -> FloatArray:
    """A number (broadcast) or a list of `k` numbers (no booleans); values are checked later by
    `limits_from_mapping`."""
    if isinstance(value, bool) or (
        isinstance(value, list) and any(isinstance(v, bool) for v in value)
    ):
        raise ConfigError(f"{where} = {value!r} must be numbers, not booleans")
    if isinstance(value, int | float):
        value = [float(value)] * k
    if not isinstance(value, list) or not all(isinstance(v, int | float) for v in value):
        raise ConfigError(f"{where} = {value!r} must be a number or a list of {k} numbers")
    if len(value) != k:
        raise ConfigError(
            f"{where} has {len(value)} value(s) but there are {k} axes ({', '.join(axes)})"
        )
    return np.asarray(value, dtype=np.float64)


def block_spec(
    data: dict[str, Any],
    *,
    source: str = "limits",
    default_axes: tuple[str, ...] | None = None,
) -> BlockSpec:
    """Validate a parsed limits file (see `load_block_toml`) into a `BlockSpec`.

    Parameters
    ----------
    data : dict
        The parsed TOML: ``method``, ``timeout`` and a ``[limits]`` table with ``axes``, ``units``,
        ``nu_max``, ``a_max`` and optionally ``nu_min``, ``a_decel``, ``deadband``, ``j_max`` (a
        number or one value per axis each) and ``groups`` (``[[limits.groups]]`` tables with
        ``axes``, ``nu_max``, ``a_max``: a norm group, issue 8 item 4).
    source : str
        Name of the file for messages.
    default_axes : tuple of str, optional
        Axis names when ``limits.axes`` is absent (the stream's field names).

    Raises
    ------
    velscale.errors.ConfigError
        An unknown key or a bad value (naming the key, index, axis and unit), a group on an unknown
        or repeated axis, overlapping groups, more than 63 axes.
    """
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ConfigError(
            f"{source}: unknown key(s) {', '.join(unknown)} (known: method, timeout, [limits])"
        )
    try:
        method = canonical_method(data.get("method", "I"))
    except ValidationError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    timeout = data.get("timeout")
    if timeout is not None:
        if isinstance(timeout, bool) or not isinstance(timeout, int | float):
            raise ConfigError(f"{source}: timeout = {timeout!r} must be a number (s)")
        timeout = float(timeout)
        if not (math.isfinite(timeout) and timeout > 0.0):
            raise ConfigError(f"{source}: timeout = {timeout!r} must be finite and > 0 (s)")
    lim = data.get("limits")
    if not isinstance(lim, dict):
        raise ConfigError(f"{source}: missing [limits] table with nu_max and a_max")
    unknown = sorted(set(lim) - _LIMIT_KEYS)
    if unknown:
        raise ConfigError(
            f"{source}: unknown key(s) limits.{', limits.'.join(unknown)} "
            f"(known: {', '.join(sorted(_LIMIT_KEYS))})"
        )
    groups = lim.get("groups", [])
    if not isinstance(groups, list) or not all(isinstance(g, dict) for g in groups):
        raise ConfigError(
            f"{source}: limits.groups = {groups!r} must be [[limits.groups]] tables with axes, "
            "nu_max and a_max"
        )
    axes_raw = lim.get("axes", list(default_axes) if default_axes else None)
    if axes_raw is None:
        raise ConfigError(f"{source}: limits.axes is missing (name the commanded fields)")
    if not isinstance(axes_raw, list) or not all(isinstance(a, str) and a for a in axes_raw):
        raise ConfigError(f"{source}: limits.axes = {axes_raw!r} must be a list of names")
    axes = tuple(axes_raw)
    if len(set(axes)) != len(axes):
        raise ConfigError(f"{source}: limits.axes = {axes_raw!r} repeats a name")
    k = len(axes)
    if not 1 <= k <= MAX_AXES:
        raise ConfigError(f"{source}: limits.axes has {k} names; the block scales 1 to {MAX_AXES}")
    units_raw = lim.get("units", [KNOWN_UNITS.get(a, "units") for a in axes])
    if (
        not isinstance(units_raw, list)
        or len(units_raw) != k
        or not all(isinstance(u, str) for u in units_raw)
    ):
        raise ConfigError(
            f"{source}: limits.units = {units_raw!r} must be {k} strings, one per axis"
        )
    units = tuple(units_raw)
    for key in ("nu_max", "a_max"):
        if key not in lim:
            raise ConfigError(f"{source}: limits.{key} is missing")
    given = {
        key: _ro(_vector(f"{source}: limits.{key}", lim[key], k, axes))
        for key in LIMIT_FIELDS
        if key in lim
    }
    limits = _block_limits(given, axes, units, groups, f"{source}: limits", ConfigError)
    read = {key: _ro(getattr(limits, key)) for key in given}
    return _make_spec(axes, units, method, timeout, read, limits.groups)


def _ro(a: FloatArray) -> FloatArray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def load_block_toml(path: str | Path, *, default_axes: tuple[str, ...] | None = None) -> BlockSpec:
    """Read a limits file (TOML) into a `BlockSpec`; see `block_spec` for the keys.

    Raises
    ------
    velscale.errors.ConfigError
        Unreadable TOML or a bad key (the message names the file and the key).
    """
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 TOML file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from None
    return block_spec(data, source=str(p), default_axes=default_axes)


#: The command-line options of the limit fields, with the rule of each entry and the time
#: derivative of its unit (1: the velocity unit, 2: its rate unit, 3: its jerk unit).
OPTIONS = {
    "nu_max": ("--nu-max", "must be finite and > 0", 1),
    "a_max": ("--a-max", "must be finite and > 0", 2),
    "nu_min": ("--nu-min", "must be finite and <= 0", 1),
    "a_decel": ("--a-decel", "must be finite and > 0", 2),
    "deadband": ("--deadband", "must be finite and >= 0", 1),
    "j_max": ("--j-max", "must be finite and > 0", 3),
}


def spec_from_options(
    axes: tuple[str, ...],
    nu_max: list[float],
    a_max: list[float],
    method: str,
    *,
    nu_min: list[float] | None = None,
    a_decel: list[float] | None = None,
    deadband: list[float] | None = None,
    j_max: list[float] | None = None,
    groups: tuple[NormGroup | dict[str, Any], ...] = (),
) -> BlockSpec:
    """A `BlockSpec` from command-line values (``--nu-max``, ``--a-max``, ``--nu-min``,
    ``--a-decel``, ``--deadband``, ``--j-max``: one value per axis, or one for all; ``--group``:
    norm groups on the axes by name).

    Raises
    ------
    velscale.errors.ValidationError
        A count other than 1 or k, a value that breaks its rule, or limits that do not fit together
        (e.g. a deadband not below nu_max, a group on an unknown axis), naming the option and the
        field.
    """
    k = len(axes)
    units = tuple(KNOWN_UNITS.get(a, "units") for a in axes)
    given: dict[str, FloatArray] = {}
    raw = dict(zip(LIMIT_FIELDS, (nu_max, a_max, nu_min, a_decel, deadband, j_max), strict=True))
    for key, values in raw.items():
        if values is None:
            continue
        option, rule, power = OPTIONS[key]
        if len(values) not in (1, k):
            raise ValidationError(
                f"{option} = {','.join(f'{v:g}' for v in values)!r} must have 1 or {k} value(s), "
                f"got {len(values)} (the stream has the fields {', '.join(axes)})"
            )
        arr = np.full(k, float(values[0])) if len(values) == 1 else np.asarray(values, float)
        for i, v in enumerate(arr.tolist()):
            ok = math.isfinite(v) and (
                v >= 1e-300 if rule.endswith("> 0") else v <= 0.0 if "<=" in rule else v >= 0.0
            )
            if not ok:
                unit = units[i] if power == 1 else derived_unit(units[i], power)
                raise ValidationError(
                    f"{option}: {key}[{i}] = {v!r} {rule} ({unit}) for field {axes[i]}"
                )
        given[key] = _ro(arr)
    try:
        return _make_spec(axes, units, canonical_method(method), None, given, groups)
    except ValidationError as exc:  # a rule between fields, e.g. deadband < nu_max
        msg = str(exc).removeprefix("limits.")
        if msg.startswith("groups"):
            raise ValidationError(f"--group: {msg}") from None
        named = next((o for f, (o, _, _) in OPTIONS.items() if msg.startswith(f + "[")), None)
        raise ValidationError(f"{named}: {msg}" if named else msg) from None


def _make_spec(
    axes: tuple[str, ...],
    units: tuple[str, ...],
    method: str,
    timeout: float | None,
    v: dict[str, FloatArray],
    groups: Any = (),
) -> BlockSpec:
    limits: dict[str, Any] = {key: v.get(key) for key in LIMIT_FIELDS}  # nu_max, a_max: given
    return BlockSpec(
        axes=axes, units=units, groups=tuple(groups), method=method, timeout=timeout, **limits
    )


def make_block(
    spec: BlockSpec,
    *,
    t0: float = 0.0,
    initial: FloatArray | None = None,
    hold: bool = False,
    timeout: float | None = None,
) -> VelocityScaler:
    """The `VelocityScaler` for `spec`, started at `t0` from `initial` (k values or None).

    Parameters
    ----------
    timeout : float, optional
        The block's stale-command timeout, s (`VelocityScaler.tick`); None: no `tick`.

    Raises
    ------
    velscale.errors.ValidationError
        An initial output outside the amplitude set: the box [nu_min, nu_max] (eq. 9, issue 8
        item 2) and the groups' balls (issue 8 item 4).
    """
    block = VelocityScaler(
        spec.limits, spec.method, on_invalid="hold" if hold else "raise", t0=t0, timeout=timeout
    )
    if initial is not None:
        restart(block, t0, np.asarray(initial, dtype=np.float64), label="initial")
    return block


def restart(block: VelocityScaler, t: float, x: FloatArray, *, label: str = "output") -> None:
    """`block.reset(t, x)` for an output `x` (k,) inside the block's amplitude set: the box
    [nu_min, nu_max] (eq. 9) and each group's ball ‖x_g‖ <= nu_max_g (issue 8 item 4).

    Raises
    ------
    velscale.errors.ValidationError
        Non-finite `x`, an entry outside [nu_min, nu_max] or a group outside its ball, naming the
        entry (or the group's axes) and the unit.
    """
    lim = block.limits
    x = np.asarray(x, dtype=np.float64)
    for i, v in enumerate(x.tolist()):
        lo, hi = float(lim.nu_min[i]), float(lim.nu_max[i])
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ValidationError(
                f"{label}[{i}] = {v!r} must lie in the amplitude box [{lo!r}, {hi!r}] "
                f"({lim.axes[i]}, {lim.units[i]}; eq. 9)"
            )
    for g in lim.groups:
        norm = float(np.linalg.norm(x[list(g.index)]))
        if norm > g.nu_max:
            names = ", ".join(lim.axes[i] for i in g.index)
            raise ValidationError(
                f"{label}: the norm of ({names}) = {norm!r} must be <= the group's nu_max = "
                f"{g.nu_max!r} ({lim.units[g.index[0]]}; issue 8 item 4)"
            )
    block.reset(float(t), x)


def feasible(limits: ScalingLimits, c: FloatArray) -> tuple[FloatArray, int]:
    """A logged command `c` (k,) moved into the amplitude set, as the block reads it: clipped into
    the box [nu_min, nu_max] (eq. 9), 0 inside the deadband, each group scaled onto its ball (the
    saturation law of `velscale.scaling.scale_saturation`); and the mask of the axes it changed."""
    step = scale_saturation(np.asarray(c, dtype=np.float64), None, limits)
    return np.asarray(step.nu_s, dtype=np.float64), int(step.amp_mask)


def _without_deadband(lim: ScalingLimits) -> ScalingLimits:
    kept = {k: getattr(lim, k) for k in ("nu_min", "a_decel", "j_max", "groups", "axes", "units")}
    return ScalingLimits(lim.nu_max, lim.a_max, **kept)


def start_braking(block: VelocityScaler, t: float, period: float, timeout: float) -> ScalingStep:
    """The first braking sample at `t` of a block made with ``timeout`` whose output was held.

    Over a silence the autopilot holds the last output, not the last command (the block may have
    been rate-limited toward it). So the block restarts at its held output (`restart`), with its
    clock set so that ``block.tick(t - period)`` falls before the timeout (the target is the held
    output, read without the deadband: the output stays) and ``block.tick(t)`` after it (target 0,
    braking at the deceleration limits a_decel over one period, issue 8 item 7; the groups' rate
    balls bound the change too). Later samples are ``block.tick(t)``.

    Returns
    -------
    ScalingStep
        The record of ``block.tick(t)`` (``timed_out`` set).
    """
    held = block.nubar_s
    h = max(timeout - 0.5 * period, 0.5 * timeout)  # h < timeout <= h + period, with margins
    restart(block, float(t) - period - h, held)
    lim = block.limits
    if lim.deadband.any():  # the held output is the hold sample's target: not a command to zero
        block.set_limits(_without_deadband(lim))
        try:
            block.tick(float(t) - period)
        finally:
            block.set_limits(lim)
    else:
        block.tick(float(t) - period)
    return block.tick(float(t))
