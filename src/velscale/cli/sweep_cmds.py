"""CLI commands of studies at scale: ``velscale sweep`` and ``velscale sweep-report`` (issue 10).

``sweep SPEC.toml --out STORE`` runs every run of a sweep spec (`velscale.sweep.spec`) into a store
folder (`velscale.sweep.store`): in this process (``--workers 1``), in local processes (default: all
CPUs), on a new Dask LocalCluster (``--dask-local N``) or an existing scheduler (``--scheduler
tcp://HOST:PORT``). ``--resume`` runs only the runs the store lacks. ``sweep-report STORE --out DIR``
writes quantile tables, the shares of setups in which the paper's relations hold, and figures.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from velscale.cli._args import out_dir


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return n


def _finite_float(text: str, *, zero_ok: bool) -> float:
    """`text` as a finite float > 0 (>= 0 with `zero_ok`), else an argparse type error."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (x >= 0 if zero_ok else x > 0) or x == float("inf"):
        bound = ">= 0" if zero_ok else "> 0"
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number {bound}")
    return x


def _positive_float(text: str) -> float:
    return _finite_float(text, zero_ok=False)


def _nonnegative_float(text: str) -> float:
    return _finite_float(text, zero_ok=True)


def register(subparsers: Any) -> None:
    """Add the ``sweep`` and ``sweep-report`` subcommands."""
    p = subparsers.add_parser(
        "sweep",
        help="run a sweep spec (many scenarios x methods) into a resumable Parquet store",
        description=(
            "Run every run of SPEC.toml (base scenario, methods, windows, [[vary]] entries; see "
            "examples/sweeps/) and write one Parquet file per finished task into STORE. Runs are "
            "identified by a hash of their full scenario; --resume runs only the missing ones."
        ),
    )
    p.add_argument("spec", type=Path, metavar="SPEC.toml", help="sweep specification")
    p.add_argument("--out", type=out_dir, required=True, metavar="STORE", help="store folder")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue STORE (same spec only): run the run ids it lacks",
    )
    ex = p.add_mutually_exclusive_group()
    ex.add_argument(
        "--workers",
        type=_positive_int,
        metavar="N",
        help="local worker processes (default: all CPUs; 1 = in this process)",
    )
    ex.add_argument(
        "--dask-local",
        type=_positive_int,
        metavar="N",
        help="start a Dask LocalCluster with N workers",
    )
    ex.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="use an existing Dask scheduler")
    p.add_argument(
        "--scheduler-timeout",
        type=_positive_float,
        default=10.0,
        metavar="S",
        help="seconds to wait for --scheduler (default 10)",
    )
    p.add_argument(
        "--keep-traces",
        type=_positive_float,
        nargs="?",
        const=0.1,
        default=None,
        metavar="S",
        help="also keep logs decimated to every S seconds (default 0.1), one NPZ per task",
    )
    p.add_argument(
        "--task-size",
        type=_positive_int,
        default=None,
        metavar="N",
        help="runs per task (default: the spec's task_size, else 50)",
    )
    p.add_argument(
        "--progress",
        choices=("auto", "bar", "plain", "none"),
        default="auto",
        help="progress: a bar on a terminal, plain lines otherwise (default auto)",
    )
    p.add_argument(
        "--progress-every",
        type=_nonnegative_float,
        default=10.0,
        metavar="S",
        help="seconds between plain progress lines (0: one per task)",
    )
    p.add_argument(
        "--samples",
        type=_positive_int,
        default=None,
        metavar="N",
        help="override the spec's sample count (a smaller or larger version of the "
        "study; it is another spec, so use another store)",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the number of runs and the spec hash; write nothing",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.set_defaults(func=_cmd_sweep)

    q = subparsers.add_parser(
        "sweep-report",
        help="quantile tables, the paper's relations and figures from a sweep store",
        description=(
            "Read a sweep store and write DIR/report.md, report.json, quantiles.csv and figures: "
            "quantiles per method, the share of setups where each relation of the paper's Table 1 "
            "holds (Sat < II < I in J_p and J_o, equal steady state, Sat costs more), metric "
            "distributions per method and a metric against each varied parameter."
        ),
    )
    q.add_argument("store", type=Path, metavar="STORE", help="sweep store folder")
    q.add_argument("--out", type=out_dir, required=True, metavar="DIR", help="output folder")
    q.add_argument(
        "--ss-rtol",
        type=_nonnegative_float,
        default=0.25,
        metavar="R",
        help="'equal steady state': max/min - 1 of the last window's J_p and J_o "
        "across methods at most R ... (default 0.25)",
    )
    q.add_argument(
        "--ss-atol",
        type=_nonnegative_float,
        default=1e-3,
        metavar="A",
        help="... or their spread at most A (m, rad; default 1e-3)",
    )
    q.add_argument(
        "--closest-to-table1",
        type=_positive_int,
        default=0,
        metavar="K",
        help="also rank the K setups whose J's come closest to the paper's Table 1 "
        "(needs the windows [5, 50] and [30, 50])",
    )
    q.add_argument("--no-plot", action="store_true", help="skip the figures")
    q.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    q.set_defaults(func=_cmd_report)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from velscale.sweep import load_spec, run_sweep
    from velscale.sweep.progress import SweepProgress

    if not args.spec.is_file():
        raise FileNotFoundError(f"spec file {args.spec} not found")
    if args.dask_local is not None and not args.dry_run:
        from velscale.sweep.executors import prestart_dask

        prestart_dask()  # the workers' forkserver boots while the spec is read
    spec = load_spec(args.spec, samples=args.samples)
    if args.dry_run:
        runs = spec.runs()
        info = {
            "spec": str(args.spec),
            "name": spec.name,
            "spec_hash": spec.spec_hash,
            "n_setups": spec.n_setups,
            "n_runs": len(runs),
            "methods": list(spec.methods),
        }
        print(
            json.dumps(info, indent=2)
            if args.json
            else f"{spec.name}: {len(runs)} runs ({spec.n_setups} setups x {len(spec.methods)} "
            f"methods, duplicates dropped), spec_hash {spec.spec_hash[:12]}"
        )
        return 0
    bar: list[SweepProgress] = []

    def progress(event: str, n: int, total: int) -> None:
        if event == "start":
            mode = "none" if args.progress == "none" else args.progress
            bar.append(SweepProgress(total, mode=mode, every=args.progress_every, already=n))
        else:
            bar[0].update(n)

    try:
        summary = run_sweep(
            spec,
            args.out,
            workers=args.workers,
            dask_local=args.dask_local,
            scheduler=args.scheduler,
            scheduler_timeout=args.scheduler_timeout,
            resume=args.resume,
            keep_traces=args.keep_traces,
            task_size=args.task_size,
            progress=progress,
        )
    except KeyboardInterrupt:
        if bar:
            bar[0].close()
            print(
                f"sweep: interrupted; {bar[0].done} runs of this invocation are in {args.out} "
                "(continue with --resume)",
                file=sys.stderr,
            )
        raise
    if bar:
        bar[0].close()
    if args.json:
        print(json.dumps(summary.to_dict(), indent=2))
    else:
        counts = ", ".join(f"{k} {v}" for k, v in sorted(summary.status_counts.items()))
        print(
            f"sweep {spec.name}: {summary.n_done} runs in {summary.n_tasks} tasks on "
            f"{summary.executor} ({summary.n_workers} workers), {summary.n_skipped} already in "
            f"the store; {counts or 'nothing to do'}; store {summary.store}"
        )
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from velscale.sweep.report import write_report

    if not args.store.is_dir():
        raise FileNotFoundError(f"store {args.store} not found")
    rep = write_report(
        args.store,
        args.out,
        ss_rtol=args.ss_rtol,
        ss_atol=args.ss_atol,
        plots=not args.no_plot,
        closest=args.closest_to_table1,
    )
    if args.json:
        print(json.dumps(rep, indent=2))
    else:
        print(rep["markdown"])
        for f in rep["files"]:
            print(f"  wrote {f}")
    return 0
