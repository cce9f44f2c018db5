"""Benchmark of ``velscale guard`` on loopback (issue 9 targets), side by side in one process.

A scripted offboard sender streams SET_POSITION_TARGET_LOCAL_NED velocity setpoints at 200 Hz (plus
a heartbeat at 1 Hz) to a scripted autopilot on 127.0.0.1, first directly and then through the guard
(``velscale guard`` in a subprocess). The setpoint index rides in ``time_boot_ms`` (the guard keeps
it), so every message is matched: one-way latency direct vs through the guard (p50/p99/max, µs),
messages dropped, and the guard's own added latency per setpoint (receive → send inside the guard,
from its ``--stats-json``).

Targets: added latency p99 ≤ 1 ms on loopback, no dropped message at 200 setpoints/s.

Usage: ``python benchmarks/bench_guard.py [--quick] [--seconds S]`` (``--quick``: CI smoke, 1 s).
Timings only; nothing here gates CI.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import select
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

import velscale

RATE_HZ = 200.0
#: Issue 9's limits file (asymmetric vz box, deceleration limits, the horizontal-speed group).
LIMITS = """\
method = "I"
timeout = 0.5
[limits]
axes = ["vx", "vy", "vz", "yaw_rate"]
units = ["m/s", "m/s", "m/s", "rad/s"]
nu_max = [3.0, 3.0, 2.0, 1.0]
nu_min = [-3.0, -3.0, -1.0, -1.0]
a_max = [2.0, 2.0, 1.0, 2.0]
a_decel = [3.0, 3.0, 1.5, 3.0]
[[limits.groups]]
axes = ["vx", "vy"]
nu_max = 2.0
a_max = 2.5
"""


def _free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return int(port)


class Autopilot(threading.Thread):
    """Receives on 127.0.0.1:port and stamps every setpoint by its index (time_boot_ms)."""

    def __init__(self, port: int):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind(("127.0.0.1", port))
        self.parser = mavlink.MAVLink(None)
        self.recv_ns: dict[int, int] = {}
        self.heartbeats = 0
        self.running = True

    def run(self) -> None:
        while self.running:
            if not select.select([self.sock], [], [], 0.05)[0]:
                continue
            data = self.sock.recv(65535)
            t = time.perf_counter_ns()
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED" and m.type_mask != 1479:
                    self.recv_ns.setdefault(int(m.time_boot_ms), t)
                elif m.get_type() == "HEARTBEAT":
                    self.heartbeats += 1


def _stream(
    dest: tuple[str, int], seconds: float, rng: np.random.Generator
) -> tuple[dict[int, int], int]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mav = mavlink.MAVLink(None, srcSystem=42, srcComponent=191)
    n = int(seconds * RATE_HZ)
    cmds = np.cumsum(rng.normal(scale=0.3, size=(n, 4)), axis=0)
    packets = []
    for k in range(n):
        v = cmds[k]
        msg = mavlink.MAVLink_set_position_target_local_ned_message(
            k, 1, 1, 1, 0b0000_0001_1100_0111, 0, 0, 0, *map(float, v[:3]), 0, 0, 0, 0, float(v[3])
        )
        packets.append(bytes(msg.pack(mav)))
        mav.seq = (mav.seq + 1) & 0xFF
    hb = bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav))
    sent: dict[int, int] = {}
    heartbeats = 0
    t0 = time.perf_counter()
    for k, pkt in enumerate(packets):
        target = t0 + k / RATE_HZ
        while True:
            left = target - time.perf_counter()
            if left <= 0:
                break
            time.sleep(min(left, 0.002))
        sent[k] = time.perf_counter_ns()
        sock.sendto(pkt, dest)
        if k % int(RATE_HZ) == 0:
            sock.sendto(hb, dest)
            heartbeats += 1
    sock.close()
    return sent, heartbeats


def _latency(sent: dict[int, int], got: dict[int, int]) -> tuple[np.ndarray, int]:
    lat = np.array([got[k] - sent[k] for k in sent if k in got], dtype=np.float64) / 1000.0
    return lat, sum(1 for k in sent if k not in got)


def _row(name: str, lat: np.ndarray, dropped: int, total: int) -> str:
    if lat.size == 0:
        return f"  {name:<34} no message arrived ({dropped} dropped)"
    p50, p99, mx = np.percentile(lat, 50), np.percentile(lat, 99), lat.max()
    return f"  {name:<34} {p50:9.1f} {p99:9.1f} {mx:9.1f}   dropped {dropped} of {total}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="CI smoke: 1 s of streaming")
    parser.add_argument("--seconds", type=float, default=None, help="streaming time per phase")
    args = parser.parse_args(argv)
    seconds = args.seconds or (1.0 if args.quick else 20.0)
    print(
        f"velscale {velscale.__version__}, Python {platform.python_version()}, "
        f"{platform.machine()} {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; "
        f"{RATE_HZ:g} setpoints/s for {seconds:g} s per phase on 127.0.0.1"
    )
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        limits = Path(tmp) / "limits.toml"
        limits.write_text(LIMITS, encoding="utf-8")
        stats_path = Path(tmp) / "stats.json"
        # phase 1: direct
        ap_port = _free_port()
        ap = Autopilot(ap_port)
        ap.start()
        sent_d, _ = _stream(("127.0.0.1", ap_port), seconds, rng)
        time.sleep(0.3)
        lat_d, drop_d = _latency(sent_d, ap.recv_ns)
        ap.running = False
        ap.join()
        ap.sock.close()
        # phase 2: through the guard
        ap_port, listen = _free_port(), _free_port()
        ap = Autopilot(ap_port)
        ap.start()
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "velscale",
                "guard",
                "--listen",
                f"udpin:127.0.0.1:{listen}",
                "--autopilot",
                f"udpout:127.0.0.1:{ap_port}",
                "--limits",
                str(limits),
                "--stats-json",
                str(stats_path),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert proc.stderr is not None
        if not select.select([proc.stderr], [], [], 120)[0]:
            proc.kill()
            raise SystemExit("the guard did not start")
        proc.stderr.readline()
        sent_g, hb_sent = _stream(("127.0.0.1", listen), seconds, rng)
        time.sleep(0.3)
        lat_g, drop_g = _latency(sent_g, ap.recv_ns)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        ap.running = False
        ap.join()
        ap.sock.close()
        stats = json.loads(stats_path.read_text(encoding="utf-8"))
    print("\none-way latency, µs                        p50       p99       max")
    print(_row("sender -> autopilot (direct)", lat_d, drop_d, len(sent_d)))
    print(_row("sender -> guard -> autopilot", lat_g, drop_g, len(sent_g)))
    if lat_d.size and lat_g.size:
        print(
            f"  {'difference of the percentiles':<34} "
            f"{np.percentile(lat_g, 50) - np.percentile(lat_d, 50):9.1f} "
            f"{np.percentile(lat_g, 99) - np.percentile(lat_d, 99):9.1f}"
        )
    g = stats["latency_us"]
    print(
        f"  {'inside the guard (recv -> send)':<34} {g['p50']:9.1f} {g['p99']:9.1f} {g['max']:9.1f}"
        f"   over {g['count']} setpoints (target p99 <= 1000)"
    )
    print(
        f"  heartbeats forwarded: {ap.heartbeats} of {hb_sent}; guard exit code {proc.returncode}; "
        f"setpoints scaled {stats['setpoints_scaled']}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
