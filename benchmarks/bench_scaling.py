"""Benchmark of the scaling block: the paper's Table 2 done properly, side by side in one process.

Per method, 10 000 calls on prepared, seeded samples (a 4-vector command, a previous output inside
D_ν, a varying dt around 10 ms), each call timed on its own with ``perf_counter_ns``, the contenders
interleaved in ten rounds so that load from other processes hits all of them alike; reports mean,
std, median, p99 and worst in µs and the ratio of medians to method I. Then a batch of 10⁶ vehicles
through ``scale_method_one`` / ``scale_method_two`` against one ``np.clip`` over the same array, with
the peak extra memory of each (tracemalloc). Prints a markdown table and the machine and versions.

Run: ``.venv/bin/python benchmarks/bench_scaling.py`` (``make bench``); ``--quick`` for a smoke run;
``--base /tmp/base/src`` adds the same contenders from another checkout (e.g. ``git worktree add
/tmp/base 4b737ff``), imported side by side in this process and interleaved with these, and prints the
ratios (how a refactor proves its speed).
Timings on a shared machine drift; compare the ratios, which are measured in the same process.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import math
import os
import platform
import sys
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np

from velscale.scaling import (
    ScalingLimits,
    VelocityScaler,
    scale_method_one,
    scale_method_two,
    scale_method_two_qp,
    scale_saturation,
)

LIMITS = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=[1.0, 2.0, 2.0, 2.0])
#: LIMITS with an asymmetric box, a deceleration limit and a norm group on the angular rates
RICH_ARGS: dict[str, Any] = dict(
    nu_max=LIMITS.nu_max, a_max=LIMITS.a_max, nu_min=[-0.8, -0.5, -0.4, -0.5],
    a_decel=[1.5, 2.5, 2.5, 2.5], groups=[{"axes": ["p", "q", "r"], "nu_max": 0.6, "a_max": 2.5}],
)  # fmt: skip
RICH = ScalingLimits(**RICH_ARGS)
RICH_NAME = "VelocityScaler.step, method I, asym + decel + group"
NUMBA_NAME = "VelocityScaler.step, method I, Numba call path (no C shim)"


def step_path() -> str:
    """Which call path `VelocityScaler.step` takes here (what the step rows time)."""
    from velscale.scaling import _entries

    if _entries.c_step() is not None:
        return "the C extension velscale.scaling._cstep (a new record and output array per call)"
    why = f"{_entries.NO_C_STEP_ENV} set" if os.environ.get(_entries.NO_C_STEP_ENV) else "not built"
    return f"Numba's dispatch of scaler_fast (C extension {why}; a new record and array per call)"


def _optional(name: str) -> Any:
    try:
        return __import__(name)
    except ImportError:
        return None


def load_other(src: str) -> Any:
    """`velscale.scaling` of another checkout's `src` folder, imported beside this one."""
    mine = {k: v for k, v in sys.modules.items() if k == "velscale" or k.startswith("velscale.")}
    for k in mine:
        del sys.modules[k]
    sys.path.insert(0, src)
    try:
        other = importlib.import_module("velscale.scaling")
        # one process holds one module per name: bind the other checkout's C step (its own
        # `velscale.scaling._cstep`, a separate shared object when built there) while its modules
        # are the ones imported, else its lazy import would later find this checkout's
        entries = importlib.import_module("velscale.scaling._entries")
        if hasattr(entries, "c_step"):
            entries.c_step()
        return other
    finally:
        sys.path.remove(src)
        for k in [k for k in sys.modules if k == "velscale" or k.startswith("velscale.")]:
            del sys.modules[k]
        sys.modules.update(mine)


def base_cases(s: dict[str, Any], other: Any) -> dict[str, Callable[[int], Any]]:
    """The pure laws and the block of the other checkout, on the same samples."""
    c, prev, dt, t = s["c"], s["prev"], s["dt"], s["t"]
    lim = other.ScalingLimits(LIMITS.nu_max, LIMITS.a_max)
    b1, b2 = other.VelocityScaler(lim, "I"), other.VelocityScaler(lim, "II")
    RESETS["base: VelocityScaler.step, method I"] = lambda: b1.reset(0.0)
    RESETS["base: VelocityScaler.step, method II"] = lambda: b2.reset(0.0)
    b3 = other.VelocityScaler(other.ScalingLimits(**RICH_ARGS), "I")
    RESETS["base: " + RICH_NAME] = lambda: b3.reset(0.0)
    return {
        "base: method I (scale_method_one)": lambda k: other.scale_method_one(
            c[k], prev[k], lim, dt[k]
        ),
        "base: method II closed form (scale_method_two)": lambda k: other.scale_method_two(
            c[k], prev[k], lim, dt[k]
        ),
        "base: VelocityScaler.step, method I": lambda k: b1.step(t[k], c[k]),
        "base: VelocityScaler.step, method II": lambda k: b2.step(t[k], c[k]),
        "base: " + RICH_NAME: lambda k: b3.step(t[k], c[k]),
    }


def samples(n: int, seed: int = 0) -> dict[str, Any]:
    """Seeded inputs: about half the commands leave D_ν, most steps hit the rate limit."""
    rng = np.random.default_rng(seed)
    m = LIMITS.nu_max
    c = rng.normal(scale=1.2, size=(n, 4)) * m
    prev = rng.uniform(-1.0, 1.0, size=(n, 4)) * m
    dt = rng.uniform(0.008, 0.012, n)
    return {
        "c": [np.ascontiguousarray(row) for row in c],
        "prev": [np.ascontiguousarray(row) for row in prev],
        "dt": [float(d) for d in dt],
        "t": [float(v) for v in np.cumsum(dt)],
        "C": c,
        "P": prev,
        "D": dt,
    }


RESETS: dict[str, Callable[[], None]] = {}


def timed(
    fn: Callable[[int], Any], n: int, warmup: int = 300, reset: Callable[[], None] | None = None
) -> np.ndarray:
    """Per-call times in µs of ``fn(k)`` for k = 0..n-1 (after `warmup` untimed calls and `reset`)."""
    return timed_interleaved({"f": (fn, reset)}, n, rounds=1, warmup=warmup)["f"]


def timed_interleaved(
    cases: dict[str, tuple[Callable[[int], Any], Callable[[], None] | None]],
    n: int,
    rounds: int = 10,
    warmup: int = 300,
) -> dict[str, np.ndarray]:
    """Per-call times in µs of every case, measured in `rounds` interleaved slices of n/rounds calls.

    Interleaving spreads a burst of load from other processes over all contenders instead of
    penalising whichever ran at that moment, so the ratios stay fair on a shared machine. The sample
    index k runs 0..n-1 across the rounds (time keeps increasing for the stateful block).
    """
    for fn, reset in cases.values():
        for k in range(min(warmup, n)):
            fn(k)
        if reset is not None:
            reset()
    out = {name: np.empty(n) for name in cases}
    clock = time.perf_counter_ns
    bounds = np.linspace(0, n, rounds + 1).astype(int)
    gc.disable()
    try:
        for r in range(rounds):
            for name, (fn, _reset) in cases.items():
                buf = out[name]
                for k in range(bounds[r], bounds[r + 1]):
                    t0 = clock()
                    fn(k)
                    buf[k] = clock() - t0
    finally:
        gc.enable()
    return {name: v / 1e3 for name, v in out.items()}


def per_call_cases(s: dict[str, Any]) -> dict[str, Callable[[int], Any]]:
    """name -> fn(k) for every per-call contender available here."""
    c, prev, dt, t = s["c"], s["prev"], s["dt"], s["t"]
    lim = LIMITS
    cases: dict[str, Callable[[int], Any]] = {
        "method I (scale_method_one)": lambda k: scale_method_one(c[k], prev[k], lim, dt[k]),
        "method II closed form (scale_method_two)": lambda k: scale_method_two(
            c[k], prev[k], lim, dt[k]
        ),
        "saturation (scale_saturation)": lambda k: scale_saturation(c[k], prev[k], lim, dt[k]),
    }
    cl, pl = [x.tolist() for x in c], [x.tolist() for x in prev]  # lists: not the fast path
    cases["method I, lists in (the general path)"] = lambda k: scale_method_one(
        cl[k], pl[k], lim, dt[k]
    )
    b1 = VelocityScaler(lim, "I")
    b2 = VelocityScaler(lim, "II")
    cases["VelocityScaler.step, method I"] = lambda k: b1.step(t[k], c[k])
    cases["VelocityScaler.step, method II"] = lambda k: b2.step(t[k], c[k])
    RESETS["VelocityScaler.step, method I"] = lambda: b1.reset(0.0)
    RESETS["VelocityScaler.step, method II"] = lambda: b2.reset(0.0)
    if b1._cstep is not None:  # the same block on the Numba call path (what the C shim replaces)
        b4 = VelocityScaler(lim, "I")
        b4._cstep = None
        cases[NUMBA_NAME] = lambda k: b4.step(t[k], c[k])
        RESETS[NUMBA_NAME] = lambda: b4.reset(0.0)
    # issue 8: asymmetric box, deceleration limit and one norm group (the general kernel)
    b3 = VelocityScaler(RICH, "I")
    cases[RICH_NAME] = lambda k: b3.step(t[k], c[k])
    RESETS[RICH_NAME] = lambda: b3.reset(0.0)

    daqp = _optional("daqp")
    n = len(c)
    m = lim.nu_max
    star = [1.0 / max(1.0, float(np.max(np.abs(x) / m))) * x for x in c]
    width = [lim.a_max * d for d in dt]
    if daqp is not None:
        H = np.eye(4)
        A = np.eye(4)
        f = [-x for x in star]
        bu = [np.concatenate([m, prev[k] + width[k]]) for k in range(n)]
        bl = [np.concatenate([-m, prev[k] - width[k]]) for k in range(n)]
        cases["method II via DAQP (daqp.solve, bounds precomputed)"] = lambda k: daqp.solve(
            H, f[k], A, bu[k], bl[k]
        )
        cases["method II via DAQP (scale_method_two_qp wrapper)"] = lambda k: scale_method_two_qp(
            c[k], prev[k], lim, dt[k]
        )
    quadprog = _optional("quadprog")
    if quadprog is not None:
        G = np.eye(4)
        Cm = np.hstack([np.eye(4), -np.eye(4), np.eye(4), -np.eye(4)])  # Cᵀx ≥ b
        bq = [np.concatenate([-m, -m, prev[k] - width[k], -(prev[k] + width[k])]) for k in range(n)]
        cases["method II via quadprog (solve_qp, bounds precomputed)"] = lambda k: (
            quadprog.solve_qp(G, star[k], Cm, bq[k], 0)
        )
    ruckig = _optional("ruckig")
    if ruckig is not None:
        otg = ruckig.Ruckig(4, 0.01)
        out = ruckig.OutputParameter(4)
        inputs = []
        for k in range(n):
            inp = ruckig.InputParameter(4)
            inp.control_interface = ruckig.ControlInterface.Velocity
            inp.synchronization = ruckig.Synchronization.Phase
            inp.current_velocity = list(prev[k])
            inp.current_acceleration = [0.0] * 4
            inp.target_velocity = list(star[k])
            inp.target_acceleration = [0.0] * 4
            inp.max_velocity = [1e9] * 4
            inp.max_acceleration = list(lim.a_max)
            inp.max_jerk = [math.inf] * 4
            inputs.append(inp)
        cases["Ruckig velocity update (otg.update, input prepared)"] = lambda k: otg.update(
            inputs[k], out
        )

        def ruckig_step(k: int) -> None:  # what a stateful loop does each sample
            otg.update(inputs[k], out)
            out.pass_to_input(inputs[k])

        cases["Ruckig velocity update + out.pass_to_input (input prepared)"] = ruckig_step
    return cases


PER_ROW_DT = "scale_method_one(C, P, limits, D), D = one dt per row (the row loop)"


def batch_case(
    n: int, repeat: int, other: Any = None, row_loop: bool = True
) -> list[tuple[str, float, float]]:
    """(name, median ms, peak extra memory / input bytes) for the batch contenders (`row_loop`: also
    one dt per row, whose row loop is one more compile on a cold cache: not in ``--quick``)."""
    rng = np.random.default_rng(1)
    C = rng.normal(scale=1.2, size=(n, 4)) * LIMITS.nu_max
    P = rng.uniform(-1.0, 1.0, size=(n, 4)) * LIMITS.nu_max
    m = LIMITS.nu_max
    D = np.full(n, 0.01)
    contenders: list[tuple[str, Callable[[], Any]]] = [
        ("np.clip(C, -nu_max, nu_max), per-axis bounds (the same job)", lambda: np.clip(C, -m, m)),
        ("np.clip(C, -1.0, 1.0), scalar bounds (fastest clip)", lambda: np.clip(C, -1.0, 1.0)),
        ("scale_method_one(C, P, limits, 0.01)", lambda: scale_method_one(C, P, LIMITS, 0.01)),
        ("scale_method_two(C, P, limits, 0.01)", lambda: scale_method_two(C, P, LIMITS, 0.01)),
    ]
    if row_loop:  # one dt per row: the row loop around the row kernels, not the flat loop
        contenders.append((PER_ROW_DT, lambda: scale_method_one(C, P, LIMITS, D)))
    if other is not None:
        lim = other.ScalingLimits(LIMITS.nu_max, LIMITS.a_max)
        contenders += [
            ("base: scale_method_one(C, P, limits, 0.01)", lambda: other.scale_method_one(C, P, lim, 0.01)),
            ("base: scale_method_two(C, P, limits, 0.01)", lambda: other.scale_method_two(C, P, lim, 0.01)),
        ]  # fmt: skip
        if row_loop:
            contenders.append(("base: " + PER_ROW_DT, lambda: other.scale_method_one(C, P, lim, D)))
    for _name, fn in contenders:
        fn()  # compile / warm up
    times: dict[str, list[float]] = {name: [] for name, _ in contenders}
    for _ in range(repeat):  # interleaved, like the per-call table
        for name, fn in contenders:
            t0 = time.perf_counter()
            res = fn()
            times[name].append(time.perf_counter() - t0)
            del res
    rows = []
    for name, fn in contenders:
        tracemalloc.start()
        res = fn()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        del res
        rows.append((name, 1e3 * float(np.median(times[name])), peak / C.nbytes))
    return rows


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import numba

    parts = [
        f"CPU: {cpu} ({os.cpu_count()} logical cores), {platform.system()} {platform.release()}",
        f"Python {platform.python_version()}, NumPy {np.__version__}, Numba {numba.__version__}",
    ]
    for name in ("daqp", "quadprog", "ruckig"):
        mod = _optional(name)
        ver = getattr(mod, "__version__", None) if mod is not None else None
        if mod is not None and ver is None:
            from importlib.metadata import PackageNotFoundError, version

            try:
                ver = version(name)
            except PackageNotFoundError:
                ver = "?"
        parts.append(f"{name}: {ver if mod is not None else 'not installed'}")
    blas = {k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE") if k in os.environ}
    parts.append(f"OpenBLAS overrides: {blas or 'none'}")
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: 1000 calls, 10^5 batch")
    parser.add_argument("--calls", type=int, default=None, help="calls per method (10000)")
    parser.add_argument("--batch", type=int, default=None, help="batch rows (10^6)")
    parser.add_argument("--base", default=None, help="src folder of another checkout to compare")
    args = parser.parse_args(argv)
    other = load_other(args.base) if args.base else None
    calls = args.calls or (1000 if args.quick else 10_000)
    nbatch = args.batch or (100_000 if args.quick else 1_000_000)

    s = samples(calls)
    cases = per_call_cases(s)
    if other is not None:
        cases.update(base_cases(s, other))
    stats: dict[str, dict[str, float]] = {}
    times = timed_interleaved({k: (f, RESETS.get(k)) for k, f in cases.items()}, calls)
    for name, us in times.items():
        stats[name] = {
            "mean": float(us.mean()),
            "std": float(us.std()),
            "median": float(np.median(us)),
            "p99": float(np.percentile(us, 99)),
            "max": float(us.max()),
        }
    base = stats["method I (scale_method_one)"]["median"]
    empty = timed(lambda k: None, calls)

    print(f"## velscale scaling benchmark ({calls} calls per method, one process)\n")
    print(machine())
    print(
        f"timer + call overhead (empty lambda): median {np.median(empty):.3f} µs (not subtracted)\n"
    )
    print(f"VelocityScaler.step call path: {step_path()}\n")
    print("| contender | mean µs | std µs | median µs | p99 µs | worst µs | median / method I |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, st in stats.items():
        print(
            f"| {name} | {st['mean']:.2f} | {st['std']:.2f} | {st['median']:.2f} | "
            f"{st['p99']:.2f} | {st['max']:.1f} | {st['median'] / base:.2f} |"
        )

    rows = batch_case(nbatch, repeat=3 if args.quick else 7, other=other, row_loop=not args.quick)
    clip_ms, clip_scalar_ms = rows[0][1], rows[1][1]
    print(f"\n### batch of {nbatch:,} vehicles × 4 (median of repeats)\n")
    print(
        "| contender | median ms | / np.clip per-axis | / np.clip scalar | peak extra memory / input |"
    )
    print("|---|---:|---:|---:|---:|")
    for name, ms, mem in rows:
        print(f"| {name} | {ms:.2f} | {ms / clip_ms:.2f} | {ms / clip_scalar_ms:.2f} | {mem:.2f} |")

    # targets of issue 2
    med = {k: v["median"] for k, v in stats.items()}
    step1, step2 = med["VelocityScaler.step, method I"], med["VelocityScaler.step, method II"]
    checks = [
        ("VelocityScaler.step median ≤ 3 µs (I, II)", max(step1, step2) <= 3.0,
         f"{step1:.2f}, {step2:.2f} µs"),
        ("pure laws median ≤ 2.5 µs", max(base, med["method II closed form (scale_method_two)"]) <= 2.5,
         f"I {base:.2f}, II {med['method II closed form (scale_method_two)']:.2f} µs"),
        ("method II / method I ≤ 1.2",
         med["method II closed form (scale_method_two)"] / base <= 1.2,
         f"{med['method II closed form (scale_method_two)'] / base:.2f}"),
    ]  # fmt: skip
    notes: list[str] = []
    q = med.get("method II via quadprog (solve_qp, bounds precomputed)")
    if q is not None:
        checks.append(("step(II) ≥ 3× faster than quadprog", q / step2 >= 3.0, f"{q / step2:.1f}×"))
    d = med.get("method II via DAQP (daqp.solve, bounds precomputed)")
    if d is not None:
        checks.append(("step(II) ≥ 1.5× faster than DAQP", d / step2 >= 1.5, f"{d / step2:.1f}×"))
    # issue 8: "a step costs <= 1.5x today's method I step" -- today's is the step before the C
    # shim (the base's, or this checkout's Numba call path); against the C step it is a reading
    vs_base = med.get("base: VelocityScaler.step, method I")
    today = vs_base if vs_base is not None else med.get(NUMBA_NAME)
    if vs_base is not None:
        r = med[RICH_NAME] / med["base: " + RICH_NAME]
        checks.append((f"{RICH_NAME} ≤ 1.05× base", r <= 1.05, f"{r:.3f}×"))
    if today is not None:
        rich = med[RICH_NAME] / today
        which = "base" if vs_base is not None else "Numba-path"
        checks.append(
            (
                f"step(I) asym + decel + group ≤ 1.5× today's step(I) ({which})",
                rich <= 1.5,
                f"{rich:.2f}×",
            )
        )
    notes.append(
        f"step(I) asym + decel + group / this checkout's C step(I): {med[RICH_NAME] / step1:.2f}× "
        "(the general kernel allocates its work arrays per call)"
    )
    ruck = med.get("Ruckig velocity update + out.pass_to_input (input prepared)")
    if ruck is not None:  # issue 8
        alone = med["Ruckig velocity update (otg.update, input prepared)"]
        checks.append(("step(I) ≤ 0.9× Ruckig's velocity update + pass_to_input",
                       step1 / ruck <= 0.9, f"{step1 / ruck:.2f}× ({step1 / alone:.2f}× the "
                       "update alone)"))  # fmt: skip
        numba = med.get(NUMBA_NAME)
        if numba is not None:  # what the C shim buys (a reading, not a target)
            notes.append(f"step(I) on the Numba call path (no C shim): {numba:.2f} µs, "
                         f"{numba / ruck:.2f}× Ruckig; the C path takes {step1 / numba:.2f}× its "
                         "time")  # fmt: skip
    if d is not None:  # issue 8: the wrapper's own cost over the solver
        w = med["method II via DAQP (scale_method_two_qp wrapper)"]
        checks.append(("scale_method_two_qp (one row) ≤ 2.5× daqp.solve", w / d <= 2.5,
                       f"{w:.2f} µs, {w / d:.2f}×"))  # fmt: skip
    if other is not None:  # issue 7: a refactor keeps the speed of the commit before it
        for name in (
            "VelocityScaler.step, method I",
            "VelocityScaler.step, method II",
            "method I (scale_method_one)",
            "method II closed form (scale_method_two)",
        ):
            r = med[name] / med["base: " + name]
            checks.append((f"{name} ≤ 1.05× base", r <= 1.05, f"{r:.3f}×"))
        times_ms = {name: ms for name, ms, _ in rows}
        for name in (
            "scale_method_one(C, P, limits, 0.01)",
            "scale_method_two(C, P, limits, 0.01)",
        ):
            r = times_ms[name] / times_ms["base: " + name]
            checks.append(
                (f"batch {name.split('(')[0]} ≤ 1.0× base (± noise)", r <= 1.05, f"{r:.3f}×")
            )
    print(f"\nmemory floor: the result arrays are {(4 * 8 + 2 * 8 + 2) / 32:.2f}× the input "
          "(nu_s, s_v, s_a, two uint8 masks per row)")  # fmt: skip
    for name, ms, mem in [
        r for r in rows[2:] if not r[0].startswith("base") and r[0] != PER_ROW_DT
    ]:
        checks.append((f"batch {name.split('(')[0]} ≤ 4× np.clip (per-axis bounds)",
                       ms / clip_ms <= 4.0, f"{ms / clip_ms:.2f}× (scalar-bound clip: "
                       f"{ms / clip_scalar_ms:.2f}×)"))  # fmt: skip
        checks.append((f"batch {name.split('(')[0]} extra memory ≤ 3× input", mem <= 3.0,
                       f"{mem:.2f}×"))  # fmt: skip
        checks.append((f"batch {name.split('(')[0]} ≤ 2.5× np.clip(C, -1.0, 1.0) (issue 8)",
                       ms / clip_scalar_ms <= 2.5, f"{ms / clip_scalar_ms:.2f}×"))  # fmt: skip
    print("\n### targets\n")
    for name, ok, value in checks:
        print(f"- [{'x' if ok else ' '}] {name}: {value}")
    for note in notes:
        print(f"- {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
