"""Benchmark of ``velscale scale`` on flight logs (issue 9 targets), side by side in one process.

Measures, on this machine, with seeded, pre-generated inputs:

* a 10⁶-row CSV (t, u, p, q, r; jittery 100 Hz): pyarrow's CSV reader alone (the floor), and
  ``velscale scale`` in-process (``cli.main``, warm: imports and the compiled kernel loaded) — medians
  and the ratio to the pyarrow read; ``velscale scale`` end to end in a fresh process (wall time and
  the child's own peak RSS, ``VmHWM``, and its CPU time), also with the block loaded after the read
  instead of during it (`velscale.logs._preload`; to judge that overlap); with ``--base-src DIR``
  the same command from another checkout's ``src`` (e.g. ``git worktree add /tmp/base d160499``,
  then ``--base-src /tmp/base/src``) in turn with this one, for the speed-up, and its output
  compared with this one's (byte for byte; the ULog's Parquet table by value): a difference ends
  the run with an error;
* a 10-minute synthetic PX4 ULog (trajectory_setpoint at 50 Hz, vehicle_local_position at 100 Hz,
  sensor_combined at 200 Hz; written with pyulog's writer): pyulog's parse of the topic alone,
  ``velscale scale`` in-process and in a fresh process (and the base's, with ``--base-src``).

Each fresh-process comparison ends with a ``TARGET ...: met / NOT met`` line for this checkout
(median wall time, peak RSS, and the load average then: the wall time is for an idle machine).

Targets: 10⁶-row CSV end to end ≤ 1.5 s and peak memory ≤ 400 MB (stated for a machine where the
pyarrow read takes ≈ 0.23 s, i.e. ≤ 6.5× the pyarrow read); the 10-minute ULog ≤ 1 s.

Before the fresh processes it writes the .pyc files of both checkouts' modules, as ``pip install``
does: an editable install under ``PYTHONDONTWRITEBYTECODE=1`` has none, and every fresh process then
compiles each module it imports (≈ 0.25 s more of a 10⁶-row ``velscale scale`` here);
``--no-byte-compile`` leaves them as they are.

Usage: ``python benchmarks/bench_logs.py [--quick] [--base-src DIR] [--rounds N]
[--no-byte-compile]`` (``--quick``: CI smoke with 10⁵ rows, a 1-minute ULog, one repeat, no fresh
processes; ``--rounds``: fresh processes per contender, default 5). Timings only; nothing here
gates CI.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pcsv
import pyulog

import velscale
from velscale.cli import main as cli_main
from velscale.logs.synthetic import write_ulog

LIMITS = ["--nu-max", "1,0.5,0.5,0.5", "--a-max", "2,4,4,4"]


def _make_csv(path: Path, n: int) -> None:
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.005, 0.015, n))
    c = np.cumsum(rng.normal(scale=0.3, size=(n, 4)), axis=0)
    table = pa.table({"t": t, "u": c[:, 0], "p": c[:, 1], "q": c[:, 2], "r": c[:, 3]})
    with open(path, "wb") as fh:
        fh.write(b"t,u,p,q,r\n")
        pcsv.write_csv(table, fh, pcsv.WriteOptions(include_header=False, quoting_style="needed"))


def _make_ulog(path: Path, minutes: float) -> None:
    rng = np.random.default_rng(1)

    def topic(hz: float, fields: dict[str, Any]) -> dict[str, Any]:
        n = int(minutes * 60 * hz)
        ts = (1_000_000 + np.cumsum(rng.integers(int(0.9e6 / hz), int(1.1e6 / hz), n))).astype(
            np.uint64
        )
        out: dict[str, Any] = {"timestamp": ts}
        for name, width in fields.items():
            shape = (n, width) if width > 1 else (n,)
            out[name] = np.cumsum(rng.normal(scale=0.2, size=shape), axis=0).astype(np.float32)
        return out

    write_ulog(
        path,
        {
            "trajectory_setpoint": topic(
                50, {"position": 3, "velocity": 3, "acceleration": 3, "yaw": 1, "yawspeed": 1}
            ),
            "vehicle_local_position": topic(
                100, {"x": 1, "y": 1, "z": 1, "vx": 1, "vy": 1, "vz": 1}
            ),
            "sensor_combined": topic(200, {"gyro_rad": 3, "accelerometer_m_s2": 3}),
        },
    )


def _median(fn: Any, repeats: int) -> tuple[float, list[float]]:
    xs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        xs.append(time.perf_counter() - t0)
    return statistics.median(xs), xs


def _quiet(argv: list[str]) -> None:
    with contextlib.redirect_stdout(io.StringIO()):
        code = cli_main(argv)
    if code != 0:
        raise SystemExit(f"velscale {' '.join(argv)} failed with {code}")


_CHILD = """
import os, sys
from velscale.cli import main
if os.environ.get("BENCH_SEQUENTIAL"):  # the variant: the block loads after the read, not during it
    from velscale.logs import _preload
    _preload.start = lambda method, fmt="csv": _preload.Preload(method, background=False)
code = main()  # as the console script: argv from sys.argv (and the GC frozen for the exit)
peak = 0.0
try:  # the high-water mark of this process image (after exec), kB
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            peak = float(line.split()[1]) / 1024.0
except OSError:
    pass
print(f"VMHWM {peak}", file=sys.stderr)
sys.exit(code)
"""


def _fresh(
    argv: list[str], src: str | None = None, sequential: bool = False
) -> tuple[float, float, float]:
    """Wall time, peak RSS (MB) and CPU time (user + system, s) of ``velscale ARGV`` in a fresh
    interpreter (on a loaded machine the CPU time is the steadier figure).

    The peak is the child's own ``VmHWM`` after exec: ``getrusage(RUSAGE_CHILDREN)`` would count the
    pages the child shared with this (large) process between fork and exec.
    """
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = src
    if sequential:
        env["BENCH_SEQUENTIAL"] = "1"
    before = os.times()
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, *argv],
        check=True,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    wall = time.perf_counter() - t0
    after = os.times()
    cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    peak = [float(x.split()[1]) for x in proc.stderr.splitlines() if x.startswith("VMHWM ")]
    return wall, peak[-1] if peak else float("nan"), cpu


def _fresh_pair(
    argv: list[str],
    out: Path,
    base_out: Path,
    base_src: str | None,
    rounds: int,
    target_s: float,
    target_mb: float | None,
    label: str,
    sequential: bool = False,
) -> None:
    """``velscale ARGV -o OUT`` in fresh processes, `rounds` times, in turn with the base's (A B A B
    ...; the base's kernel cache loaded once first), and with `sequential` this checkout with the
    block loaded after the read instead of during it; prints medians and minima, the peak RSS and
    the ratios of the medians."""
    if base_src:
        _fresh([*argv, "-o", str(base_out)], base_src)
    a_runs, b_runs, s_runs = [], [], []
    seq_out = out.with_name("sequential" + out.suffix)
    for _ in range(rounds):
        a_runs.append(_fresh([*argv, "-o", str(out)]))
        if base_src:
            b_runs.append(_fresh([*argv, "-o", str(base_out)], base_src))
        if sequential:
            s_runs.append(_fresh([*argv, "-o", str(seq_out)], sequential=True))
    mem = f", <= {target_mb:g} MB" if target_mb else ""
    rows = [("velscale scale, fresh process", a_runs)]
    if sequential:
        rows.append(("  the same, block loaded after the read", s_runs))
    if base_src:
        rows.append((f"base ({base_src})", b_runs))
    for name, runs in rows:
        wall = statistics.median(r[0] for r in runs)
        cpu = statistics.median(r[2] for r in runs)
        print(
            f"  {name:<36} {wall:8.3f} s (min {min(r[0] for r in runs):.3f})   cpu {cpu:6.3f} s   "
            f"peak RSS {max(r[1] for r in runs):6.0f} MB"
        )
    print(f"    (medians of {rounds}; target <= {target_s:g} s{mem})")
    wall = statistics.median(r[0] for r in a_runs)
    peak = max(r[1] for r in a_runs)
    verdict = [
        f"end to end {wall:.3f} s <= {target_s:g} s: {'met' if wall <= target_s else 'NOT met'}"
    ]
    if target_mb:
        verdict.append(
            f"peak RSS {peak:.0f} MB <= {target_mb:g} MB: {'met' if peak <= target_mb else 'NOT met'}"
        )
    print(f"  TARGET {label}: {'; '.join(verdict)} (load {os.getloadavg()[0]:.2f})")
    if base_src:
        ratio = [
            statistics.median(r[i] for r in b_runs) / statistics.median(r[i] for r in a_runs)
            for i in (0, 2)
        ]
        brss, arss = max(r[1] for r in b_runs), max(r[1] for r in a_runs)
        print(
            f"    base / this: wall {ratio[0]:5.2f} x, cpu {ratio[1]:5.2f} x, peak RSS "
            f"{brss / arss:4.2f} x"
        )


def _byte_compile(src: Path) -> int:
    """Write the .pyc files of the velscale package under `src`, as ``pip install`` does for an
    installed package; returns how many of its modules had none before."""
    import compileall
    import importlib.util

    pkg = src / "velscale"
    missing = sum(
        not Path(importlib.util.cache_from_source(str(p))).exists() for p in pkg.rglob("*.py")
    )
    with contextlib.redirect_stdout(io.StringIO()):
        compileall.compile_dir(str(pkg), quiet=1)
    return missing


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="CI smoke: small inputs, one repeat")
    parser.add_argument("--base-src", default=None, help="src folder of a checkout to compare with")
    parser.add_argument("--rounds", type=int, default=5, help="fresh processes per contender")
    parser.add_argument(
        "--no-byte-compile",
        action="store_true",
        help="leave the .pyc files as they are (default: write them for both checkouts first)",
    )
    args = parser.parse_args(argv)
    n = 100_000 if args.quick else 1_000_000
    minutes = 1.0 if args.quick else 10.0
    repeats = 1 if args.quick else 5
    print(
        f"velscale {velscale.__version__}, Python {platform.python_version()}, numpy "
        f"{np.__version__}, pyarrow {pa.__version__}, pyulog {pyulog.__version__ if hasattr(pyulog, '__version__') else '?'}, "
        f"{platform.machine()} {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}"
    )
    if not args.no_byte_compile and not args.quick:
        # as an installed package has them (module docstring)
        trees = [
            Path(velscale.__file__).parent.parent,
            *([Path(args.base_src)] if args.base_src else []),
        ]
        counts = [_byte_compile(t) for t in trees]
        print(
            "byte-compiled as an install does: "
            + ", ".join(f"{t} ({c} modules had none)" for t, c in zip(trees, counts, strict=True))
        )
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        csv, out = d / "log.csv", d / "scaled.csv"
        _make_csv(csv, n)
        small = d / "small.csv"
        small.write_text("t,u,p,q,r\n0,0,0,0,0\n0.01,1,1,1,1\n", encoding="utf-8")
        _quiet(["scale", str(small), *LIMITS, "-o", str(d / "s.csv")])  # load the kernel once
        print(f"\n{n}-row CSV ({csv.stat().st_size / 1e6:.0f} MB), {repeats} repeats, medians:")
        read, _ = _median(lambda: pcsv.read_csv(csv), repeats)
        scale, xs = _median(lambda: _quiet(["scale", str(csv), *LIMITS, "-o", str(out)]), repeats)
        print(f"  pyarrow read_csv alone               {read:8.3f} s")
        print(
            f"  velscale scale in-process (warm)     {scale:8.3f} s   "
            f"ratio {scale / read:5.2f} x the pyarrow read (target <= 6.5 x, i.e. 1.5 s at 0.23 s)"
        )
        print(f"    (all repeats: {', '.join(f'{x:.3f}' for x in xs)})")
        if not args.quick:
            base = d / "base.csv"
            _fresh_pair(
                ["scale", str(csv), *LIMITS],
                out,
                base,
                args.base_src,
                args.rounds,
                1.5,
                400.0,
                f"{n}-row CSV",
                sequential=True,
            )
            if args.base_src:
                same = out.read_bytes() == base.read_bytes()
                print(f"  output byte-identical to the base's: {'yes' if same else 'NO'}")
                if not same:
                    raise SystemExit("the CSV output differs from the base's")
        ulog = d / "flight.ulg"
        _make_ulog(ulog, minutes)
        print(
            f"\n{minutes:g}-minute ULog ({ulog.stat().st_size / 1e6:.1f} MB), {repeats} repeats, medians:"
        )
        parse, _ = _median(
            lambda: pyulog.ULog(str(ulog), message_name_filter_list=["trajectory_setpoint"]),
            repeats,
        )
        u_out = d / "ulog.parquet"
        uscale, _ = _median(
            lambda: _quiet(
                ["scale", str(ulog), "--nu-max", "3,3,2,1", "--a-max", "2,2,1,2", "-o", str(u_out)]
            ),
            repeats,
        )
        print(f"  pyulog parse of the topic alone      {parse:8.3f} s")
        print(
            f"  velscale scale in-process (warm)     {uscale:8.3f} s   ratio {uscale / parse:5.2f} x "
            f"(target <= 1 s)"
        )
        if not args.quick:
            uargv = ["scale", str(ulog), "--nu-max", "3,3,2,1", "--a-max", "2,2,1,2"]
            b_out = d / "base.parquet"
            _fresh_pair(
                uargv,
                u_out,
                b_out,
                args.base_src,
                args.rounds,
                1.0,
                None,
                f"{minutes:g}-minute ULog",
            )
            if args.base_src:
                import pyarrow.parquet as pq

                same = pq.read_table(u_out).equals(pq.read_table(b_out))
                print(f"  output table identical to the base's: {'yes' if same else 'NO'}")
                if not same:
                    raise SystemExit("the ULog output differs from the base's")
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"\nload average (1, 5, 15 min) at the end: {load}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
