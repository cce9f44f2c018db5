"""Sweep stores bit for bit: the same spec through every executor, here and in a base checkout.

Run: ``.venv/bin/python benchmarks/store_identity.py --base /tmp/base-x`` (``git worktree add
--detach /tmp/base-x <commit>`` makes the base checkout).

``velscale sweep`` runs one spec — runs of 50 s with the draws of ``examples/sweeps/
beyond_the_paper.toml`` (``--runs`` of them, tasks of 10) — in a fresh process per contender:
``--workers 1`` and ``--workers 2`` of the base checkout, and ``--workers 1``, ``--workers 2`` and
``--dask-local 2`` of this one. Every store's rows (sorted by run id, every column but ``wall_s`` and
``cpu_s``, floats compared as bit patterns) must equal those of the base's ``--workers 1``; the
grouping into tasks (the Parquet parts) may differ. Prints one line per contender and exits non-zero
if any differs. ``--quick``: this checkout as the base, 12 runs of 6 s, no Dask (a smoke run).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from _base import HERE, add_base_option, base_tree, checkout_env, load_average
from bench_sweep import study_spec


def store_rows(store: Path) -> tuple[Any, int]:
    """The store's rows (a pyarrow Table) without the timing columns, sorted by run id; and its
    number of parts."""
    import pyarrow.parquet as pq

    table = pq.read_table(store / "runs").sort_by("run_id")
    return table.drop_columns(["wall_s", "cpu_s"]), len(list((store / "runs").glob("*.parquet")))


def same(a: Any, b: Any) -> bool:
    """Equal schemas and rows of two pyarrow Tables, floats bit for bit (a NaN equals a NaN of the
    same pattern)."""
    if a.schema != b.schema or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x = a.column(name).to_numpy(zero_copy_only=False)
        y = b.column(name).to_numpy(zero_copy_only=False)
        if x.dtype.kind == "f":
            if not np.array_equal(x.view(np.int64), y.view(np.int64)):
                return False
        elif not bool((x == y).all()):
            return False
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_base_option(ap)
    ap.add_argument("--quick", action="store_true", help="CI smoke: no --base needed, no Dask")
    ap.add_argument("--runs", type=int, default=None, help="runs per store (default 90)")
    args = ap.parse_args(argv)
    base = base_tree(ap, args)
    n_runs = args.runs or (12 if args.quick else 90)
    t_end = 6.0 if args.quick else 50.0
    contenders = [(base, "base", ["--workers", "1"]), (base, "base", ["--workers", "2"]),
                  (HERE, "this", ["--workers", "1"]), (HERE, "this", ["--workers", "2"])]  # fmt: skip
    if not args.quick:
        contenders.append((HERE, "this", ["--dask-local", "2"]))
    print(f"# store_identity: base {base}, this {HERE}; load {load_average()}")
    with tempfile.TemporaryDirectory(prefix="velscale-store-identity-") as tmp:
        spec = study_spec(Path(tmp) / "spec.toml", n_runs, t_end, 10)
        stores = []
        for i, (tree, label, where) in enumerate(contenders):
            out = Path(tmp) / f"store-{i}"
            cmd = [sys.executable, "-m", "velscale", "sweep", str(spec), "--out", str(out),
                   *where, "--progress", "none"]  # fmt: skip
            subprocess.run(cmd, env=checkout_env(tree), cwd=tree, check=True, capture_output=True)
            stores.append((f"{label} {' '.join(where)}", *store_rows(out)))
    ref_name, ref, _ = stores[0]
    bad = 0
    for name, rows, parts in stores:
        ok = same(ref, rows)
        bad += not ok
        verdict = f"bit-identical to {ref_name}" if ok else f"DIFFERS from {ref_name}"
        print(f"- {name}: {rows.num_rows} rows in {parts} parts, {verdict}")
    return 1 if bad else 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    raise SystemExit(main())
