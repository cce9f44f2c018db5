"""Benchmark of sweeps (issue 10 targets), side by side in one process.

Measures, on this machine, the same spec (paper-length 50-s runs of the §4 study, methods I, II and
saturation, initial position and ω_o drawn from seeded distributions) run end to end by `run_sweep`
into a fresh store with each executor, in interleaved rounds:

* in-process (``workers=1``), a local process pool with 2 workers, a Dask ``LocalCluster(2)``;
  runs/s (median over the rounds), the ratios pool / in-process and Dask / pool, and the time 10⁴
  runs would take at the pool's rate (extrapolated from the measured count: say so when quoting it);
* how many cores each executor actually got (the runs' CPU time, column ``cpu_s``, over the wall
  time after start-up) and its runs per CPU-second — on a shared machine the wall-clock ratios
  measure the neighbours as much as the executors; per CPU-second, the executors' own overhead shows;
* the same three executors kept alive and taking turns on the same runs (``warm_alternated``): the
  fairest side-by-side ratio on a shared machine, since start-up is excluded and a neighbour's load
  hits every contender alike;
* the time one run takes inside a sweep (``wall_s`` column, median) beside a bare ``simulate()`` of
  the paper scenario (the sweep's own overhead per run: metrics, the row, the store);
* the store size per 10⁴ runs: measured on a store of ``--store-runs`` short runs (real rows with
  real varied values; only the horizon is short, which does not change the row size) and scaled to
  10⁴ rows (an extrapolation when ``--store-runs`` < 10⁴).

Targets (issue 10): 10⁴ paper-length runs ≤ 120 s on 2 cores; 2 workers ≥ 1.8× one; Dask ≥ 0.9× the
pool; store of 10⁴ runs ≤ 10 MB. On a shared machine the absolute numbers drift; the ratios are
measured side by side.

Usage: ``python benchmarks/bench_sweep.py [--quick] [--runs N] [--rounds R] [--store-runs N]``
(``--quick``: CI smoke, 6-s horizons, few runs, one round). Timings only; nothing here gates CI.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import velscale
from velscale.sim import paper_simulation, simulate
from velscale.sweep import Store, make_tasks, parse_spec, run_sweep
from velscale.sweep.executors import DaskExecutor, InProcess, ProcessPool


def make_spec(n_setups: int, t_end: float, t_start: float = 5.0, seed: int = 1) -> object:
    """A spec of `n_setups` × 3 methods over the paper scenario with horizon `t_end`."""
    windows = [[t_start, t_end], [t_start + (t_end - t_start) * 5 / 9, t_end]]
    return parse_spec({
        "name": "bench",
        "scenario": {"base": "paper-simulation", "time": {"t_end": t_end},
                     "controller": {"t_start": t_start}},
        "methods": ["I", "II", "saturation"],
        "windows": windows,
        "samples": n_setups,
        "seed": seed,
        "task_size": 20,
        "vary": [
            {"path": "eta0[0]", "dist": "uniform", "low": -8.0, "high": -4.0},
            {"path": "eta0[1]", "dist": "uniform", "low": -8.0, "high": -4.0},
            {"path": "adr_gains.omega_o", "dist": "log-uniform", "low": 20.0, "high": 35.0},
        ],
    })  # fmt: skip


def timed_sweep(spec: object, store: Path, **kw: object) -> tuple[float, float, int]:
    """(end-to-end seconds, seconds of the executor start-up, runs done)."""
    ready: list[float] = []

    def progress(event: str, n: int, total: int) -> None:
        if event == "start":  # sent once the workers are up and warm
            ready.append(time.perf_counter())

    t0 = time.perf_counter()
    s = run_sweep(spec, store, progress=progress, **kw)  # type: ignore[arg-type]
    return time.perf_counter() - t0, ready[0] - t0, s.n_done


def warm_alternated(spec: object, tmp: Path, rounds: int) -> dict[str, list[float]]:
    """Runs/s of each executor kept alive across `rounds`, taking turns on the same tasks, each turn
    writing a fresh store (start-up excluded; neighbours on a shared machine hit all alike)."""
    tasks = make_tasks(spec, spec.runs())  # type: ignore[arg-type]
    n = sum(len(t["runs"]) for t in tasks)
    makers = {"in-process (workers=1)": InProcess, "process pool (workers=2)": lambda: ProcessPool(2),
              "Dask LocalCluster(2)": lambda: DaskExecutor(n_local=2)}  # fmt: skip
    executors = {name: make() for name, make in makers.items()}
    out: dict[str, list[float]] = {name: [] for name in executors}
    try:
        for r in range(rounds):
            for name, ex in executors.items():
                st = Store(tmp / f"warm-{r}-{len(out[name])}-{name.split()[0]}")
                st.create(spec, n)  # type: ignore[arg-type]
                schema = st.schema()
                t0 = time.perf_counter()
                ex.run(tasks, lambda res, st=st, schema=schema: st.write_part(
                    res["task_id"], res["rows"], res["traces"], schema=schema))  # fmt: skip
                out[name].append(n / (time.perf_counter() - t0))
                print(
                    f"  warm round {r + 1}: {name:28s} {out[name][-1]:6.1f} runs/s", file=sys.stderr
                )
    finally:
        for ex in executors.values():
            ex.close()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="CI smoke run (short horizons, one round)")
    ap.add_argument("--runs", type=int, default=None, help="runs per contender and round")
    ap.add_argument("--rounds", type=int, default=None)
    ap.add_argument("--store-runs", type=int, default=None,
                    help="runs of the store-size measurement (default 10000; quick: 300)")  # fmt: skip
    args = ap.parse_args(argv)
    quick = args.quick
    n_runs = args.runs or (24 if quick else 240)
    rounds = args.rounds or (1 if quick else 2)
    t_end = 6.0 if quick else 50.0
    store_runs = args.store_runs or (300 if quick else 10_000)
    setups = max(1, n_runs // 3)

    print("# bench_sweep" + (" (--quick)" if quick else ""))
    print(f"- machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} CPUs "
          f"({len(os.sched_getaffinity(0))} usable), {platform.system()} {platform.release()}")  # fmt: skip
    import dask
    import pyarrow

    print(f"- python {platform.python_version()}, numpy {np.__version__}, pyarrow "
          f"{pyarrow.__version__}, dask {dask.__version__}, velscale {velscale.__version__}")  # fmt: skip
    print(f"- load average at start (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())}"
          " (the machine is shared: other processes take CPU from the workers)")  # fmt: skip
    print(f"- spec: {setups} setups x 3 methods = {3 * setups} runs of {t_end:g} s "
          f"(tau_s = 0.01 s, RK4 x 5), {rounds} round(s), each contender into a fresh store")  # fmt: skip
    print()

    # warm the Numba cache in this process, time one bare run
    sc = paper_simulation("I", t_end=t_end)
    simulate(sc)
    bare = []
    for _ in range(5 if quick else 15):
        t0 = time.perf_counter()
        simulate(sc)
        bare.append(time.perf_counter() - t0)

    contenders = {
        "in-process (workers=1)": {"workers": 1},
        "process pool (workers=2)": {"workers": 2},
        "Dask LocalCluster(2)": {"dask_local": 2},
    }
    rates: dict[str, list[float]] = {k: [] for k in contenders}
    steady: dict[str, list[float]] = {k: [] for k in contenders}
    startup: dict[str, list[float]] = {k: [] for k in contenders}
    cores: dict[str, list[float]] = {k: [] for k in contenders}
    per_cpu: dict[str, list[float]] = {k: [] for k in contenders}
    per_run: list[float] = []
    with tempfile.TemporaryDirectory(prefix="velscale-bench-sweep-") as tmp:
        for r in range(rounds):
            spec = make_spec(setups, t_end, seed=100 + r)
            for name, kw in contenders.items():
                store = Path(tmp) / f"{r}-{len(rates[name])}-{kw}".replace(" ", "")
                wall, up, n = timed_sweep(spec, store, **kw)
                rates[name].append(n / wall)
                steady[name].append(n / (wall - up))
                startup[name].append(up)
                cpu = sum(Store(store).read().column("cpu_s").to_pylist())
                cores[name].append(cpu / (wall - up))
                per_cpu[name].append(n / cpu)
                if name.startswith("in-process"):
                    per_run += Store(store).read().column("wall_s").to_pylist()
                print(f"  round {r + 1}: {name:28s} {n} runs in {wall:6.2f} s = {n / wall:6.1f} runs/s"
                      f" (start-up {up:.2f} s, {cores[name][-1]:.2f} cores used)",
                      file=sys.stderr)  # fmt: skip

        warm = {} if quick else warm_alternated(make_spec(setups, t_end, seed=99), Path(tmp), 4)

        # store size: real rows of short runs, scaled to 10^4 rows
        spec = make_spec(max(1, -(-store_runs // 3)), 5.5, seed=7)
        st = Path(tmp) / "size"
        wall_size, _, n_size = timed_sweep(spec, st, workers=2)
        size = Store(st).size_bytes()
        n_parts = len(Store(st).parts())

    print(f"- load average at end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print()
    med = {k: statistics.median(v) for k, v in rates.items()}
    sme = {k: statistics.median(v) for k, v in steady.items()}
    one, pool, dk = (med[k] for k in contenders)
    s_one, s_pool, s_dk = (sme[k] for k in contenders)
    print("| executor | runs/s end to end | / in-process | start-up s | runs/s after start-up "
          "| / in-process | 10⁴ runs (extrapolated) |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name in contenders:
        up = statistics.median(startup[name])
        print(f"| {name} | {med[name]:.1f} | {med[name] / one:.2f} | {up:.2f} | {sme[name]:.1f} | "
              f"{sme[name] / s_one:.2f} | {up + 1e4 / sme[name]:.0f} s |")  # fmt: skip
    print()
    print(
        "| executor | cores it got (CPU of the runs / wall) | runs per CPU-second | / in-process |"
    )
    print("|---|---:|---:|---:|")
    pc_one = statistics.median(per_cpu["in-process (workers=1)"])
    for name in contenders:
        pc = statistics.median(per_cpu[name])
        print(f"| {name} | {statistics.median(cores[name]):.2f} | {pc:.1f} | {pc / pc_one:.2f} |")
    print()
    if warm:
        wm = {k: statistics.median(v) for k, v in warm.items()}
        w_one, w_pool, w_dk = (wm[k] for k in contenders)
        n_rounds = len(next(iter(warm.values())))
        print(f"Warm executors taking turns on the same {3 * setups} runs ({n_rounds} rounds, "
              "start-up excluded, each turn into a fresh store):")  # fmt: skip
        print()
        print("| executor | runs/s (median) | / in-process | / process pool |")
        print("|---|---:|---:|---:|")
        for name in contenders:
            print(f"| {name} | {wm[name]:.1f} | {wm[name] / w_one:.2f} | {wm[name] / w_pool:.2f} |")
        print()
        print(f"- warm: pool (2) / in-process {w_pool / w_one:.2f} (target >= 1.8); Dask / pool "
              f"{w_dk / w_pool:.2f} (target >= 0.9)")  # fmt: skip
    else:
        print("(warm executors taking turns: skipped with --quick)")
        print()
    print(f"- pool (2) / in-process: {pool / one:.2f} end to end, {s_pool / s_one:.2f} after start-up "
          "(target >= 1.8)")  # fmt: skip
    print(f"- Dask LocalCluster(2) / pool (2): {dk / pool:.2f} end to end, {s_dk / s_pool:.2f} after "
          "start-up (target >= 0.9)")  # fmt: skip
    print(f"- 10^4 runs of {t_end:g} s on the pool: "
          f"{statistics.median(startup['process pool (workers=2)']) + 1e4 / s_pool:.0f} s, "
          f"extrapolated from {rounds} x {3 * setups} measured runs (target <= 120 s for 50-s runs)")  # fmt: skip
    print(f"- one run inside a sweep (wall_s, median): {statistics.median(per_run) * 1e3:.2f} ms; "
          f"bare simulate() of the same horizon: {statistics.median(bare) * 1e3:.2f} ms")  # fmt: skip
    scaled = size * 1e4 / n_size
    how = "measured" if n_size >= 10_000 else f"extrapolated from {n_size} rows"
    print(f"- store: {n_size} rows in {n_parts} Parquet parts = {size / 1e6:.3f} MB -> "
          f"{scaled / 1e6:.2f} MB per 10^4 runs ({how}; target <= 10 MB); that sweep of "
          f"5.5-s runs took {wall_size:.1f} s on 2 workers")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
