"""Helpers that turn plain dicts (from TOML or JSON) into validated objects with key-naming errors.

Every error is a `velscale.errors.ConfigError` whose message starts with the dotted key, e.g.
``unknown key 'gains.kp' (did you mean 'k_p'?)`` or ``limits.a_max[2] = -1 must be > 0 (rad/s^2)``.
The exception is `number`, the scalar check of the sim dataclasses themselves (a `ValidationError`).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from velscale._validate import finite_scalar
from velscale.errors import ConfigError, ValidationError

FloatArray = NDArray[np.float64]


def number(
    name: str, value: Any, *, unit: str = "", positive: bool = False, nonnegative: bool = False
) -> float:
    """`velscale._validate.finite_scalar` that also refuses bools (``True`` is not a time or a gain).

    Raises `ValidationError` (the Python API's error; the TOML readers use `scalar`).
    """
    if isinstance(value, bool | np.bool_):
        raise ValidationError(f"{name} = {value!r} must be a number, not a bool{_u(unit)}")
    return finite_scalar(name, value, unit=unit, positive=positive, nonnegative=nonnegative)


def check_keys(data: Mapping[str, Any], allowed: Iterable[str], *, where: str) -> None:
    """Raise `ConfigError` for the first key of `data` not in `allowed`, with a close-match hint."""
    allowed = list(allowed)
    for key in data:
        if key not in allowed:
            full = f"{where}.{key}" if where else key
            close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.5)
            if not close:  # also try case/underscore-insensitive matches (kp -> k_p)
                norm = {a.replace("_", "").lower(): a for a in allowed}
                hit = norm.get(key.replace("_", "").lower())
                close = [hit] if hit else []
            hint = (
                f" (did you mean '{close[0]}'?)" if close else f" (allowed: {', '.join(allowed)})"
            )
            raise ConfigError(f"unknown key '{full}'{hint}")


def table(data: Mapping[str, Any], key: str, *, where: str) -> dict[str, Any]:
    """``data[key]`` as a dict (missing → empty), or `ConfigError` if it is not a table."""
    val = data.get(key, {})
    if not isinstance(val, Mapping):
        raise ConfigError(
            f"{where}.{key} must be a table, got {type(val).__name__}"
            if where
            else f"{key} must be a table, got {type(val).__name__}"
        )
    return dict(val)


def scalar(
    value: Any, key: str, *, unit: str = "", positive: bool = False, nonnegative: bool = False
) -> float:
    """A finite float from a config value; `ConfigError` naming `key` otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{key} = {value!r} must be a number{_u(unit)}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{key} = {v!r} must be finite{_u(unit)}")
    if positive and not v > 0:
        raise ConfigError(f"{key} = {_num(v)} must be > 0{_u(unit)}")
    if nonnegative and not v >= 0:
        raise ConfigError(f"{key} = {_num(v)} must be >= 0{_u(unit)}")
    return v


def vector(
    value: Any,
    key: str,
    *,
    size: int,
    unit: Sequence[str] | str = "",
    positive: bool = False,
    nonnegative: bool = False,
    broadcast: bool = False,
) -> FloatArray:
    """A length-`size` float vector (a scalar is broadcast when `broadcast`); errors name ``key[i]``."""
    units = [unit] * size if isinstance(unit, str) else list(unit)
    if broadcast and isinstance(value, int | float) and not isinstance(value, bool):
        value = [value] * size
    if not isinstance(value, Sequence) or isinstance(value, str):
        what = "a scalar or " if broadcast else ""
        raise ConfigError(f"{key} = {value!r} must be {what}a list of {size} numbers")
    if len(value) != size:
        raise ConfigError(f"{key} must have {size} entries, got {len(value)}")
    out = np.empty(size)
    for i, v in enumerate(value):
        out[i] = scalar(v, f"{key}[{i}]", unit=units[i], positive=positive, nonnegative=nonnegative)
    return out


def _u(unit: str) -> str:
    return f" ({unit})" if unit else ""


def _num(v: float) -> str:
    return repr(int(v)) if float(v).is_integer() else repr(v)


def build_dataclass(cls: type, params: Mapping[str, Any], *, where: str) -> Any:
    """Instantiate the dataclass `cls` from `params` (unknown keys and validation errors name the key)."""
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    check_keys(params, names, where=where)
    try:
        return cls(**params)
    except ConfigError:
        raise
    except (ValidationError, TypeError, ValueError) as exc:
        raise ConfigError(
            f"{where}.{exc}" if _names_field(str(exc), names) else f"{where}: {exc}"
        ) from exc


def _names_field(msg: str, names: Sequence[str]) -> bool:
    return any(msg.startswith(n + " ") or msg.startswith(n + "[") for n in names)
