"""Benchmark of sweeps (issue 10 targets): executors side by side, and the full 10⁴-run measurement.

Two modes.

**Ratios** (default). The same spec — paper-length 50-s runs of the §4 study, methods I, II and
saturation, initial pose, net weight and gains drawn as in ``examples/sweeps/beyond_the_paper.toml`` —
is run end to end by each contender, every one in a fresh child process (``python -c``, this
interpreter, calling ``velscale sweep SPEC.toml --out STORE --workers N`` / ``--dask-local N``
through `velscale.cli.main`) into a fresh store, so that each pays its own start-up (importing
velscale, reading the spec, starting its workers, loading the compiled kernels) exactly as the
command does:

* ``workers=1`` (in-process), ``workers=2`` (local process pool), ``dask_local=2`` (Dask LocalCluster);
* in interleaved rounds, the order rotated every round (ABC, BCA, CAB, …), so that a neighbour's load
  on this shared machine falls on every contender alike; the ratios pool / in-process and
  Dask / pool are taken *within* each round and their median (and range) reported;
* per contender: the child's wall time (process start to exit), the start-up (until the executor is
  up and warm) and its CPU time (the whole process tree's, and the parent's alone: unlike the wall
  time, robust to load), runs/s after start-up, the cores it got (the runs' CPU time over the wall time after
  start-up) and runs per CPU-second (its own overhead, whatever the load);
* the store size of those paper-length rows, scaled to 10⁴ rows (an extrapolation; say so).

**Full** (``--full``): the 10⁴-run target measured, not extrapolated: ``velscale sweep
examples/sweeps/beyond_the_paper.toml --samples 3334`` (10 002 runs of 50 s, metrics only, all CPUs)
as one process into a fresh store — the wall time, runs/s, the store's size — then the ratios above
on 1500 runs in 3 rounds. Run it on an idle machine: ≈ 3-4 min there.

The run count of the ratios: 1500 runs (≈ 20 s of runs in one process) by default. Start-up is a
fixed cost (≈ 1 s in-process and for the pool, a few tenths more for a LocalCluster, on free
cores) that the issue's 10⁴-run sweeps spread over ≈ 130 s of runs; on 1500 runs it is ≈ 5 % of
the in-process time, on the 600 of earlier versions ≈ 10 %, enough to pull a 1.9x pool down to
≈ 1.75x. Every ratio line names its run count.

On a shared machine the wall-clock ratios measure the neighbours as much as the executors: Linux
groups the processes of a session for the scheduler (autogroup), so a session's two workers share
what one would get while other sessions are busy. The runs per CPU-second of each contender's whole
process tree (its own overhead: start-up, pickling, store writes, the scheduler) do not depend on the
load; their ratio bounds what the wall-clock ratio can reach on free cores.

Targets (issue 10): 10⁴ paper-length runs ≤ 120 s on 2 cores; 2 workers ≥ 1.8× one; Dask ≥ 0.9× the
pool; store of 10⁴ runs ≤ 10 MB. The lines starting ``- RATIO`` give each executor ratio against its
target (MET / MISSED as measured here, with the load beside it). Timings only; nothing here gates CI.

Usage::

    python benchmarks/bench_sweep.py [--runs N] [--rounds R] [--no-dask]   # ratios (default 1500 x 3)
    python benchmarks/bench_sweep.py --full                               # the 10^4-run measurement
    python benchmarks/bench_sweep.py --quick                              # CI smoke (< 20 s)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _base import HERE, checkout_env, load_average, run_in

STUDY = HERE / "examples" / "sweeps" / "beyond_the_paper.toml"

#: One contender in a child process: ``velscale sweep SPEC --out STORE --workers N`` (or
#: ``--dask-local N``) through `velscale.cli.main`, as a user runs it; argv = spec file, store,
#: executor, n. The start of the progress display marks "ready" (the executor up, nothing run
#: yet): there the CPU time of the process tree so far is taken (the start-up's CPU, robust to
#: load). Prints one JSON line.
CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import psutil  # a dependency of distributed
def tree_cpu():  # the process, its reaped children, and (recursively) its live ones
    me = psutil.Process()
    tot = 0.0
    for p in [me, *me.children(recursive=True)]:
        try:
            t = p.cpu_times()
        except psutil.Error:
            continue
        tot += t.user + t.system + t.children_user + t.children_system
    return tot
import velscale.sweep.progress as progress
ready = []
_init = progress.SweepProgress.__init__
def init(self, *a, **k):
    ready.append((time.perf_counter(), tree_cpu(), time.process_time()))
    _init(self, *a, **k)
progress.SweepProgress.__init__ = init
from velscale.cli import main
spec_path, store, kind, n = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
where = ["--workers", n] if kind == "workers" else ["--dask-local", n]
code = main(["sweep", spec_path, "--out", store, *where, "--progress", "none"])
t_end = time.perf_counter()
tree = tree_cpu()
from velscale.sweep import Store
table = Store(store).read()
cpu = sum(table.column("cpu_s").to_pylist())
statuses = {}
for s in table.column("status").to_pylist():
    statuses[s] = statuses.get(s, 0) + 1
print(json.dumps({"code": code, "n": table.num_rows, "t_ready": ready[0][0] - t0,
                  "cpu_ready": ready[0][1], "parent_cpu_ready": ready[0][2],
                  "t_run": t_end - ready[0][0], "t_total": t_end - t0, "cpu": cpu,
                  "tree_cpu": tree, "size": Store(store).size_bytes(), "status": statuses}))
"""

CONTENDERS = {
    "in-process (workers=1)": ("workers", 1),
    "process pool (workers=2)": ("workers", 2),
    "Dask LocalCluster(2)": ("dask", 2),
}


def _toml_value(v: object) -> str:
    """`v` as a TOML value (numbers, strings, booleans, lists and inline tables: what a spec holds)."""
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float) and v != v:
        raise ValueError("NaN in a bench spec")
    return json.dumps(v)  # strings, numbers and booleans are written alike in TOML


def study_spec(path: Path, n_runs: int, t_end: float, task_size: int) -> Path:
    """The study's spec with ⌈n_runs / 3⌉ samples, horizon `t_end` and `task_size`, as TOML in
    `path` (what ``velscale sweep`` reads)."""
    import tomllib

    doc = tomllib.loads(STUDY.read_text(encoding="utf-8"))
    doc.update(
        name="bench",
        samples=max(1, -(-n_runs // 3)),
        task_size=task_size,
        windows=[[5.0, t_end], [min(30.0, t_end / 2), t_end]],
        scenario={"base": doc["scenario"], "time": {"t_end": t_end}},
    )
    vary = doc.pop("vary", [])
    lines = [f"{k} = {_toml_value(v)}" for k, v in doc.items()]
    for entry in vary:
        lines += ["", "[[vary]]", *(f"{k} = {_toml_value(v)}" for k, v in entry.items())]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    tomllib.loads(path.read_text(encoding="utf-8"))  # written right
    return path


def child(spec: Path, store: Path, kind: str, n: int) -> dict:
    """Run one contender in a fresh process; its JSON figures plus the wall time seen from here."""
    t0 = time.perf_counter()
    out = run_in(HERE, ["-c", CHILD, str(spec), str(store), kind, str(n)])
    res = json.loads(out.strip().splitlines()[-1])
    if res["code"] != 0:
        raise RuntimeError(f"velscale sweep ({kind} {n}) exited with {res['code']}")
    res["wall"] = time.perf_counter() - t0
    return res


def header(mode: str) -> None:
    import numpy as np

    print(f"# bench_sweep ({mode})")
    print(
        f"- machine: {platform.machine()}, {os.cpu_count()} CPUs "
        f"({len(os.sched_getaffinity(0))} usable), {platform.system()} {platform.release()}; "
        f"python {platform.python_version()}, numpy {np.__version__}"
    )
    print(f"- load average at start (1, 5, 15 min): {load_average()}")


def ratios(args: argparse.Namespace) -> int:
    quick = args.quick
    n_runs = args.runs or (24 if quick else 1500)
    rounds = args.rounds or (1 if quick else 3)
    t_end = 6.0 if quick else 50.0
    names = [k for k in CONTENDERS if not (k.startswith("Dask") and (args.no_dask or quick))]
    header("ratios" + (", --quick" if quick else ""))
    with tempfile.TemporaryDirectory(prefix="velscale-bench-sweep-") as tmp:
        spec = study_spec(Path(tmp) / "spec.toml", n_runs, t_end, args.task_size)
        n_actual = 3 * max(1, -(-n_runs // 3))
        print(
            f"- spec: {n_actual} runs of {t_end:g} s (the study's draws, tau_s = 0.01 s, RK4 x 5), "
            f"task_size {args.task_size}; {rounds} round(s), each contender a fresh process "
            "into a fresh store, the order rotated every round"
        )
        print()
        # fill the Numba cache once (a first compile must not land on one contender)
        child(study_spec(Path(tmp) / "warm.toml", 3, 6.0, 3), Path(tmp) / "warm", "workers", 1)
        res: dict[str, list[dict]] = {k: [] for k in names}
        for r in range(rounds):
            order = names[r % len(names) :] + names[: r % len(names)]
            for name in order:
                kind, n = CONTENDERS[name]
                out = child(spec, Path(tmp) / f"{r}-{kind}{n}", kind, n)
                res[name].append(out)
                print(
                    f"  round {r + 1}: {name:26s} {out['n']} runs in {out['wall']:6.2f} s "
                    f"(start-up {out['t_ready']:.2f} s, {out['cpu'] / out['t_run']:.2f} cores, "
                    f"load {load_average()})",
                    file=sys.stderr,
                )
    print(f"- load average at end: {load_average()}")
    print()
    med = statistics.median
    print(
        "| executor | wall s | start-up s | start-up CPU s (tree / parent) | runs/s end to end "
        "| runs/s after start-up | cores it got | runs per CPU-s (process tree) "
        "| runs per CPU-s (the runs) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in names:
        rs = res[name]
        print(
            f"| {name} | {med(x['wall'] for x in rs):.2f} | {med(x['t_ready'] for x in rs):.2f} "
            f"| {med(x['cpu_ready'] for x in rs):.2f} / {med(x['parent_cpu_ready'] for x in rs):.2f} "
            f"| {med(x['n'] / x['wall'] for x in rs):.1f} "
            f"| {med(x['n'] / x['t_run'] for x in rs):.1f} "
            f"| {med(x['tree_cpu'] / x['wall'] for x in rs):.2f} "
            f"| {med(x['n'] / x['tree_cpu'] for x in rs):.1f} "
            f"| {med(x['n'] / x['cpu'] for x in rs):.1f} |"
        )
    print()
    print(
        '(medians over the rounds; "start-up": from the process start until the executor is up '
        "and warm; its CPU: of the whole process tree (parent, servers, workers) and of the parent "
        'alone; "cores it got": CPU time of the contender\'s whole process tree over its wall time)'
    )
    print()

    def ratio_line(a: str, b: str, target: float) -> None:
        if a not in res or b not in res:
            return
        pairs = list(zip(res[a], res[b], strict=True))
        e2e = [y["wall"] / x["wall"] for x, y in pairs]
        run = [y["t_run"] / x["t_run"] for x, y in pairs]
        eff = [(x["n"] / x["tree_cpu"]) / (y["n"] / y["tree_cpu"]) for x, y in pairs]
        verdict = "MET" if med(e2e) >= target else "MISSED"
        print(
            f"- RATIO {a} / {b}: {med(e2e):.2f} end to end on {pairs[0][0]['n']} runs (target >= "
            f"{target}: {verdict} here, load {load_average()}); rounds {min(e2e):.2f}-{max(e2e):.2f}; "
            f"{med(run):.2f} after start-up (rounds {min(run):.2f}-{max(run):.2f}); "
            f"runs per CPU-second {med(eff):.2f} (rounds {min(eff):.2f}-{max(eff):.2f})"
        )

    ratio_line("process pool (workers=2)", "in-process (workers=1)", 1.8)
    ratio_line("Dask LocalCluster(2)", "process pool (workers=2)", 0.9)
    print(
        "  (the targets are end to end on a machine with its cores free; under load a session's "
        "processes share what the scheduler gives the session, so the wall ratios fall towards 1 "
        "while the CPU figures hold)"
    )
    one = res[names[0]]  # in-process: tasks of the spec's task_size (a pool ends in smaller ones)
    size = med(x["size"] for x in one)
    n = one[0]["n"]
    print(
        f"- store: {n} rows of {t_end:g}-s runs = {size / 1e6:.3f} MB -> "
        f"{size * 1e4 / n / 1e6:.2f} MB per 10^4 runs (extrapolated from the in-process store of "
        f"{n} rows; --full measures it; target <= 10 MB)"
    )
    print(
        f"- one run in the in-process sweep: {med(x['cpu'] / x['n'] for x in one) * 1e3:.2f} ms "
        "of CPU (cpu_s: preparation and its share of the compiled call)"
    )
    if not args.full:
        print(
            "- the full 10^4-run measurement: python benchmarks/bench_sweep.py --full (idle machine)"
        )
    return 0


def full(args: argparse.Namespace) -> int:
    header("--full: 10^4 paper-length runs end to end, then the ratios")
    exe = Path(sys.executable).with_name("velscale")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "velscale"]
    with tempfile.TemporaryDirectory(prefix="velscale-bench-full-") as tmp:
        store = Path(tmp) / "store"
        argv = [
            *cmd,
            "sweep",
            str(STUDY),
            "--samples",
            str(args.full_samples),
            "--out",
            str(store),
            "--progress",
            "none",
            "--json",
        ]
        print(
            f"- command: velscale sweep {STUDY.relative_to(HERE)} --samples {args.full_samples} --out STORE "
            "--progress none --json (all CPUs)"
        )
        env = checkout_env(HERE)
        t0 = time.perf_counter()
        out = subprocess.run(argv, check=True, capture_output=True, text=True, cwd=HERE, env=env)
        wall = time.perf_counter() - t0
        summary = json.loads(out.stdout)
        from velscale.sweep import Store

        st = Store(store)
        size = st.size_bytes()
        cpu = sum(st.read().column("cpu_s").to_pylist())
    n = summary["n_done"]
    print(f"- load average after it: {load_average()}")
    print()
    print(
        f"- {n} runs of 50 s on {summary['n_workers']} workers ({summary['executor']}): "
        f"{wall:.1f} s end to end = {n / wall:.1f} runs/s; {wall * 1e4 / n:.1f} s per 10^4 runs "
        "(target <= 120 s)"
    )
    print(f"- statuses: {summary['status_counts']}")
    print(f"- the runs' CPU time: {cpu:.1f} s ({n / cpu:.1f} runs per CPU-second of the runs)")
    print(f"- store: {size / 1e6:.2f} MB for {n} rows, measured (target <= 10 MB per 10^4 runs)")
    print()
    args.runs, args.rounds = args.runs or 1500, args.rounds or 3
    return ratios(args)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="CI smoke: short horizons, no Dask")
    ap.add_argument("--full", action="store_true", help="the 10^4-run measurement (idle machine)")
    ap.add_argument("--runs", type=int, default=None, help="runs per contender (default 1500)")
    ap.add_argument("--rounds", type=int, default=None, help="interleaved rounds (default 3)")
    ap.add_argument(
        "--task-size", type=int, default=None, help="runs per task (default 50; --quick: 4)"
    )
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask LocalCluster")
    ap.add_argument(
        "--full-samples",
        type=int,
        default=3334,
        help="setups of the --full sweep (default 3334: 10 002 runs)",
    )
    args = ap.parse_args(argv)
    args.task_size = args.task_size or (4 if args.quick else 50)
    return full(args) if args.full else ratios(args)


if __name__ == "__main__":
    raise SystemExit(main())
