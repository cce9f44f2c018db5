"""The sweep store: a folder holding a manifest and a Parquet dataset, one file per finished task.

Layout::

    STORE/manifest.json               spec (resolved: the full base scenario), its hash, the columns
    STORE/runs/part-<task_id>.parquet one row per run of that task
    STORE/traces/part-<task_id>.npz   decimated logs of that task's runs (only with --keep-traces)

Every file is written atomically (`velscale.io.atomic_path`): a killed sweep (even ``kill -9``) leaves
only whole files, so it loses at most the tasks in flight; the trace file of a task is written before
its Parquet file, so a Parquet part implies its traces. The run ids present are the union of the
``run_id`` columns of the parts; `--resume` runs the others. A store is bound to one spec: opening it
with another spec hash is refused.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from velscale import __version__
from velscale.errors import MissingExtraError, ValidationError
from velscale.io import atomic_path, atomic_write_text
from velscale.sweep import _adapter as ad
from velscale.sweep.run import metric_columns
from velscale.sweep.spec import SweepSpec

__all__ = ["FORMAT_VERSION", "Store", "StoreMismatchError", "require"]

#: Version of the store layout and manifest.
FORMAT_VERSION = 2  # 2: the J_o_aim_<window> columns
_MANIFEST = "manifest.json"
_ID_COLUMNS = ("run_id", "setup_id", "method", "status", "t_diverged", "message")


class StoreMismatchError(ValidationError):
    """The store was made from another spec (or is not a sweep store)."""


def require(module: str) -> Any:
    """Import an optional dependency of the ``sweep`` extra, or raise `MissingExtraError` naming it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtraError(
            f"{module} is needed for sweeps: pip install 'velscale[sweep]' ({exc})"
        ) from exc


def varied_type(values: Iterable[Any]) -> str:
    """Store type of a varied column: "float64" (numbers), "bool" or "string" (strings as they are,
    anything else as JSON text)."""
    vals = list(values)
    if vals and all(isinstance(v, bool) for v in vals):
        return "bool"
    if all(ad.is_finite_number(v) for v in vals):
        return "float64"
    return "string"


def columns_of(spec: SweepSpec) -> list[tuple[str, str]]:
    """(name, type) of every store column, in order."""
    cols = [(c, "string") for c in _ID_COLUMNS]
    cols[_ID_COLUMNS.index("t_diverged")] = ("t_diverged", "float64")
    for v in spec.vary:
        typ = varied_type(v.values) if v.kind in ("values", "choice") else "float64"
        cols.append((v.path, typ))
    cols += [(c, "float64") for c in metric_columns(spec.windows)]
    cols += [("wall_s", "float64"), ("cpu_s", "float64")]
    return cols


class Store:
    """A sweep store folder (see the module docstring).

    Parameters
    ----------
    path : path-like
        The folder (created by `create`).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)

    @property
    def manifest_path(self) -> Path:
        """``STORE/manifest.json``."""
        return self.path / _MANIFEST

    def exists(self) -> bool:
        """True when the folder holds a manifest."""
        return self.manifest_path.is_file()

    def manifest(self) -> dict[str, Any]:
        """The parsed manifest (`StoreMismatchError` if it is not a sweep store's)."""
        try:
            data = json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise StoreMismatchError(f"{self.path}: not a readable sweep store ({exc})") from exc
        if not isinstance(data, dict) or data.get("format") != "velscale.sweep":
            raise StoreMismatchError(f"{self.path}: not a sweep store (manifest format)")
        if data.get("format_version") != FORMAT_VERSION:
            raise StoreMismatchError(
                f"{self.path}: store format_version = {data.get('format_version')!r} is not "
                f"supported (expected {FORMAT_VERSION})"
            )
        return data

    def create(self, spec: SweepSpec, n_runs: int) -> None:
        """Write the manifest of `spec` (the folder may exist but must hold no store)."""
        self.path.mkdir(parents=True, exist_ok=True)
        doc = {
            "format": "velscale.sweep",
            "format_version": FORMAT_VERSION,
            "velscale_version": __version__,
            "spec_hash": spec.spec_hash,
            "spec": spec.to_dict(),
            "n_runs": n_runs,
            "columns": columns_of(spec),
        }
        atomic_write_text(self.manifest_path, json.dumps(doc, indent=1) + "\n")

    def check_spec(self, spec: SweepSpec) -> None:
        """Refuse a store made from another spec (one line naming both hashes)."""
        have = self.manifest().get("spec_hash")
        if have != spec.spec_hash:
            raise StoreMismatchError(
                f"{self.path} holds a sweep of another spec (store spec_hash {str(have)[:12]}…, "
                f"this spec {spec.spec_hash[:12]}…): use a new --out folder"
            )

    def parts(self) -> list[Path]:
        """The Parquet parts, sorted by name."""
        return sorted((self.path / "runs").glob("part-*.parquet"))

    def done_ids(self) -> set[str]:
        """Run ids present in the parts."""
        pq = require("pyarrow.parquet")
        out: set[str] = set()
        for p in self.parts():
            out.update(pq.read_table(p, columns=["run_id"]).column("run_id").to_pylist())
        return out

    def schema(self) -> Any:
        """The pyarrow schema of the parts (from the manifest's columns)."""
        pa = require("pyarrow")
        types = {"string": pa.string(), "float64": pa.float64(), "bool": pa.bool_()}
        return pa.schema([(name, types[typ]) for name, typ in self.manifest()["columns"]])

    def write_part(
        self,
        task_id: str,
        rows: Sequence[Mapping[str, Any]],
        traces: Mapping[str, Mapping[str, Any]] | None = None,
        *,
        schema: Any = None,
    ) -> Path:
        """Write one task's rows (and traces) atomically; returns the Parquet path."""
        pa = require("pyarrow")
        pq = require("pyarrow.parquet")
        schema = self.schema() if schema is None else schema
        data: dict[str, list[Any]] = {name: [] for name in schema.names}
        for row in rows:
            varied = row.get("varied", {})
            for f in schema:
                if f.name in varied:
                    val = varied[f.name]
                    if pa.types.is_string(f.type) and not isinstance(val, str):
                        val = json.dumps(ad._normalise(val))  # lists, mixed types: JSON text
                    data[f.name].append(val)
                else:
                    data[f.name].append(row.get(f.name))
        table = pa.table(data, schema=schema)
        if traces:
            # Any: numpy's stub checks the ** values against the allow_pickle flag (bool) as well
            flat: dict[str, Any] = {
                f"{rid}/{k}": np.asarray(v) for rid, tr in traces.items() for k, v in tr.items()
            }
            dest = self.path / "traces" / f"part-{task_id}.npz"
            with atomic_path(dest) as tmp, open(tmp, "wb") as fh:
                np.savez_compressed(fh, **flat)
        dest = self.path / "runs" / f"part-{task_id}.parquet"
        with atomic_path(dest) as tmp:
            pq.write_table(table, tmp, compression="zstd")
        return dest

    def read(self) -> Any:
        """Every row as one pyarrow Table, sorted by run id."""
        pa = require("pyarrow")
        pq = require("pyarrow.parquet")
        schema = self.schema()
        tables = [pq.read_table(p, schema=schema) for p in self.parts()]
        table = pa.concat_tables(tables) if tables else schema.empty_table()
        return table.sort_by("run_id")

    def size_bytes(self) -> int:
        """Bytes of every file in the store."""
        return sum(p.stat().st_size for p in self.path.rglob("*") if p.is_file())
