"""The seam between the log and link tools and the scaling block: limits from TOML, named axes.

Everything in `velscale.logs` and `velscale.guard` that depends on what the block can do goes through
this module:

- `load_block_toml` / `block_spec` build a `BlockSpec` from the limits file (the keys of issue 9);
  the limit values are read by `velscale.scaling.limits_from_mapping`, the one reader of a limits
  table (``nu_max``, ``a_max``, ``nu_min``, ``a_decel``, ``deadband``). This module only maps the
  stream's named axes onto the block's and checks the counts; norm ``groups`` and more than 4 axes
  are refused by name (the block does not have them yet);
- `make_block` builds the 4-axis `velscale.scaling.VelocityScaler`; a stream with fewer axes is
  padded with zero commands (a zero command never constrains s_v (eq. 14) nor the step (eq. 16-19),
  and a padded axis has the symmetric box [-1, 1], so the padding is exact);
- `restart` restarts a block at an output inside the (possibly asymmetric) box, and `start_braking`
  / ``block.tick(t)`` advance it without a fresh command (the guard's stale-command braking at the
  deceleration limits ``a_decel``, issue 8 item 7).

The axis names and units live here, not in the block: the block calls its axes u, p, q, r.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ConfigError, ValidationError
from velscale.scaling import ScalingLimits, VelocityScaler, canonical_method
from velscale.scaling.limits import limits_from_mapping
from velscale.scaling.step import ScalingStep

__all__ = [
    "BLOCK_AXES",
    "BlockSpec",
    "block_spec",
    "load_block_toml",
    "make_block",
    "restart",
    "spec_from_options",
    "start_braking",
]

#: Axes the block scales (kernel order); a stream maps its fields onto the first k of them.
BLOCK_AXES = 4

#: Units guessed from well-known field names (PX4 topics, MAVLink messages, the paper's axes).
KNOWN_UNITS = {
    "u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s",
    "vx": "m/s", "vy": "m/s", "vz": "m/s", "yaw_rate": "rad/s", "yawspeed": "rad/s",
    "velocity[0]": "m/s", "velocity[1]": "m/s", "velocity[2]": "m/s",
    "roll": "rad/s", "pitch": "rad/s", "yaw": "rad/s",
}  # fmt: skip

#: The limit vectors of a table, with the value a padded axis gets (its command is always 0).
LIMIT_FIELDS = dict(nu_max=1.0, a_max=1.0, nu_min=-1.0, a_decel=1.0, deadband=0.0, j_max=1.0)
_LIMIT_KEYS = {"axes", "units", "groups", *LIMIT_FIELDS}
_TOP_KEYS = {"method", "timeout", "limits"}
_ENTRY = re.compile(r"\b(nu_max|nu_min|a_max|a_decel|deadband|j_max)\[(\d+)\]")
_UNIT = re.compile(r"\((m/s|rad/s)(\^2)?\)")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BlockSpec:
    """What the log and link tools need to build the block: method, limits per named axis, timeout.

    Parameters
    ----------
    axes : tuple of str
        Axis names, one per commanded field (at most 4).
    units : tuple of str
        Unit of each axis (velocity units; the rate unit is that per second).
    nu_max, a_max : numpy.ndarray, shape (k,)
        Amplitude (eq. 9) and rate (eq. 10) limits per axis, in `units` and `units`/s.
    nu_min : numpy.ndarray, shape (k,), optional
        Lower amplitude limits (issue 8 item 2), <= 0; default -nu_max.
    a_decel : numpy.ndarray, shape (k,), optional
        Rate limits while a magnitude shrinks (issue 8 item 3); default a_max.
    deadband : numpy.ndarray, shape (k,), optional
        Commands with |c| <= deadband are taken as 0 (issue 8 item 5); default 0.
    j_max : numpy.ndarray, shape (k,), optional
        Jerk bounds per axis, `units`/s² (method "I-jerk", issue 11); default none.
    method : str
        Canonical method name ("I", "II", "saturation", "none").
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
    method: str = "I"
    timeout: float | None = None
    _limits: ScalingLimits = field(init=False, repr=False)

    def __post_init__(self) -> None:
        given = {k: getattr(self, k) for k in LIMIT_FIELDS if getattr(self, k) is not None}
        object.__setattr__(self, "_limits", _block_limits(given, self.axes, self.units, "limits"))

    @property
    def limits(self) -> ScalingLimits:
        """The block's 4-axis limits; padded axes get the box [-1, 1] and rates 1 (command 0)."""
        return self._limits

    @property
    def lower(self) -> FloatArray:
        """nu_min per axis (k,), -nu_max when not given."""
        return self._limits.nu_min[: len(self.axes)]

    @property
    def decel(self) -> FloatArray:
        """a_decel per axis (k,), a_max when not given."""
        return self._limits.a_decel[: len(self.axes)]

    @property
    def band(self) -> FloatArray:
        """deadband per axis (k,), 0 when not given."""
        return self._limits.deadband[: len(self.axes)]

    def pad(self, command: FloatArray) -> FloatArray:
        """A (..., k) command as the block's (..., 4), zero on the padded axes (C-contiguous)."""
        k = len(self.axes)
        if k == BLOCK_AXES:
            return np.ascontiguousarray(command, dtype=np.float64)
        out = np.zeros((*command.shape[:-1], BLOCK_AXES))
        out[..., :k] = command
        return out

    def limit_table(self) -> dict[str, list[float]]:
        """The limits per axis as a JSON-ready table (every field given or defaulted; j_max only
        when given, since only the jerk law has one)."""
        k = len(self.axes)
        lim = self._limits
        return {key: v[:k].tolist() for key in LIMIT_FIELDS if (v := getattr(lim, key)) is not None}


def _block_limits(
    given: dict[str, Any],
    axes: tuple[str, ...],
    units: tuple[str, ...],
    where: str,
    error: type[ValidationError] = ValidationError,
) -> ScalingLimits:
    """The 4-axis `ScalingLimits` of per-axis vectors `given` (k entries each), read by
    `limits_from_mapping`; padded axes get `LIMIT_FIELDS`' values. A message names the axis."""
    k = len(axes)
    table = {}
    for key, value in given.items():
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
        table[key] = [*arr.tolist(), *([LIMIT_FIELDS[key]] * (BLOCK_AXES - k))]
    try:
        return limits_from_mapping(table, where=where)
    except ValidationError as exc:
        raise error(_name_axis(str(exc), axes, units)) from None


def _name_axis(message: str, axes: tuple[str, ...], units: tuple[str, ...]) -> str:
    """`message` with the axis of its first ``key[i]`` named: the reader numbers the block's axes
    u, p, q, r and quotes their SI units; the stream's name and unit replace them."""
    m = _ENTRY.search(message)
    if m is None or int(m.group(2)) >= len(axes):
        return message
    i = int(m.group(2))
    u = _UNIT.search(message, m.end())
    if u is None:
        return f"{message} [axis {axes[i]}]"
    unit = units[i] + ("/s" if u.group(2) else "")
    return f"{message[: u.start()]}({axes[i]}, {unit}){message[u.end() :]}"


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
        ``nu_max``, ``a_max`` and optionally ``nu_min``, ``a_decel``, ``deadband`` (a number or
        one value per axis each).
    source : str
        Name of the file for messages.
    default_axes : tuple of str, optional
        Axis names when ``limits.axes`` is absent (the stream's field names).

    Raises
    ------
    velscale.errors.ConfigError
        An unknown key, a bad value (naming the key, index and axis), norm groups or more than 4
        axes (not supported yet).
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
    if lim.get("groups"):
        raise ConfigError(
            f"{source}: limits.groups: norm groups are not supported yet (a horizontal-speed "
            "limit needs issue 8's norm groups); remove the [[limits.groups]] tables"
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
    if not 1 <= k <= BLOCK_AXES:
        raise ConfigError(
            f"{source}: limits.axes has {k} names; today's block scales 1 to {BLOCK_AXES} axes "
            "(more than 4 axes are not supported yet: that needs the any-axes block of issue 8)"
        )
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
    limits = _block_limits(given, axes, units, f"{source}: limits", ConfigError)
    read = {key: _ro(getattr(limits, key)[:k]) for key in given}
    return _make_spec(axes, units, method, timeout, read)


def _signed(where: str, value: Any, k: int) -> FloatArray:
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = [float(value)] * k
    if (
        not isinstance(value, list)
        or len(value) != k
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        raise ConfigError(f"{where} = {value!r} must be a number or a list of {k} numbers")
    return np.asarray(value, dtype=np.float64)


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


#: The command-line options of the limit fields, with the rule of each entry and its unit suffix.
OPTIONS = {
    "nu_max": ("--nu-max", "must be finite and > 0", ""),
    "a_max": ("--a-max", "must be finite and > 0", "/s"),
    "nu_min": ("--nu-min", "must be finite and <= 0", ""),
    "a_decel": ("--a-decel", "must be finite and > 0", "/s"),
    "deadband": ("--deadband", "must be finite and >= 0", ""),
    "j_max": ("--j-max", "must be finite and > 0", "/s^2"),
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
) -> BlockSpec:
    """A `BlockSpec` from command-line values (``--nu-max``, ``--a-max``, ``--nu-min``,
    ``--a-decel``, ``--deadband``: one value per axis, or one for all).

    Raises
    ------
    velscale.errors.ValidationError
        A count other than 1 or k, a value that breaks its rule, or limits that do not fit together
        (e.g. a deadband not below nu_max), naming the option and the field.
    """
    k = len(axes)
    units = tuple(KNOWN_UNITS.get(a, "units") for a in axes)
    given: dict[str, FloatArray] = {}
    raw = {"nu_max": nu_max, "a_max": a_max, "nu_min": nu_min, "a_decel": a_decel,
           "deadband": deadband, "j_max": j_max}  # fmt: skip
    for key, values in raw.items():
        if values is None:
            continue
        option, rule, per = OPTIONS[key]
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
                raise ValidationError(
                    f"{option}: {key}[{i}] = {v!r} {rule} ({units[i]}{per}) for field {axes[i]}"
                )
        given[key] = _ro(arr)
    try:
        return _make_spec(axes, units, canonical_method(method), None, given)
    except ValidationError as exc:  # a rule between fields, e.g. deadband < nu_max
        msg = str(exc).removeprefix("limits.")
        named = next((o for f, (o, _, _) in OPTIONS.items() if msg.startswith(f + "[")), None)
        raise ValidationError(f"{named}: {msg}" if named else msg) from None


def _make_spec(
    axes: tuple[str, ...],
    units: tuple[str, ...],
    method: str,
    timeout: float | None,
    v: dict[str, FloatArray],
) -> BlockSpec:
    return BlockSpec(axes=axes, units=units, nu_max=v["nu_max"], a_max=v["a_max"],
                     nu_min=v.get("nu_min"), a_decel=v.get("a_decel"), deadband=v.get("deadband"),
                     j_max=v.get("j_max"), method=method, timeout=timeout)  # fmt: skip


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
        An initial output outside the amplitude box [nu_min, nu_max] (eq. 9, issue 8 item 2).
    """
    block = VelocityScaler(
        spec.limits, spec.method, on_invalid="hold" if hold else "raise", t0=t0, timeout=timeout
    )
    if initial is not None:
        restart(block, t0, spec.pad(np.asarray(initial, dtype=np.float64)), label="initial")
    return block


def restart(block: VelocityScaler, t: float, x: FloatArray, *, label: str = "output") -> None:
    """`block.reset(t, x)` for an output `x` (4,) inside the block's box [nu_min, nu_max] (eq. 9).

    `VelocityScaler.reset` checks |x_i| <= nu_max_i, the paper's symmetric box; an asymmetric box
    (nu_min != -nu_max) is checked here, and the reset then goes through the symmetric hull of the
    box (`set_limits` keeps the memory, so the block continues from `x` under its own limits).

    Raises
    ------
    velscale.errors.ValidationError
        Non-finite `x` or an entry outside [nu_min, nu_max], naming the entry.
    """
    lim = block.limits
    x = np.asarray(x, dtype=np.float64)
    for i, v in enumerate(x.tolist()):
        lo, hi = float(lim.nu_min[i]), float(lim.nu_max[i])
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ValidationError(
                f"{label}[{i}] = {v!r} must lie in the amplitude box [{lo!r}, {hi!r}] (eq. 9)"
            )
    if bool(np.all(np.abs(x) <= lim.nu_max)):
        block.reset(float(t), x)
        return
    hull = ScalingLimits(np.maximum(lim.nu_max, -lim.nu_min), lim.a_max)
    block.set_limits(hull)
    try:
        block.reset(float(t), x)
    finally:
        block.set_limits(lim)


def start_braking(block: VelocityScaler, t: float, period: float, timeout: float) -> ScalingStep:
    """The first braking sample at `t` of a block made with ``timeout`` whose output was held.

    Over a silence the autopilot holds the last output, not the last command (the block may have
    been rate-limited toward it). So the block restarts at its held output (`restart`), with its
    clock set so that ``block.tick(t - period)`` falls before the timeout (the target is the held
    output, read without the deadband: the output stays) and ``block.tick(t)`` after it (target 0, braking at the deceleration
    limits a_decel over one period, issue 8 item 7). Later samples are ``block.tick(t)``.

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
        block.set_limits(
            ScalingLimits(lim.nu_max, lim.a_max, nu_min=lim.nu_min, a_decel=lim.a_decel)
        )
        try:
            block.tick(float(t) - period)
        finally:
            block.set_limits(lim)
    else:
        block.tick(float(t) - period)
    return block.tick(float(t))
