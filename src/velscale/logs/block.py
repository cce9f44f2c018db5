"""The seam between the log and link tools and the scaling block: limits from TOML, named axes.

Everything in `velscale.logs` and `velscale.guard` that depends on what the block can do goes through
this module, so that the richer block of issue 8 (asymmetric ``nu_min``, ``a_decel``, ``deadband``,
norm ``groups``, named ``axes``/``units``, ``VelocityScaler.tick`` with a ``timeout``) replaces three
functions here and nothing else:

- `load_block_toml` / `block_spec` build a `BlockSpec` from the limits file (the keys of issue 9);
  keys that need issue 8 are refused with a message naming the key, unless they restate today's
  behaviour (``nu_min = -nu_max``, ``a_decel = a_max``, ``deadband = 0``, no groups);
- `make_block` builds today's 4-axis `velscale.scaling.VelocityScaler`; a stream with fewer axes is
  padded with zero commands (a zero command never constrains s_v (eq. 14) nor the step (eq. 16-19),
  so the padding is exact);
- `hold_until` holds the output over a silence and `brake_step` advances the block toward zero
  velocity without a fresh command (the guard's stale-command braking, at the rate limits a_max of
  eq. 10 today, at ``a_decel`` with issue 8).

The axis names and units live here, not in the block: today's block calls its axes u, p, q, r.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ConfigError, ValidationError
from velscale.scaling import ScalingLimits, VelocityScaler, canonical_method
from velscale.scaling.step import ScalingStep

__all__ = [
    "BLOCK_AXES",
    "BlockSpec",
    "block_spec",
    "brake_step",
    "hold_until",
    "load_block_toml",
    "make_block",
]

#: Axes today's block scales (kernel order); a stream maps its fields onto the first k of them.
BLOCK_AXES = 4

#: Units guessed from well-known field names (PX4 topics, MAVLink messages, the paper's axes).
KNOWN_UNITS = {
    "u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s",
    "vx": "m/s", "vy": "m/s", "vz": "m/s", "yaw_rate": "rad/s", "yawspeed": "rad/s",
    "velocity[0]": "m/s", "velocity[1]": "m/s", "velocity[2]": "m/s",
    "roll": "rad/s", "pitch": "rad/s", "yaw": "rad/s",
}  # fmt: skip

_LIMIT_KEYS = {"axes", "units", "nu_max", "a_max", "nu_min", "a_decel", "deadband", "groups"}
_TOP_KEYS = {"method", "timeout", "limits"}


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BlockSpec:
    """What the log and link tools need to build the block: method, limits per named axis, timeout.

    Parameters
    ----------
    axes : tuple of str
        Axis names, one per commanded field (at most 4 with today's block).
    units : tuple of str
        Unit of each axis (velocity units; the rate unit is that per second).
    nu_max, a_max : numpy.ndarray, shape (k,)
        Amplitude (eq. 9) and rate (eq. 10) limits per axis, in `units` and `units`/s.
    method : str
        Canonical method name ("I", "II", "saturation", "none").
    timeout : float or None
        Seconds without a setpoint after which the guard brakes; None never.
    """

    axes: tuple[str, ...]
    units: tuple[str, ...]
    nu_max: FloatArray
    a_max: FloatArray
    method: str = "I"
    timeout: float | None = None

    @property
    def limits(self) -> ScalingLimits:
        """Today's 4-axis limits; padded axes get limits of 1 (their command is always 0)."""
        k = len(self.axes)
        pad = np.ones(BLOCK_AXES - k)
        return ScalingLimits(np.r_[self.nu_max, pad], np.r_[self.a_max, pad])

    def pad(self, command: FloatArray) -> FloatArray:
        """A (..., k) command as the block's (..., 4), zero on the padded axes (C-contiguous)."""
        k = len(self.axes)
        if k == BLOCK_AXES:
            return np.ascontiguousarray(command, dtype=np.float64)
        out = np.zeros((*command.shape[:-1], BLOCK_AXES))
        out[..., :k] = command
        return out


def _vector(where: str, value: Any, k: int, axes: tuple[str, ...], unit: str) -> FloatArray:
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
    arr = np.asarray(value, dtype=np.float64)
    for i, v in enumerate(arr.tolist()):
        if not (math.isfinite(v) and v > 0.0):
            raise ConfigError(f"{where}[{i}] = {v!r} must be finite and > 0 ({axes[i]}, {unit})")
    return arr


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
        The parsed TOML: ``method``, ``timeout`` and a ``[limits]`` table.
    source : str
        Name of the file for messages.
    default_axes : tuple of str, optional
        Axis names when ``limits.axes`` is absent (the stream's field names).

    Raises
    ------
    velscale.errors.ConfigError
        An unknown key, a bad value, or a key that needs the issue-8 block, each naming the key.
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
            "(more needs the any-axes block of issue 8)"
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
    nu_max = _vector(
        f"{source}: limits.nu_max", lim["nu_max"], k, axes, "/".join(dict.fromkeys(units))
    )
    a_max = _vector(f"{source}: limits.a_max", lim["a_max"], k, axes, "per s")
    # keys of the issue-8 block: accepted only where they restate today's behaviour
    if "nu_min" in lim:
        nu_min = _signed(f"{source}: limits.nu_min", lim["nu_min"], k)
        if not np.array_equal(nu_min, -nu_max):
            raise ConfigError(
                f"{source}: limits.nu_min = {lim['nu_min']!r}: an asymmetric amplitude box needs the "
                "issue-8 block (nu_min); today only nu_min = -nu_max is possible"
            )
    if "a_decel" in lim:
        a_decel = _vector(f"{source}: limits.a_decel", lim["a_decel"], k, axes, "per s")
        if not np.array_equal(a_decel, a_max):
            raise ConfigError(
                f"{source}: limits.a_decel = {lim['a_decel']!r}: a deceleration limit other than "
                "a_max needs the issue-8 block (a_decel)"
            )
    if "deadband" in lim:
        db = _signed(f"{source}: limits.deadband", lim["deadband"], k)
        if np.any(db != 0.0):
            raise ConfigError(
                f"{source}: limits.deadband = {lim['deadband']!r}: a deadband needs the issue-8 "
                "block (deadband)"
            )
    if lim.get("groups"):
        raise ConfigError(
            f"{source}: limits.groups: a norm group (e.g. a horizontal-speed limit) needs the "
            "issue-8 block (groups)"
        )
    for a, v in zip(a_max.tolist(), nu_max.tolist(), strict=True):
        if a < 1e-300 or v < 1e-300:
            raise ConfigError(f"{source}: limits must be normal floats")
    return BlockSpec(axes=axes, units=units, nu_max=_ro(nu_max), a_max=_ro(a_max), method=method,
                     timeout=timeout)  # fmt: skip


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


def spec_from_options(
    axes: tuple[str, ...], nu_max: list[float], a_max: list[float], method: str
) -> BlockSpec:
    """A `BlockSpec` from command-line values (``--nu-max``/``--a-max``: one value per axis, or one).

    Raises
    ------
    velscale.errors.ValidationError
        A count other than 1 or k, or a value that is not finite and > 0 (naming the option and axis).
    """
    k = len(axes)
    units = tuple(KNOWN_UNITS.get(a, "units") for a in axes)
    arrays = []
    for option, key, values, per in (
        ("--nu-max", "nu_max", nu_max, ""),
        ("--a-max", "a_max", a_max, "/s"),
    ):
        if len(values) not in (1, k):
            raise ValidationError(
                f"{option} = {','.join(f'{v:g}' for v in values)!r} must have 1 or {k} value(s), "
                f"got {len(values)} (the stream has the fields {', '.join(axes)})"
            )
        arr = np.full(k, float(values[0])) if len(values) == 1 else np.asarray(values, float)
        for i, v in enumerate(arr.tolist()):
            if not (math.isfinite(v) and v >= 1e-300):
                raise ValidationError(
                    f"{option}: {key}[{i}] = {v!r} must be finite and > 0 ({units[i]}{per}) "
                    f"for field {axes[i]}"
                )
        arrays.append(_ro(arr))
    return BlockSpec(axes=axes, units=units, nu_max=arrays[0], a_max=arrays[1],
                     method=canonical_method(method))  # fmt: skip


def make_block(
    spec: BlockSpec, *, t0: float = 0.0, initial: FloatArray | None = None, hold: bool = False
) -> VelocityScaler:
    """Today's `VelocityScaler` for `spec`, started at `t0` from `initial` (k values or None)."""
    x0 = None if initial is None else spec.pad(np.asarray(initial, dtype=np.float64))
    return VelocityScaler(
        spec.limits, spec.method, on_invalid="hold" if hold else "raise", t0=t0, nubar_s0=x0
    )


def hold_until(block: VelocityScaler, t: float) -> None:
    """Advance the block's clock to `t` with its output held (no command arrived meanwhile).

    Today a `VelocityScaler.reset` at the held output; with the issue-8 block, ``block.tick(t)``
    before the timeout (the target is still the last command).
    """
    if t > block.t:
        block.reset(float(t), block.nubar_s)


def brake_step(block: VelocityScaler, t: float) -> ScalingStep:
    """Advance `block` to time `t` with target zero velocity (braking on a stale command).

    Today: a step with a zero command, which decelerates along the block's step at the rate limits
    a_max (eq. 10, 16-19) and then holds zero. With the issue-8 block this becomes
    ``block.tick(t)`` past the timeout (decelerating at ``a_decel``).
    """
    return block.step(float(t), np.zeros(BLOCK_AXES))
