"""Sweep specifications: a base scenario, methods, metric windows and ``[[vary]]`` entries.

A spec (TOML, see ``examples/sweeps/*.toml``)::

    name = "gains"
    scenario = "paper-simulation"   # built-in name, a scenario TOML path (relative to the spec),
                                    # or an inline [scenario] table in the scenario schema
    methods = ["I", "II", "saturation"]
    windows = [[5.0, 50.0], [30.0, 50.0]]   # s; J_p, J_o, J_tau over each (eq. 29-31)
    samples = 200                   # draws of the distribution entries (needed when there are any)
    seed = 1                        # seed of those draws
    task_size = 50                  # runs per task (one store file per task)
    converge_tol = 0.05             # m; convergence time: ||e_p|| stays below it from then on

    [[vary]]                        # a list of values
    path = "eta0[0]"
    values = [-6.0, -3.0]

    [[vary]]                        # a grid (linspace; log = true for a geometric grid)
    path = "vehicle.B_f"
    grid = { start = 40.0, stop = 49.05, num = 5 }

    [[vary]]                        # a seeded distribution: uniform, normal, log-uniform, choice
    path = "limits.nu_max"
    op = "scale"                    # "set" (default), "scale" or "add" the base value
    dist = "uniform"
    low = 0.5
    high = 1.5

The runs: the Cartesian product of the list and grid entries; with distribution entries, each point of
the product is combined with the same `samples` joint draws (common random numbers, so grid points
are compared on equal draws); then every method. Draw i of the distribution entry at position j of
``[[vary]]`` is the i-th number of ``numpy.random.default_rng([seed, j])``, so a spec always makes the
same runs. A run is identified by the SHA-256 of the canonical JSON of its full scenario document
(`run_id`); runs of one setup under different methods share a `setup_id`.
"""

from __future__ import annotations

import itertools
import math
import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from velscale.errors import ConfigError, ValidationError
from velscale.sweep import _adapter as ad

__all__ = ["DISTRIBUTIONS", "Run", "SweepSpec", "VaryEntry", "load_spec", "parse_spec"]

#: Distribution names of ``[[vary]] dist``, with their parameters.
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "log-uniform": ("low", "high"),
    "choice": ("values",),
}
_OPS = ("set", "scale", "add")
_TOP_KEYS = (
    "name",
    "scenario",
    "methods",
    "windows",
    "samples",
    "seed",
    "task_size",
    "converge_tol",
    "vary",
)
#: Format version of the spec document stored in a store's manifest.
SPEC_FORMAT = 1


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class VaryEntry:
    """One ``[[vary]]`` entry: where (path, op) and what (values, or a distribution)."""

    path: str
    tokens: tuple[ad.Key, ...]
    op: str
    kind: str  # "values" (lists and grids) or a name of DISTRIBUTIONS
    values: tuple[Any, ...] = ()
    params: Mapping[str, Any] = field(default_factory=dict)

    @property
    def is_distribution(self) -> bool:
        """True for a seeded distribution entry."""
        return self.kind != "values"

    def to_dict(self) -> dict[str, Any]:
        """Plain data (normalised) for the manifest and the spec hash."""
        out: dict[str, Any] = {"path": self.path, "op": self.op, "kind": self.kind}
        if self.values:
            out["values"] = list(self.values)
        if self.params:
            out["params"] = dict(self.params)
        return out

    def draw(self, seed: int, index: int, n: int) -> list[Any]:
        """`n` seeded draws (see the module docstring for the stream)."""
        rng = np.random.default_rng([seed, index])
        p = self.params
        if self.kind == "uniform":
            x = rng.uniform(p["low"], p["high"], n)
        elif self.kind == "normal":
            x = rng.normal(p["mean"], p["std"], n)
        elif self.kind == "log-uniform":
            x = np.exp(rng.uniform(math.log(p["low"]), math.log(p["high"]), n))
        else:  # choice
            idx = rng.integers(0, len(self.values), n)
            return [self.values[i] for i in idx]
        return [float(v) for v in x]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Run:
    """One closed-loop run of a sweep.

    Attributes
    ----------
    run_id : str
        16 hex digits of the SHA-256 of the canonical JSON of `document` (method included).
    setup_id : str
        The same without the method: the runs of one setup under each method share it.
    method : str
        Scaling method.
    varied : dict
        Spec path → the value it was given (after `op`, the value drawn or listed).
    document : dict
        The full scenario in the TOML schema (`velscale.sim.Scenario.from_dict`).
    """

    run_id: str
    setup_id: str
    method: str
    varied: dict[str, Any]
    document: dict[str, Any]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SweepSpec:
    """A parsed, validated sweep specification (see the module docstring)."""

    name: str
    base: dict[str, Any]
    base_label: str
    methods: tuple[str, ...]
    windows: tuple[tuple[float, float], ...]
    vary: tuple[VaryEntry, ...]
    samples: int | None
    seed: int
    task_size: int
    converge_tol: float

    def to_dict(self) -> dict[str, Any]:
        """Everything that decides the runs (not `task_size`), as plain data."""
        return {
            "format": SPEC_FORMAT,
            "name": self.name,
            "base": self.base,
            "base_label": self.base_label,
            "methods": list(self.methods),
            "windows": [list(w) for w in self.windows],
            "vary": [v.to_dict() for v in self.vary],
            "samples": self.samples,
            "seed": self.seed,
            "converge_tol": self.converge_tol,
        }

    @property
    def spec_hash(self) -> str:
        """SHA-256 (64 hex digits) of the canonical JSON of `to_dict` (the base label excluded)."""
        doc = self.to_dict()
        doc.pop("base_label")
        return ad.digest(doc, 64)

    @property
    def n_setups(self) -> int:
        """Number of setups before de-duplication (product of lists × samples)."""
        n = 1
        for v in self.vary:
            if not v.is_distribution:
                n *= len(v.values)
        return n * (self.samples or 1)

    def setups(self) -> list[dict[str, Any]]:
        """The varied values of each setup, in order (path → value)."""
        fixed = [v for v in self.vary if not v.is_distribution]
        dists = [(j, v) for j, v in enumerate(self.vary) if v.is_distribution]
        draws = {j: v.draw(self.seed, j, self.samples or 0) for j, v in dists}
        out: list[dict[str, Any]] = []
        for combo in itertools.product(*(v.values for v in fixed)):
            point = {v.path: val for v, val in zip(fixed, combo, strict=True)}
            if not dists:
                out.append(point)
                continue
            for i in range(self.samples or 0):
                row = dict(point)
                row.update({v.path: draws[j][i] for j, v in dists})
                out.append(row)
        return out

    def runs(self) -> list[Run]:
        """Every run, in spec order (setup-major, then method); duplicates dropped."""
        by_path = {v.path: v for v in self.vary}
        seen: set[str] = set()
        out: list[Run] = []
        for point in self.setups():
            doc = ad.run_document(self.base, self.base.get("method", "I"))
            for path, value in point.items():
                v = by_path[path]
                ad.apply_value(doc, list(v.tokens), value, v.op)
            doc.pop("method")
            setup_id = ad.digest(doc)
            for method in self.methods:
                rdoc = ad.run_document(doc, method, deep=False)  # tables shared, never changed
                run_id = ad.digest(rdoc)
                if run_id in seen:
                    continue
                seen.add(run_id)
                out.append(
                    Run(
                        run_id=run_id,
                        setup_id=setup_id,
                        method=method,
                        varied=dict(point),
                        document=rdoc,
                    )
                )
        return out


def load_spec(path: str | os.PathLike[str], *, samples: int | None = None) -> SweepSpec:
    """Read and validate a sweep spec from TOML; errors name the file and the key.

    `samples` overrides the spec's sample count (a smaller version of a study; another spec hash).
    """
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            data = tomllib.load(fh)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{os.fspath(p)}: invalid TOML: {exc}") from exc
    if samples is not None:
        data["samples"] = samples
    try:
        return parse_spec(data, where=p.parent)
    except ValidationError as exc:
        raise ConfigError(f"{os.fspath(p)}: {exc}") from exc


def _number(value: Any, key: str, *, positive: bool = False) -> float:
    if not ad.is_finite_number(value):
        raise ConfigError(f"{key} = {value!r} must be a finite number")
    if positive and not value > 0:
        raise ConfigError(f"{key} = {value!r} must be > 0")
    return float(value)


def _integer(value: Any, key: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{key} = {value!r} must be an integer >= {minimum}")
    return value


def parse_spec(data: Mapping[str, Any], *, where: Path | None = None) -> SweepSpec:
    """Validate a spec given as plain data (a parsed TOML file); see the module docstring.

    Raises
    ------
    velscale.errors.ConfigError
        An unknown key or path (with the nearest valid one), bad distribution parameters, an empty
        list, grid or method set; the message names the key.
    """
    from velscale.scaling import canonical_method
    from velscale.sim._config import check_keys

    if not isinstance(data, Mapping):
        raise ConfigError(f"a sweep spec must be a table, got {type(data).__name__}")
    check_keys(data, _TOP_KEYS, where="")
    name = data.get("name", "sweep")
    if not isinstance(name, str) or not name:
        raise ConfigError(f"name = {name!r} must be a non-empty string")
    if "scenario" not in data:
        raise ConfigError("scenario is missing (a built-in name, a scenario TOML path or a table)")
    base, label = ad.base_document(data["scenario"], where=where)

    methods_raw = data.get("methods", [base["method"]])
    if not isinstance(methods_raw, list) or not methods_raw:
        raise ConfigError(f"methods = {methods_raw!r} must be a non-empty list, e.g. ['I', 'II']")
    methods: list[str] = []
    for i, m in enumerate(methods_raw):
        try:
            cm = canonical_method(m)
        except ValidationError as exc:
            raise ConfigError(f"methods[{i}]: {exc}") from exc
        if cm in methods:
            raise ConfigError(f"methods[{i}] = {m!r} repeats method {cm!r}")
        methods.append(cm)

    t_start, t_end = float(base["controller"]["t_start"]), float(base["time"]["t_end"])
    if "windows" in data:
        wraw = data["windows"]
        if not isinstance(wraw, list) or not wraw:
            raise ConfigError(f"windows = {wraw!r} must be a non-empty list of [T1, T2] pairs (s)")
        windows = []
        for i, w in enumerate(wraw):
            if not isinstance(w, list) or len(w) != 2:
                raise ConfigError(f"windows[{i}] = {w!r} must be a pair [T1, T2] (s)")
            lo, hi = _number(w[0], f"windows[{i}][0]"), _number(w[1], f"windows[{i}][1]")
            if not 0.0 <= lo < hi:
                raise ConfigError(f"windows[{i}] = {w!r} must satisfy 0 <= T1 < T2 (s)")
            windows.append((lo, hi))
    else:  # the paper's windows scaled to the horizon: [T_start, t_end] and the last 4/9 of it
        windows = [(t_start, t_end), (t_start + (t_end - t_start) * 5.0 / 9.0, t_end)]
        if t_end == 50.0 and t_start == 5.0:
            windows = [(5.0, 50.0), (30.0, 50.0)]

    vraw = data.get("vary", [])
    if not isinstance(vraw, list):
        raise ConfigError("vary must be an array of tables ([[vary]])")
    entries = [_vary_entry(v, i, base) for i, v in enumerate(vraw)]
    if not any(tuple(e.tokens[:2]) == ("time", "t_end") for e in entries):
        for i, (_, hi) in enumerate(windows):  # a fixed horizon: every window must fit in it
            if hi > t_end * (1.0 + 1e-12):
                raise ConfigError(
                    f"windows[{i}] ends at {hi:g} s, after the base scenario's t_end = {t_end:g} s"
                )
    paths = [e.path for e in entries]
    for i, p in enumerate(paths):
        if p in paths[:i]:
            raise ConfigError(f"vary[{i}].path = {p!r} is varied twice")
    has_dist = any(e.is_distribution for e in entries)
    samples: int | None = None
    if "samples" in data:
        samples = _integer(data["samples"], "samples", 1)
        if not has_dist:
            raise ConfigError(
                "samples is set but no [[vary]] entry has a distribution (dist = ...)"
            )
    elif has_dist:
        raise ConfigError("samples is missing: the distribution entries need a sample count")
    seed = _integer(data.get("seed", 0), "seed", 0)
    task_size = _integer(data.get("task_size", 50), "task_size", 1)
    tol = _number(data.get("converge_tol", 0.05), "converge_tol", positive=True)
    return SweepSpec(
        name=name,
        base=base,
        base_label=label,
        methods=tuple(methods),
        windows=tuple(windows),
        vary=tuple(entries),
        samples=samples,
        seed=seed,
        task_size=task_size,
        converge_tol=tol,
    )


def _vary_entry(raw: Any, i: int, base: dict[str, Any]) -> VaryEntry:
    from velscale.sim._config import check_keys

    key = f"vary[{i}]"
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{key} must be a table with path and values, grid or dist")
    check_keys(
        raw, ("path", "op", "values", "grid", "dist", "low", "high", "mean", "std"), where=key
    )
    if "path" not in raw:
        raise ConfigError(f"{key}.path is missing (e.g. path = 'vehicle.B_f')")
    path = raw["path"]
    tokens = ad.resolve_path(base, path, where=f"{key}.path")
    current = ad.current_value(base, tokens)
    op = raw.get("op", "set")
    if op not in _OPS:
        raise ConfigError(f"{key}.op = {op!r} must be one of {list(_OPS)}")
    numeric_leaf = ad.is_finite_number(current) or (
        isinstance(current, list) and all(ad.is_finite_number(x) for x in _flat(current))
    )
    if op != "set" and not numeric_leaf:
        raise ConfigError(f"{key}.op = {op!r} needs a numeric field; {path!r} is {current!r}")
    given = [k for k in ("values", "grid", "dist") if k in raw]
    if raw.get("dist") == "choice" and "values" in raw and "grid" not in raw:
        given = ["dist"]  # a choice takes its options in values
    if len(given) != 1:
        raise ConfigError(
            f"{key}: give exactly one of values, grid or dist (got {given or 'none'})"
        )
    extra = [k for k in ("low", "high", "mean", "std") if k in raw]
    if "dist" not in raw and extra:
        raise ConfigError(f"{key}.{extra[0]} is only used with dist = ...")

    def check_value(val: Any, where: str) -> Any:
        if op != "set" or ad.is_finite_number(current):
            if not ad.is_finite_number(val):
                raise ConfigError(f"{where} = {val!r} must be a finite number")
        elif isinstance(current, list) and (not isinstance(val, list) or len(val) != len(current)):
            raise ConfigError(
                f"{where} = {val!r} must be a list of {len(current)} numbers like {path!r}"
            )
        return val

    if "values" in raw and "dist" not in raw:
        vals = raw["values"]
        if not isinstance(vals, list):
            raise ConfigError(f"{key}.values = {vals!r} must be a list")
        if not vals:
            raise ConfigError(
                f"{key}.values is empty: the product of the [[vary]] lists has no runs"
            )
        checked = tuple(check_value(v, f"{key}.values[{j}]") for j, v in enumerate(vals))
        return VaryEntry(path=path, tokens=tuple(tokens), op=op, kind="values", values=checked)
    if "grid" in raw:
        g = raw["grid"]
        if not isinstance(g, Mapping):
            raise ConfigError(f"{key}.grid must be a table {{ start, stop, num [, log] }}")
        check_keys(g, ("start", "stop", "num", "log"), where=f"{key}.grid")
        for k in ("start", "stop", "num"):
            if k not in g:
                raise ConfigError(f"{key}.grid.{k} is missing")
        lo, hi = _number(g["start"], f"{key}.grid.start"), _number(g["stop"], f"{key}.grid.stop")
        num = g["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise ConfigError(
                f"{key}.grid.num = {num!r} must be an integer >= 1 (0 makes an empty product)"
            )
        log = g.get("log", False)
        if not isinstance(log, bool):
            raise ConfigError(f"{key}.grid.log = {log!r} must be true or false")
        if log:
            if not (lo > 0 and hi > 0):
                raise ConfigError(f"{key}.grid: a log grid needs start and stop > 0")
            pts = np.geomspace(lo, hi, num)
        else:
            pts = np.linspace(lo, hi, num)
        if not (ad.is_finite_number(current) or op != "set"):
            raise ConfigError(f"{key}.grid needs a numeric field; {path!r} is {current!r}")
        return VaryEntry(
            path=path,
            tokens=tuple(tokens),
            op=op,
            kind="values",
            values=tuple(float(x) for x in pts),
        )
    dist = raw["dist"]
    if dist not in DISTRIBUTIONS:
        raise ConfigError(f"{key}.dist = {dist!r} must be one of {list(DISTRIBUTIONS)}")
    need = DISTRIBUTIONS[dist]
    if dist == "choice":
        if extra:
            raise ConfigError(f"{key}.{extra[0]} is not a parameter of dist = 'choice' (values)")
        opts = raw.get("values")
        if not isinstance(opts, list) or not opts:
            raise ConfigError(
                f"{key}.values = {opts!r} must be a non-empty list of the options of dist = 'choice'"
            )
        checked = tuple(check_value(v, f"{key}.values[{j}]") for j, v in enumerate(opts))
        return VaryEntry(path=path, tokens=tuple(tokens), op=op, kind="choice", values=checked)
    wrong = [k for k in extra if k not in need]
    if wrong:
        raise ConfigError(
            f"{key}.{wrong[0]} is not a parameter of dist = {dist!r} (it takes {', '.join(need)})"
        )
    missing = [k for k in need if k not in raw]
    if missing:
        raise ConfigError(
            f"{key}.{missing[0]} is missing (dist = {dist!r} takes {', '.join(need)})"
        )
    if not (op != "set" or ad.is_finite_number(current)):
        raise ConfigError(f"{key}.dist needs a numeric field; {path!r} is {current!r}")
    params = {k: _number(raw[k], f"{key}.{k}") for k in need}
    if dist in ("uniform", "log-uniform") and not params["low"] < params["high"]:
        raise ConfigError(
            f"{key}: low = {params['low']!r} must be < high = {params['high']!r} (dist = {dist!r})"
        )
    if dist == "log-uniform" and not params["low"] > 0:
        raise ConfigError(f"{key}.low = {params['low']!r} must be > 0 (dist = 'log-uniform')")
    if dist == "normal" and not params["std"] > 0:
        raise ConfigError(f"{key}.std = {params['std']!r} must be > 0 (dist = 'normal')")
    return VaryEntry(path=path, tokens=tuple(tokens), op=op, kind=dist, params=params)


def _flat(x: Any) -> Sequence[Any]:
    if isinstance(x, list):
        return [y for v in x for y in _flat(v)]
    return [x]
