"""Sweeps: many closed-loop runs over varied scenarios, into a resumable Parquet store (issue 10).

::

    from velscale.sweep import load_spec, run_sweep

    spec = load_spec("examples/sweeps/beyond_the_paper.toml")
    summary = run_sweep(spec, "results/beyond", workers=2)   # or dask_local=2, scheduler="tcp://…"
    table = Store("results/beyond").read()                    # a pyarrow Table, one row per run

A spec (`velscale.sweep.spec`) names a base scenario, the methods, the metric windows and ``[[vary]]``
entries; its runs are identified by a hash of their full scenario (`Run.run_id`), so the same spec
always makes the same runs, and a store (`velscale.sweep.store`) can be resumed after a crash.
`velscale.sweep.report` turns a store into quantile tables, the share of setups where each of the
paper's relations holds, and figures. Needs the ``sweep`` extra (pyarrow, dask[distributed], tqdm).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from velscale.errors import ValidationError
from velscale.io import MANIFEST
from velscale.sweep import _adapter as ad
from velscale.sweep.executors import (
    DaskExecutor,
    InProcess,
    ProcessPool,
    SchedulerError,
    default_workers,
    prestart_dask,
)
from velscale.sweep.run import run_batch, run_task
from velscale.sweep.spec import Run, SweepSpec, load_spec, parse_spec
from velscale.sweep.store import Store, StoreMismatchError

__all__ = [
    "Run",
    "SchedulerError",
    "Store",
    "StoreMismatchError",
    "SweepSpec",
    "SweepSummary",
    "load_spec",
    "make_tasks",
    "parse_spec",
    "run_batch",
    "run_sweep",
    "run_task",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepSummary:
    """What one `run_sweep` call did."""

    store: str
    executor: str
    n_workers: int
    n_runs: int
    n_skipped: int
    n_done: int
    n_tasks: int
    status_counts: dict[str, int]

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        return {
            "store": self.store,
            "executor": self.executor,
            "n_workers": self.n_workers,
            "n_runs": self.n_runs,
            "n_skipped": self.n_skipped,
            "n_done": self.n_done,
            "n_tasks": self.n_tasks,
            "status_counts": dict(self.status_counts),
        }


def _task_size(spec: SweepSpec, task_size: int | None) -> int:
    """Runs per task: `task_size`, or the spec's when None; a `ValidationError` below 1."""
    size = spec.task_size if task_size is None else int(task_size)
    if size < 1:
        raise ValidationError(f"task_size = {size!r} must be >= 1")
    return size


def make_tasks(
    spec: SweepSpec,
    runs: list[Run],
    *,
    task_size: int | None = None,
    keep_traces: float | None = None,
    n_workers: int = 1,
) -> list[dict[str, Any]]:
    """Group `runs` into task payloads of `task_size` runs (default: the spec's).

    With several workers the last ``n_workers * task_size`` runs go in tasks of a quarter of the
    size (at least 1 run), handed out last: a worker that finishes early then takes small tasks
    instead of waiting for the other's last full one, so the sweep's tail is a quarter of a task
    long instead of up to a whole one. The grouping changes no row (each run is independent of its
    task-mates); a task's id is a hash of its run ids, so a re-grouping on resume never overwrites
    another task's file.
    """
    size = _task_size(spec, task_size)
    windows = [list(w) for w in spec.windows]
    tail = min(len(runs), max(0, int(n_workers)) * size) if n_workers > 1 else 0
    small = max(1, -(-size // 4))
    bounds = list(range(0, len(runs) - tail, size)) + list(
        range(len(runs) - tail, len(runs), small)
    )
    tasks = []
    for i, j in zip(bounds, [*bounds[1:], len(runs)], strict=True):
        chunk = runs[i:j]
        tasks.append(
            {
                "task_id": ad.digest([r.run_id for r in chunk]),
                "runs": [
                    {
                        "run_id": r.run_id,
                        "setup_id": r.setup_id,
                        "method": r.method,
                        "varied": r.varied,
                        "document": r.document,
                    }
                    for r in chunk
                ],
                "windows": windows,
                "converge_tol": spec.converge_tol,
                "keep_traces": keep_traces,
            }
        )
    return tasks


def run_sweep(
    spec: SweepSpec,
    store: str | os.PathLike[str],
    *,
    workers: int | None = None,
    dask_local: int | None = None,
    scheduler: str | None = None,
    scheduler_timeout: float = 10.0,
    resume: bool = False,
    keep_traces: float | None = None,
    task_size: int | None = None,
    progress: Callable[[str, int, int], Any] | None = None,
) -> SweepSummary:
    """Run the missing runs of `spec` into the store folder `store`.

    Parameters
    ----------
    spec : SweepSpec
        What to run.
    store : path-like
        Store folder: new (or empty), or — with `resume` — one made from the same spec.
    workers : int, optional
        Local worker processes (default: the CPUs available); 1 runs in this process.
    dask_local : int, optional
        Start a Dask LocalCluster with this many workers instead.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of an existing Dask scheduler instead.
    scheduler_timeout : float
        Seconds to wait for `scheduler`.
    resume : bool
        Continue a store of the same spec (run only the run ids it lacks).
    keep_traces : float, optional
        Keep decimated logs every `keep_traces` seconds (one NPZ per task).
    task_size : int, optional
        Runs per task (default: the spec's; with several workers the last tasks are smaller, see
        `make_tasks`).
    progress : callable, optional
        ``progress(event, n, total)``: ``("start", already_done, to_do)`` once, then
        ``("task", runs_in_task, to_do)`` after each task is written.

    Raises
    ------
    StoreMismatchError
        The store holds another spec's sweep, or exists and `resume` is not set.
    SchedulerError
        `scheduler` cannot be reached (nothing is written).
    KeyboardInterrupt
        Re-raised after the finished tasks were written.
    """
    chosen = [x is not None for x in (workers, dask_local, scheduler)]
    if sum(chosen) > 1:
        raise ValidationError("give at most one of workers, dask_local and scheduler")
    for name, val in (("workers", workers), ("dask_local", dask_local)):
        if val is not None and (isinstance(val, bool) or not isinstance(val, int) or val < 1):
            raise ValidationError(f"{name} = {val!r} must be an integer >= 1")
    if keep_traces is not None and not keep_traces > 0:
        raise ValidationError(f"keep_traces = {keep_traces!r} must be > 0 (s)")
    st = Store(store)
    if st.exists():
        st.check_spec(spec)
        if not resume:
            raise StoreMismatchError(
                f"{st.path} already holds this sweep: pass --resume to run its missing runs"
            )
    elif st.path.exists() and (
        not st.path.is_dir() or any(p.name != MANIFEST for p in st.path.iterdir())
    ):  # the CLI's run manifest (velscale.io.MANIFEST) is not a file of another sweep
        raise StoreMismatchError(f"{st.path} exists and is not an empty folder or a sweep store")
    if dask_local is not None:
        prestart_dask()  # the workers' forkserver boots while this process gets ready
    runs = spec.runs()
    if not runs:
        raise ValidationError("the spec makes no runs")
    done = st.done_ids() if st.exists() else set()
    todo = [r for r in runs if r.run_id not in done]
    size = _task_size(spec, task_size)

    # connect (or start workers) before writing anything: an unreachable scheduler leaves no trace
    executor: Any
    if scheduler is not None:
        executor = DaskExecutor(address=scheduler, timeout=scheduler_timeout)
    elif dask_local is not None:
        executor = DaskExecutor(n_local=dask_local)
    else:
        n = default_workers() if workers is None else workers
        n = max(1, min(n, -(-len(todo) // size)))
        executor = InProcess() if n == 1 else ProcessPool(n)
    tasks = make_tasks(
        spec, todo, task_size=size, keep_traces=keep_traces, n_workers=executor.n_workers
    )
    counts: dict[str, int] = {}
    n_done = 0
    try:
        if not st.exists():
            st.create(spec, len(runs))
        schema = st.schema()
        if progress is not None:
            progress("start", len(runs) - len(todo), len(todo))

        def handle(result: dict[str, Any]) -> None:
            nonlocal n_done
            st.write_part(result["task_id"], result["rows"], result["traces"], schema=schema)
            for row in result["rows"]:
                counts[row["status"]] = counts.get(row["status"], 0) + 1
            n_done += len(result["rows"])
            if progress is not None:
                progress("task", len(result["rows"]), len(todo))

        executor.run(tasks, handle)
    finally:
        executor.close()
    return SweepSummary(
        store=str(Path(store)),
        executor=executor.name,
        n_workers=executor.n_workers,
        n_runs=len(runs),
        n_skipped=len(runs) - len(todo),
        n_done=n_done,
        n_tasks=len(tasks),
        status_counts=counts,
    )
