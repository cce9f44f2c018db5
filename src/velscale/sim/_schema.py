"""The TOML schema of a `velscale.sim.Scenario` (see `Scenario.from_dict` for the keys).

`scenario_from_dict` turns nested plain data (a parsed TOML file, or `Scenario.to_dict()` output) into a
validated scenario; `load_scenario` reads a TOML file (a UTF-8 byte-order mark is accepted, as for CSV
logs). Every error is a `velscale.errors.ConfigError` naming the dotted key and, from a file, the file.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from typing import Any

import numpy as np

from velscale.control.gains import ADRGains, VFOGains
from velscale.errors import ConfigError, ValidationError
from velscale.scaling import ScalingLimits, canonical_method, limits_from_mapping
from velscale.sim import _config as cfg
from velscale.sim.paper import paper_experiment, paper_simulation
from velscale.sim.scenario import (
    _ADR_KEYS,
    _ETA_UNITS,
    _JITTER_KINDS,
    _NU_UNITS,
    _TAU_UNITS,
    _VFO_KEYS,
    PRESETS,
    MeasurementNoise,
    SamplingJitter,
    Scenario,
    _gains_dict,
)
from velscale.sim.trajectories import trajectory_from_dict
from velscale.vehicle import RigidBody

__all__ = ["BUILTIN_SCENARIOS", "load_scenario", "scenario_from_dict"]

BUILTIN_SCENARIOS = {"paper-simulation": paper_simulation, "paper-experiment": paper_experiment}

#: The UTF-8 byte-order mark some editors put at the start of a text file.
_BOM = b"\xef\xbb\xbf"


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Load a `Scenario` from a TOML file (same as `Scenario.from_toml`); errors name the file."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
        text = raw.removeprefix(_BOM).decode("utf-8")
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{os.fspath(path)}: invalid TOML: {exc}") from exc
    try:
        return scenario_from_dict(data)
    except ValidationError as exc:  # ConfigError included: every message gets the file name
        raise ConfigError(f"{os.fspath(path)}: {exc}") from exc


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Build a scenario from nested plain data (schema: `Scenario.from_dict`)."""
    if not isinstance(data, dict):
        raise ConfigError(f"a scenario must be a table, got {type(data).__name__}")
    top = (
        "base",
        "name",
        "method",
        "seed",
        "vehicle",
        "nominal_vehicle",
        "controller",
        "gains",
        "limits",
        "trajectory",
        "initial",
        "time",
        "disturbance",
        "noise",
        "jitter",
    )
    cfg.check_keys(data, top, where="")
    base_name = data.get("base")
    if base_name is None:
        base: Scenario | None = None
    elif base_name in BUILTIN_SCENARIOS:
        base = BUILTIN_SCENARIOS[base_name]()
    else:
        raise ConfigError(f"base = {base_name!r} must be one of {sorted(BUILTIN_SCENARIOS)}")
    kw: dict[str, Any] = {}
    if "name" in data:
        if not isinstance(data["name"], str):
            raise ConfigError(f"name = {data['name']!r} must be a string")
        kw["name"] = data["name"]
    elif base is None:
        kw["name"] = "custom"
    if "method" in data:
        try:
            kw["method"] = canonical_method(data["method"])
        except ValidationError as exc:
            raise ConfigError(str(exc)) from exc
    if "seed" in data:
        seed = data["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"seed = {seed!r} must be an integer >= 0")
        kw["seed"] = seed
    kw.update(_vehicle_from(data, base))
    if "nominal_vehicle" in data:
        default = kw.get("vehicle", base.vehicle if base is not None else None)
        kw["nominal_vehicle"] = _body_from(data, "nominal_vehicle", default)
    kw.update(_controller_from(data))
    if "gains" in data:
        g = cfg.table(data, "gains", where="")
        cur = (
            _gains_dict(base.vfo_gains, base.adr_gains)
            if base is not None
            else _gains_dict(VFOGains(), ADRGains())
        )
        cfg.check_keys(g, cur, where="gains")
        for key, val in g.items():
            cur[key] = cfg.scalar(val, f"gains.{key}", unit=_GAIN_UNITS[key], positive=True)
        vfo = {k: cur[k] for k in _VFO_KEYS}
        adr = {k: cur[k] for k in _ADR_KEYS}
        kw["vfo_gains"] = _wrap(lambda: VFOGains(**vfo), "gains")
        kw["adr_gains"] = _wrap(lambda: ADRGains(**adr), "gains")
    kw.update(_limits_from(data, base))
    if "trajectory" in data:
        kw["trajectory"] = trajectory_from_dict(cfg.table(data, "trajectory", where=""))
    elif base is None:
        raise ConfigError("trajectory is missing (add [trajectory] with kind = 'eq24' or 'eq32')")
    kw.update(_initial_time_from(data))
    if "disturbance" in data:
        d = cfg.table(data, "disturbance", where="")
        cfg.check_keys(d, ("tau_dist", "amplitude", "frequency"), where="disturbance")
        if "tau_dist" in d:
            kw["tau_dist"] = cfg.vector(
                d["tau_dist"], "disturbance.tau_dist", size=6, unit=_TAU_UNITS
            )
        if "amplitude" in d:
            kw["dist_amplitude"] = cfg.vector(
                d["amplitude"], "disturbance.amplitude", size=6, unit=_TAU_UNITS
            )
        if "frequency" in d:
            kw["dist_frequency"] = d["frequency"]
    if "noise" in data:
        kw["noise"] = _noise_from(cfg.table(data, "noise", where=""), base)
    if "jitter" in data:
        j = cfg.table(data, "jitter", where="")
        cur_j = (base.jitter if base is not None else SamplingJitter()).to_dict()
        cfg.check_keys(j, cur_j, where="jitter")
        if "kind" in j:
            if j["kind"] not in _JITTER_KINDS:
                raise ConfigError(
                    f"jitter.kind = {j['kind']!r} must be one of {list(_JITTER_KINDS)}"
                )
            cur_j["kind"] = j["kind"]
        if "scale" in j:
            cur_j["scale"] = cfg.scalar(j["scale"], "jitter.scale", unit="s", nonnegative=True)
        if "min_fraction" in j:
            cur_j["min_fraction"] = cfg.scalar(
                j["min_fraction"], "jitter.min_fraction", positive=True
            )
        kw["jitter"] = _wrap(lambda: SamplingJitter(**cur_j), "jitter")
    if base is not None:
        return _wrap_scenario(lambda: base.replace(**kw))
    return _wrap_scenario(lambda: Scenario(**kw))


_GAIN_UNITS = {
    "k_p": "1/s",
    "k_a": "1/s",
    "k_phi": "1/s",
    "theta_max": "rad",
    "eps_h": "m/s",
    "omega_c": "rad/s",
    "omega_o": "rad/s",
}


_VEHICLE_UNITS = {"m": "kg", "B_f": "N", "BG": "m", "g": "m/s^2"}


def _wrap(fn: Any, where: str) -> Any:
    """Run `fn`, turning a ValidationError into a ConfigError prefixed by `where`."""
    try:
        return fn()
    except ConfigError:
        raise
    except ValidationError as exc:
        prefix = f"{where}." if where else ""
        raise ConfigError(f"{prefix}{exc}") from exc


#: TOML key of each `Scenario` field whose key is not the field name itself.
_FIELD_KEYS = {
    "limit_schedule": "limits.schedule",
    "t_start": "controller.t_start",
    "sigma": "controller.sigma",
    "bumpless": "controller.bumpless",
    "nominal_mass_scale": "controller.nominal_mass_scale",
    "eta0": "initial.eta0",
    "nu0": "initial.nu0",
    "t_end": "time.t_end",
    "dt": "time.dt",
    "n_sub": "time.n_sub",
    "tau_dist": "disturbance.tau_dist",
    "dist_amplitude": "disturbance.amplitude",
    "dist_frequency": "disturbance.frequency",
}


def _wrap_scenario(fn: Any) -> Any:
    """Run `fn` (building the Scenario), naming the TOML key in a ValidationError of a field."""
    try:
        return fn()
    except ConfigError:
        raise
    except ValidationError as exc:
        msg = str(exc)
        for name, key in _FIELD_KEYS.items():
            if msg.startswith((name + " ", name + "[")):
                msg = key + msg[len(name) :]
                break
        raise ConfigError(msg) from exc


def _vehicle_from(data: dict[str, Any], base: Scenario | None) -> dict[str, Any]:
    if "vehicle" not in data:
        if base is None:
            raise ConfigError("vehicle is missing (add [vehicle] with preset = 'SIM' or 'AIRSHIP')")
        return {}
    return {"vehicle": _body_from(data, "vehicle", base.vehicle if base is not None else None)}


def _body_from(data: dict[str, Any], key: str, default: RigidBody | None) -> RigidBody:
    """A RigidBody from table `key`: ``preset`` plus parameter overrides, or every parameter."""
    v = cfg.table(data, key, where="")
    params = [f.name for f in dataclasses.fields(RigidBody) if f.init]
    cfg.check_keys(v, ["preset", *params], where=key)
    preset = v.pop("preset", None)
    if preset is not None:
        if preset not in PRESETS:
            raise ConfigError(f"{key}.preset = {preset!r} must be one of {sorted(PRESETS)}")
        body = PRESETS[preset]
    elif default is not None and not set(params) - {"g"} <= set(v):
        body = default
    else:
        missing = [p for p in params if p not in v and p != "g"]
        if missing:
            raise ConfigError(f"{key}: give preset = 'SIM' | 'AIRSHIP' or all of {missing}")
        vals = _vehicle_values(v, key)
        return _wrap(lambda: RigidBody(**vals), key)
    if not v:
        return body
    vals = _vehicle_values(v, key)
    return _wrap(lambda: body.replace(**vals), key)


def _vehicle_values(v: dict[str, Any], key: str = "vehicle") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, val in v.items():
        if name in _VEHICLE_UNITS:
            out[name] = cfg.scalar(val, f"{key}.{name}", unit=_VEHICLE_UNITS[name])
        else:
            try:
                out[name] = np.asarray(val, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"{key}.{name} = {val!r} must be numbers") from exc
    return out


def _controller_from(data: dict[str, Any]) -> dict[str, Any]:
    if "controller" not in data:
        return {}
    c = cfg.table(data, "controller", where="")
    cfg.check_keys(c, ("t_start", "sigma", "bumpless", "nominal_mass_scale"), where="controller")
    kw: dict[str, Any] = {}
    if "t_start" in c:
        kw["t_start"] = cfg.scalar(c["t_start"], "controller.t_start", unit="s", nonnegative=True)
    if "sigma" in c:
        if c["sigma"] not in (1, -1) or isinstance(c["sigma"], bool):
            raise ConfigError(f"controller.sigma = {c['sigma']!r} must be 1 or -1")
        kw["sigma"] = int(c["sigma"])
    if "bumpless" in c:
        if not isinstance(c["bumpless"], bool):
            raise ConfigError(f"controller.bumpless = {c['bumpless']!r} must be true or false")
        kw["bumpless"] = c["bumpless"]
    if "nominal_mass_scale" in c:
        kw["nominal_mass_scale"] = cfg.scalar(
            c["nominal_mass_scale"], "controller.nominal_mass_scale", positive=True
        )
    return kw


def _limits_from(data: dict[str, Any], base: Scenario | None) -> dict[str, Any]:
    """``limits`` (and ``limit_schedule``) from the ``[limits]`` table, read by the one reader of a
    limits table, `velscale.scaling.limits_from_mapping`; with a base, ``nu_max``/``a_max`` default
    to the base's."""
    if "limits" not in data:
        if base is None:
            raise ConfigError("limits is missing (add [limits] with nu_max and a_max)")
        return {}
    lim = dict(cfg.table(data, "limits", where=""))
    schedule = lim.pop("schedule", None)
    table: dict[str, Any] = {}
    if base is not None:
        table = {"nu_max": base.limits.nu_max.tolist(), "a_max": base.limits.a_max.tolist()}
    table.update(lim)
    out: dict[str, Any] = {"limits": _read_limits(table, "limits")}
    if schedule is not None:
        out["limit_schedule"] = _schedule_from(schedule, table)
    return out


def _read_limits(table: dict[str, Any], where: str) -> ScalingLimits:
    try:
        return limits_from_mapping(table, where=where)
    except ValidationError as exc:
        raise ConfigError(str(exc)) from None


def _schedule_from(schedule: Any, table: dict[str, Any]) -> tuple[tuple[float, ScalingLimits], ...]:
    """``[[limits.schedule]]``: entries ``t = ...`` and limit keys; each entry's limits are those of
    the entry before it (the first: ``[limits]``) with the keys it gives replaced (issue 8 item 6)."""
    if not isinstance(schedule, list):
        raise ConfigError(
            f"limits.schedule must be an array of tables ([[limits.schedule]]), got "
            f"{type(schedule).__name__}"
        )
    out = []
    cur = dict(table)
    for i, entry in enumerate(schedule):
        where = f"limits.schedule[{i}]"
        if not isinstance(entry, dict):
            raise ConfigError(f"{where} must be a table, got {type(entry).__name__}")
        entry = dict(entry)
        if "t" not in entry:
            raise ConfigError(f"{where}.t is missing (the time, s, from which the limits apply)")
        t = cfg.scalar(entry.pop("t"), f"{where}.t", unit="s", nonnegative=True)
        if not entry:
            raise ConfigError(f"{where} changes no limit (give nu_max, a_max, nu_min, ...)")
        cur.update(entry)
        out.append((t, _read_limits(cur, where)))
    return tuple(out)


def _initial_time_from(data: dict[str, Any]) -> dict[str, Any]:
    kw: dict[str, Any] = {}
    if "initial" in data:
        ini = cfg.table(data, "initial", where="")
        cfg.check_keys(ini, ("eta0", "nu0"), where="initial")
        if "eta0" in ini:
            kw["eta0"] = cfg.vector(ini["eta0"], "initial.eta0", size=6, unit=_ETA_UNITS)
        if "nu0" in ini:
            kw["nu0"] = cfg.vector(ini["nu0"], "initial.nu0", size=6, unit=_NU_UNITS)
    if "time" in data:
        tm = cfg.table(data, "time", where="")
        cfg.check_keys(tm, ("t_end", "dt", "n_sub"), where="time")
        if "t_end" in tm:
            kw["t_end"] = cfg.scalar(tm["t_end"], "time.t_end", unit="s", positive=True)
        if "dt" in tm:
            kw["dt"] = cfg.scalar(tm["dt"], "time.dt", unit="s", positive=True)
        if "n_sub" in tm:
            n = tm["n_sub"]
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise ConfigError(f"time.n_sub = {n!r} must be an integer >= 1")
            kw["n_sub"] = n
    return kw


def _noise_from(n: dict[str, Any], base: Scenario | None) -> MeasurementNoise:
    cfg.check_keys(n, ("position_std", "angle_std", "angle_std_deg"), where="noise")
    cur = (base.noise if base is not None else MeasurementNoise()).to_dict()
    if "angle_std" in n and "angle_std_deg" in n:
        raise ConfigError("noise: give angle_std (rad) or angle_std_deg (deg), not both")
    if "position_std" in n:
        cur["position_std"] = cfg.scalar(
            n["position_std"], "noise.position_std", unit="m", nonnegative=True
        )
    if "angle_std" in n:
        cur["angle_std"] = cfg.scalar(
            n["angle_std"], "noise.angle_std", unit="rad", nonnegative=True
        )
    if "angle_std_deg" in n:
        deg = cfg.scalar(n["angle_std_deg"], "noise.angle_std_deg", unit="deg", nonnegative=True)
        cur["angle_std"] = math.radians(deg)
    return _wrap(lambda: MeasurementNoise(**cur), "noise")
