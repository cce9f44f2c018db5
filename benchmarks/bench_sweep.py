"""Benchmark of sweeps (issue 10 targets): executors side by side, and the full 10⁴-run measurement.

Two modes.

**Ratios** (default). The same spec — paper-length 50-s runs of the §4 study, methods I, II and
saturation, initial pose, net weight and gains drawn as in ``examples/sweeps/beyond_the_paper.toml`` —
is run end to end by each contender, every one in a fresh child process (``python -c``, this
interpreter) into a fresh store, so that each pays its own start-up (importing velscale, starting its
workers, loading the compiled kernels) exactly as ``velscale sweep`` does:

* ``workers=1`` (in-process), ``workers=2`` (local process pool), ``dask_local=2`` (Dask LocalCluster);
* in interleaved rounds, the order rotated every round (ABC, BCA, CAB, …), so that a neighbour's load
  on this shared machine falls on every contender alike; the ratios pool / in-process and
  Dask / pool are taken *within* each round and their median (and range) reported;
* per contender: the child's wall time (process start to exit), the start-up (until the executor is
  up and warm), runs/s after start-up, the cores it got (the runs' CPU time over the wall time after
  start-up) and runs per CPU-second (its own overhead, whatever the load);
* the store size of those paper-length rows, scaled to 10⁴ rows (an extrapolation; say so).

**Full** (``--full``): the 10⁴-run target measured, not extrapolated: ``velscale sweep
examples/sweeps/beyond_the_paper.toml --samples 3334`` (10 002 runs of 50 s, metrics only, all CPUs)
as one process into a fresh store — the wall time, runs/s, the store's size — then the ratios above
on 1500 runs in 2 rounds (start-up is then a few per cent of each contender's time, as in a real
study). Run it on an idle machine: ≈ 3-4 min there.

On a shared machine the wall-clock ratios measure the neighbours as much as the executors: Linux
groups the processes of a session for the scheduler (autogroup), so a session's two workers share
what one would get while other sessions are busy. The runs per CPU-second of each contender's whole
process tree (its own overhead: start-up, pickling, store writes, the scheduler) do not depend on the
load; their ratio bounds what the wall-clock ratio can reach on free cores.

Targets (issue 10): 10⁴ paper-length runs ≤ 120 s on 2 cores; 2 workers ≥ 1.8× one; Dask ≥ 0.9× the
pool; store of 10⁴ runs ≤ 10 MB. Timings only; nothing here gates CI.

Usage::

    python benchmarks/bench_sweep.py [--runs N] [--rounds R] [--no-dask]   # ratios (default 600 x 3)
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

#: One contender in a child process: argv = spec file, store, executor, n; prints one JSON line.
CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from velscale.sweep import Store, parse_spec, run_sweep
spec_path, store, kind, n = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
with open(spec_path, encoding="utf-8") as fh:
    spec = parse_spec(json.load(fh))
t_import = time.perf_counter() - t0
ready = []
def progress(event, k, total):
    if event == "start":
        ready.append(time.perf_counter())
kw = {"workers": n} if kind == "workers" else {"dask_local": n}
s = run_sweep(spec, store, progress=progress, **kw)
t_end = time.perf_counter()
cpu = sum(Store(store).read().column("cpu_s").to_pylist())
import psutil  # a dependency of distributed
def tree_cpu(p):  # the process, its reaped children, and (recursively) its live ones
    t = p.cpu_times()
    return t.user + t.system + t.children_user + t.children_system
me = psutil.Process()
tree = tree_cpu(me) + sum(tree_cpu(c) for c in me.children(recursive=True))
print(json.dumps({"n": s.n_done, "t_import": t_import, "t_ready": ready[0] - t0,
                  "t_run": t_end - ready[0], "t_total": t_end - t0, "cpu": cpu, "tree_cpu": tree,
                  "size": Store(store).size_bytes(), "status": s.status_counts}))
"""

CONTENDERS = {
    "in-process (workers=1)": ("workers", 1),
    "process pool (workers=2)": ("workers", 2),
    "Dask LocalCluster(2)": ("dask", 2),
}


def study_spec(path: Path, n_runs: int, t_end: float, task_size: int) -> Path:
    """The study's spec with ⌈n_runs / 3⌉ samples, horizon `t_end` and `task_size`, as JSON in
    `path` (the child parses it with `velscale.sweep.parse_spec`)."""
    import tomllib

    doc = tomllib.loads(STUDY.read_text(encoding="utf-8"))
    doc.update(
        name="bench",
        samples=max(1, -(-n_runs // 3)),
        task_size=task_size,
        windows=[[5.0, t_end], [min(30.0, t_end / 2), t_end]],
        scenario={"base": doc["scenario"], "time": {"t_end": t_end}},
    )
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def child(spec: Path, store: Path, kind: str, n: int) -> dict:
    """Run one contender in a fresh process; its JSON figures plus the wall time seen from here."""
    t0 = time.perf_counter()
    out = run_in(HERE, ["-c", CHILD, str(spec), str(store), kind, str(n)])
    res = json.loads(out.strip().splitlines()[-1])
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
    n_runs = args.runs or (24 if quick else 600)
    rounds = args.rounds or (1 if quick else 3)
    t_end = 6.0 if quick else 50.0
    names = [k for k in CONTENDERS if not (k.startswith("Dask") and (args.no_dask or quick))]
    header("ratios" + (", --quick" if quick else ""))
    with tempfile.TemporaryDirectory(prefix="velscale-bench-sweep-") as tmp:
        spec = study_spec(Path(tmp) / "spec.json", n_runs, t_end, args.task_size)
        n_actual = 3 * max(1, -(-n_runs // 3))
        print(
            f"- spec: {n_actual} runs of {t_end:g} s (the study's draws, tau_s = 0.01 s, RK4 x 5), "
            f"task_size {args.task_size}; {rounds} round(s), each contender a fresh process "
            "into a fresh store, the order rotated every round"
        )
        print()
        # fill the Numba cache once (a first compile must not land on one contender)
        child(study_spec(Path(tmp) / "warm.json", 3, 6.0, 3), Path(tmp) / "warm", "workers", 1)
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
        "| executor | wall s | start-up s | runs/s end to end | runs/s after start-up "
        "| cores it got | runs per CPU-s (process tree) | runs per CPU-s (the runs) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in names:
        rs = res[name]
        print(
            f"| {name} | {med(x['wall'] for x in rs):.2f} | {med(x['t_ready'] for x in rs):.2f} "
            f"| {med(x['n'] / x['wall'] for x in rs):.1f} "
            f"| {med(x['n'] / x['t_run'] for x in rs):.1f} "
            f"| {med(x['tree_cpu'] / x['wall'] for x in rs):.2f} "
            f"| {med(x['n'] / x['tree_cpu'] for x in rs):.1f} "
            f"| {med(x['n'] / x['cpu'] for x in rs):.1f} |"
        )
    print()
    print(
        '(medians over the rounds; "cores it got": CPU time of the contender\'s whole process '
        "tree over its wall time)"
    )
    print()

    def ratio_line(a: str, b: str, target: float) -> None:
        if a not in res or b not in res:
            return
        pairs = list(zip(res[a], res[b], strict=True))
        e2e = [y["wall"] / x["wall"] for x, y in pairs]
        run = [y["t_run"] / x["t_run"] for x, y in pairs]
        eff = [(x["n"] / x["tree_cpu"]) / (y["n"] / y["tree_cpu"]) for x, y in pairs]
        print(
            f"- {a} / {b}: {med(e2e):.2f} end to end (rounds {min(e2e):.2f}-{max(e2e):.2f}), "
            f"{med(run):.2f} after start-up (rounds {min(run):.2f}-{max(run):.2f}); "
            f"runs per CPU-second {med(eff):.2f} (rounds {min(eff):.2f}-{max(eff):.2f}); "
            f"target >= {target} (end to end, on a machine with the cores free)"
        )

    ratio_line("process pool (workers=2)", "in-process (workers=1)", 1.8)
    ratio_line("Dask LocalCluster(2)", "process pool (workers=2)", 0.9)
    pool = res[names[1]] if len(names) > 1 else res[names[0]]
    size = med(x["size"] for x in pool)
    n = pool[0]["n"]
    print(
        f"- store: {n} rows of {t_end:g}-s runs = {size / 1e6:.3f} MB -> "
        f"{size * 1e4 / n / 1e6:.2f} MB per 10^4 runs (extrapolated from {n} rows; target <= 10 MB)"
    )
    one = res[names[0]]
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
    args.runs, args.rounds = args.runs or 1500, args.rounds or 2
    return ratios(args)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="CI smoke: short horizons, no Dask")
    ap.add_argument("--full", action="store_true", help="the 10^4-run measurement (idle machine)")
    ap.add_argument("--runs", type=int, default=None, help="runs per contender (default 600)")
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
