"""Benchmark of ``velscale guard`` on loopback (issue 9 targets): the latency it adds per setpoint, end
to end, and the messages it drops, at 200 setpoints/s.

A scripted offboard sender streams SET_POSITION_TARGET_LOCAL_NED velocity setpoints at 200 Hz (plus
a heartbeat at 1 Hz) on 127.0.0.1 and sends every setpoint twice, back to back: once through the
guard (``velscale guard`` in a subprocess, with issue 9's limits file) and once directly, to a
scripted autopilot with two sockets. The setpoint index rides in ``time_boot_ms`` (the guard keeps
it), so each setpoint's two copies are matched. Each arrival is stamped by the kernel when the
datagram reaches the autopilot's socket (``SO_TIMESTAMPNS``; user-space stamps where that option is
missing), so the recorder's own scheduling is not in the figures. The added latency of setpoint k is

    (arrival through the guard − its send) − (arrival direct − its send),

end to end (the guard's wake-up, parsing, scaling, re-encoding and the extra loopback hop); its
p50/p99/max are the issue's figure. Also printed: the one-way latencies of both paths, the setpoints
that never arrived through the guard (dropped), the heartbeats forwarded, the guard's own
receive → send latency (its ``--stats-json``) and the load average before and after.

Targets: added latency p99 ≤ 1 ms on loopback, no dropped message at 200 setpoints/s.

Usage: ``python benchmarks/bench_guard.py [--quick] [--seconds S]`` (``--quick``: CI smoke, 1 s;
default 20 s = 4000 setpoints). Timings only; nothing here gates CI.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import select
import signal
import socket
import struct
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


#: Linux's SO_TIMESTAMPNS (= SCM_TIMESTAMPNS): receive times as struct timespec (CLOCK_REALTIME).
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)


class Autopilot(threading.Thread):
    """Receives on 127.0.0.1 (one socket per path) and stamps the first arrival of every setpoint
    by its index (time_boot_ms), in ns of ``time.time_ns``'s clock."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.socks = {}
        self.kernel_stamps = True
        for path in ("guard", "direct"):
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
            try:
                sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
            except OSError:
                self.kernel_stamps = False
            sock.bind(("127.0.0.1", 0))
            self.socks[path] = sock
        self.parsers = {path: mavlink.MAVLink(None) for path in self.socks}
        self.recv_ns: dict[str, dict[int, int]] = {path: {} for path in self.socks}
        self.heartbeats = 0
        self.running = True

    def port(self, path: str) -> int:
        return int(self.socks[path].getsockname()[1])

    def _stamp(self, ancillary: list[tuple[int, int, bytes]]) -> int:
        for level, kind, data in ancillary:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(data) >= 16:
                sec, nsec = struct.unpack("qq", data[:16])
                return sec * 1_000_000_000 + nsec
        return time.time_ns()

    def run(self) -> None:
        by_fd = {sock.fileno(): path for path, sock in self.socks.items()}
        while self.running:
            ready, _, _ = select.select(list(self.socks.values()), [], [], 0.05)
            for sock in ready:
                path = by_fd[sock.fileno()]
                data, ancillary, _, _ = sock.recvmsg(65535, 256)
                t = self._stamp(ancillary)
                for m in self.parsers[path].parse_buffer(data) or []:
                    if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED" and m.type_mask != 1479:
                        self.recv_ns[path].setdefault(int(m.time_boot_ms), t)
                    elif m.get_type() == "HEARTBEAT" and path == "guard":
                        self.heartbeats += 1

    def close(self) -> None:
        self.running = False
        self.join()
        for sock in self.socks.values():
            sock.close()


def _stream(
    guard: tuple[str, int], direct: tuple[str, int], seconds: float, rng: np.random.Generator
) -> tuple[dict[int, int], dict[int, int], int]:
    """Send the setpoints at RATE_HZ, each to the guard and then directly; their send times (ns)."""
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
    sent_guard: dict[int, int] = {}
    sent_direct: dict[int, int] = {}
    heartbeats = 0
    t0 = time.perf_counter()
    for k, pkt in enumerate(packets):
        target = t0 + k / RATE_HZ
        while True:
            left = target - time.perf_counter()
            if left <= 0:
                break
            time.sleep(min(left, 0.002))
        sent_guard[k] = time.time_ns()
        sock.sendto(pkt, guard)
        sent_direct[k] = time.time_ns()
        sock.sendto(pkt, direct)
        if k % int(RATE_HZ) == 0:
            sock.sendto(hb, guard)
            heartbeats += 1
    sock.close()
    return sent_guard, sent_direct, heartbeats


def _row(name: str, us: np.ndarray, note: str = "") -> str:
    if us.size == 0:
        return f"  {name:<40} no setpoint arrived"
    p50, p99, mx = np.percentile(us, 50), np.percentile(us, 99), us.max()
    return f"  {name:<40} {p50:9.1f} {p99:9.1f} {mx:9.1f}   {note}"


def _start_guard(listen: int, autopilot: int, limits: Path, stats: Path) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "velscale",
            "guard",
            "--listen",
            f"udpin:127.0.0.1:{listen}",
            "--autopilot",
            f"udpout:127.0.0.1:{autopilot}",
            "--limits",
            str(limits),
            "--stats-json",
            str(stats),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None
    if not select.select([proc.stderr], [], [], 120)[0]:
        proc.kill()
        raise SystemExit("the guard did not start")
    proc.stderr.readline()  # its start-up line: listening
    return proc


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="CI smoke: 1 s of streaming")
    parser.add_argument("--seconds", type=float, default=None, help="streaming time")
    args = parser.parse_args(argv)
    seconds = args.seconds or (1.0 if args.quick else 20.0)
    load_before = os.getloadavg()
    print(
        f"velscale {velscale.__version__}, Python {platform.python_version()}, "
        f"{platform.machine()} {os.cpu_count()} cores; {RATE_HZ:g} setpoints/s for {seconds:g} s "
        f"on 127.0.0.1, each sent through the guard and directly"
    )
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        limits = Path(tmp) / "limits.toml"
        limits.write_text(LIMITS, encoding="utf-8")
        stats_path = Path(tmp) / "stats.json"
        ap = Autopilot()
        ap.start()
        listen = _free_port()
        proc = _start_guard(listen, ap.port("guard"), limits, stats_path)
        sent_g, sent_d, hb_sent = _stream(
            ("127.0.0.1", listen), ("127.0.0.1", ap.port("direct")), seconds, rng
        )
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        ap.close()
        stats = json.loads(stats_path.read_text(encoding="utf-8"))
    got_g, got_d = ap.recv_ns["guard"], ap.recv_ns["direct"]
    both = [k for k in sent_g if k in got_g and k in got_d]
    one_g = np.array([got_g[k] - sent_g[k] for k in both], dtype=np.float64) / 1000.0
    one_d = np.array([got_d[k] - sent_d[k] for k in both], dtype=np.float64) / 1000.0
    dropped = [k for k in sent_g if k not in got_g]
    stamps = "kernel receive stamps" if ap.kernel_stamps else "user-space receive stamps"
    print(
        f"\nlatency per setpoint, µs ({stamps}; {len(both)} setpoints)      p50       p99       max"
    )
    print(_row("sender -> autopilot, direct", one_d))
    print(_row("sender -> guard -> autopilot", one_g))
    print(_row("ADDED by the guard, end to end", one_g - one_d, "target p99 <= 1000"))
    g = stats["latency_us"]
    print(
        f"  {'inside the guard (recv -> send)':<40} {g['p50']:9.1f} {g['p99']:9.1f} {g['max']:9.1f}"
        f"   over {g['count']} setpoints"
    )
    print(
        f"\nsetpoints sent {len(sent_g)}, arrived through the guard {len(got_g)}, DROPPED "
        f"{len(dropped)} (target 0); heartbeats forwarded {ap.heartbeats} of {hb_sent}; "
        f"setpoints scaled {stats['setpoints_scaled']}; guard exit code {proc.returncode}"
    )
    load_after = os.getloadavg()
    print(
        "load average (1, 5, 15 min): before "
        + ", ".join(f"{x:.2f}" for x in load_before)
        + "; after "
        + ", ".join(f"{x:.2f}" for x in load_after)
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
