"""The one module of `velscale.sweep` that knows how a scenario looks as data.

A sweep changes a base scenario through dotted field paths (``eta0[0]``, ``vehicle.B_f``,
``adr_gains.omega_o``, ``limits.a_max[1]``). They are applied to the scenario's plain-data form, the
TOML schema of `velscale.sim.Scenario.from_dict` (``Scenario.to_dict()`` of the base), so a sweep works
over any scenario the TOML loader accepts, and a run is rebuilt (and validated) by
``Scenario.from_dict``. Both spellings of a path are accepted: the TOML key (``initial.eta0[0]``,
``gains.omega_o``) and the `Scenario` attribute (``eta0[0]``, ``adr_gains.omega_o``); `_ALIASES` maps
the second onto the first.

What the rest of the package uses from here: `base_document`, `resolve_path`, `valid_paths`,
`apply_value`, `run_document`, `build_scenario`, `canonical_json`, `digest`. After a change of the
scenario schema (TOML keys or `Scenario` fields) only `_ALIASES` and `base_document` need a look.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import json
import math
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from velscale.errors import ConfigError

__all__ = [
    "apply_value",
    "base_document",
    "build_scenario",
    "canonical_json",
    "digest",
    "resolve_path",
    "run_document",
    "valid_paths",
]

#: `Scenario` attribute → its key in the TOML schema (only those that differ).
_ALIASES: dict[str, str] = {
    "eta0": "initial.eta0",
    "nu0": "initial.nu0",
    "t_end": "time.t_end",
    "dt": "time.dt",
    "n_sub": "time.n_sub",
    "t_start": "controller.t_start",
    "sigma": "controller.sigma",
    "bumpless": "controller.bumpless",
    "nominal_mass_scale": "controller.nominal_mass_scale",
    "vfo_gains": "gains",
    "adr_gains": "gains",
    "tau_dist": "disturbance.tau_dist",
    "dist_amplitude": "disturbance.amplitude",
    "dist_frequency": "disturbance.frequency",
}

#: Keys a sweep may not vary: the method is a sweep axis of its own (``methods``), the name a label.
_RESERVED = {
    "method": "use the spec's 'methods' list",
    "name": "the name is a label, not a setting",
}

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")
_INDEX = re.compile(r"\[(\d+)\]")

Key = str | int


def base_document(source: Any, *, where: Path | None = None) -> tuple[dict[str, Any], str]:
    """The base scenario as a full TOML-schema dict, and a label saying where it came from.

    Parameters
    ----------
    source : str or dict
        A built-in scenario name (``"paper-simulation"``, ``"paper-experiment"``), a path to a
        scenario TOML file (relative to `where`), or an inline table in the scenario schema.
    where : pathlib.Path, optional
        Folder that relative paths are resolved against (the spec file's folder).
    """
    from velscale.sim import Scenario, load_scenario
    from velscale.sim._schema import BUILTIN_SCENARIOS  # the built-in scenario names

    if isinstance(source, Mapping):
        sc = Scenario.from_dict(dict(source))
        label = "inline"
    elif isinstance(source, str) and source in BUILTIN_SCENARIOS:
        sc = BUILTIN_SCENARIOS[source]()
        label = source
    elif isinstance(source, str):
        path = Path(source)
        if not path.is_absolute() and where is not None:
            path = where / path
        if not path.is_file():
            raise ConfigError(
                f"scenario = {source!r} is neither a built-in scenario {sorted(BUILTIN_SCENARIOS)} "
                f"nor a file ({os.fspath(path)} not found)"
            )
        sc = load_scenario(path)
        label = os.fspath(source)
    else:
        raise ConfigError(
            f"scenario = {source!r} must be a built-in name, a TOML file path or a table"
        )
    doc = sc.to_dict()
    # one representation of every number, whatever the source said (1 and 1.0 hash the same)
    return _normalise(doc), label


_PLAIN = (float, int, str, bool, type(None))


def _normalise(value: Any) -> Any:
    """Plain JSON-able data: dicts with str keys, lists, Python scalars (numpy scalars unwrapped)."""
    kind = type(value)
    if kind in _PLAIN:
        return value
    if kind is dict:
        return {str(k): _normalise(v) for k, v in value.items()}
    if kind is list:
        return [_normalise(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _normalise(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_normalise(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str):  # numpy scalar
        return _normalise(value.item())
    return value


def _parse(path: str) -> list[Key]:
    """Tokens of a dotted path with indices: ``limits.a_max[1]`` → ['limits', 'a_max', 1]."""
    if not isinstance(path, str) or not path:
        raise ConfigError(f"path = {path!r} must be a non-empty string such as 'vehicle.B_f'")
    out: list[Key] = []
    for part in path.split("."):
        m = _TOKEN.fullmatch(part)
        if m is None:
            raise ConfigError(
                f"path = {path!r} is not a dotted field path (e.g. 'eta0[0]', 'vehicle.B_f', "
                "'limits.a_max[1]')"
            )
        out.append(m.group(1))
        out.extend(int(i) for i in _INDEX.findall(m.group(2)))
    return out


def _format(tokens: list[Key]) -> str:
    text = ""
    for tok in tokens:
        if isinstance(tok, int):
            text += f"[{tok}]"
        else:
            text += ("." if text else "") + tok
    return text


def valid_paths(doc: Mapping[str, Any]) -> list[str]:
    """Every path that can be varied in `doc`: tables' leaves, whole vectors and their elements."""
    out: list[str] = []

    def walk(node: Any, prefix: list[Key]) -> None:
        if isinstance(node, Mapping):
            for k, v in node.items():
                walk(v, [*prefix, k])
            return
        out.append(_format(prefix))
        if isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, [*prefix, i])

    for key, value in doc.items():
        if key not in _RESERVED:
            walk(value, [key])
    reverse: dict[str, list[str]] = {}
    for attr, key in _ALIASES.items():
        reverse.setdefault(key, []).append(attr)
    aliased: list[str] = []
    for p in out:
        for key, attrs in reverse.items():
            if p == key or p.startswith((key + ".", key + "[")):
                aliased.extend(attr + p[len(key) :] for attr in attrs)
    return out + aliased


def resolve_path(doc: Mapping[str, Any], path: str, *, where: str = "path") -> list[Key]:
    """The TOML-schema tokens of `path` in `doc`, or a one-line `ConfigError` with the nearest path."""
    tokens = _parse(path)
    head = tokens[0]
    if head in _RESERVED:
        raise ConfigError(f"{where} = {path!r} cannot be varied ({_RESERVED[str(head)]})")
    if isinstance(head, str) and head in _ALIASES:
        tokens = [*_parse(_ALIASES[head]), *tokens[1:]]
    node: Any = doc
    for tok in tokens:
        if isinstance(tok, int):
            ok = isinstance(node, list) and 0 <= tok < len(node)
        else:
            ok = isinstance(node, Mapping) and tok in node
        if not ok:
            close = difflib.get_close_matches(path, valid_paths(doc), n=1, cutoff=0.6)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ConfigError(f"{where} = {path!r} is not a field of the base scenario{hint}")
        node = node[tok]
    if isinstance(node, Mapping):
        raise ConfigError(
            f"{where} = {path!r} is a table; give one of its fields, e.g. "
            f"'{path}.{next(iter(node), '?')}'"
        )
    return tokens


def current_value(doc: Mapping[str, Any], tokens: list[Key]) -> Any:
    """The value at `tokens` in `doc`."""
    node: Any = doc
    for tok in tokens:
        node = node[tok]
    return node


def apply_value(doc: dict[str, Any], tokens: list[Key], value: Any, op: str = "set") -> None:
    """Change the leaf at `tokens` of `doc` in place: set it, or scale / shift the base value.

    With ``op = "scale"`` or ``"add"`` and a vector leaf, every element is scaled / shifted. An int
    given where the base holds a float becomes a float, so that equal values hash equally.
    """
    parent: Any = doc
    for tok in tokens[:-1]:
        parent = parent[tok]
    last = tokens[-1]
    old = parent[last]
    if op == "set":
        new = _match_type(old, value)
    elif op in ("scale", "add"):

        def one(x: Any) -> Any:
            if isinstance(x, list):
                return [one(v) for v in x]
            return float(x) * float(value) if op == "scale" else float(x) + float(value)

        new = one(old)
    else:  # validated by the spec parser
        raise ConfigError(f"op = {op!r} must be 'set', 'scale' or 'add'")
    parent[last] = new


def _match_type(old: Any, value: Any) -> Any:
    value = _normalise(value)
    if isinstance(old, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(old, list) and isinstance(value, list):
        return [_match_type(o, v) for o, v in zip(old, value, strict=False)] + value[len(old) :]
    return value


def copy_document(doc: Any) -> Any:
    """A deep copy of plain data (dicts, lists, scalars), faster than `copy.deepcopy`."""
    kind = type(doc)
    if kind is dict:
        return {k: copy_document(v) for k, v in doc.items()}
    if kind is list:
        return [copy_document(v) for v in doc]
    return doc


def run_document(base: Mapping[str, Any], method: str, *, deep: bool = True) -> dict[str, Any]:
    """`base` with the scaling method set (the document of one run): a deep copy, or with
    ``deep=False`` a new top-level dict sharing the tables of `base` (not to be changed in place)."""
    doc = copy_document(dict(base)) if deep else dict(base)
    doc["method"] = method
    return doc


def build_scenario(doc: Mapping[str, Any]) -> Any:
    """The validated `velscale.sim.Scenario` of a run document (`ConfigError` naming the key)."""
    from velscale.sim import Scenario

    return Scenario.from_dict(copy.deepcopy(dict(doc)))


def canonical_json(data: Any) -> str:
    """Canonical JSON: sorted keys, no spaces, shortest round-trip floats; NaN/inf are refused."""
    return json.dumps(
        _normalise(data), sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False
    )


def digest(data: Any, n: int = 16) -> str:
    """The first `n` hex digits of the SHA-256 of `canonical_json(data)`."""
    return hashlib.sha256(canonical_json(data).encode("ascii")).hexdigest()[:n]


def is_finite_number(x: Any) -> bool:
    """True for an int or float (not a bool) that is finite."""
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
