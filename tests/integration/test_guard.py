"""`velscale guard` on loopback (127.0.0.1 only), bounded in count and time.

The proxy runs in-process with a scripted clock: the offboard sender stamps each datagram with a
virtual time, the guard reads that clock, so 10⁴ setpoints at 50 Hz (200 s of flight) take a few
seconds of real time while every interval the block sees is the scripted one. The sockets, the
pymavlink encoding and the forwarding are the real ones. One test runs the CLI in a subprocess and
stops it with SIGTERM.
"""

from __future__ import annotations

import json
import select
import signal
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pymavlink")
from pymavlink.dialects.v20 import common as mavlink

from velscale.guard import Guard, GuardCore, open_endpoint
from velscale.guard.proxy import BRAKE_TYPE_MASK
from velscale.logs.block import block_spec

NU_MAX = np.array([3.0, 3.0, 2.0, 1.0])
A_MAX = np.array([2.0, 2.0, 1.0, 2.0])
TIMEOUT, RATE = 0.5, 20.0
LIMITS_TOML = """\
method = "I"
timeout = 0.5
[limits]
axes = ["vx", "vy", "vz", "yaw_rate"]
units = ["m/s", "m/s", "m/s", "rad/s"]
nu_max = [3.0, 3.0, 2.0, 1.0]
a_max = [2.0, 2.0, 1.0, 2.0]
"""
VEL_MASK = 0b0000_0001_1100_0111  # velocity, yaw and yaw rate used (the braking mask ignores yaw)
F32 = 1e-6  # the fields are float32 on the wire


class Clock:
    """The scripted clock the guard reads."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _udp() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
    return s


def _recv_all(sock: socket.socket, wait: float = 0.0) -> list[bytes]:
    out = []
    while select.select([sock], [], [], wait)[0]:
        out.append(sock.recv(65535))
        wait = 0.0
    return out


def _spec() -> Any:
    return block_spec(
        {
            "method": "I",
            "timeout": TIMEOUT,
            "limits": {
                "axes": ["vx", "vy", "vz", "yaw_rate"],
                "nu_max": NU_MAX.tolist(),
                "a_max": A_MAX.tolist(),
            },
        }
    )


def _setpoint(mav: Any, v: np.ndarray, frame: int = 1, mask: int = VEL_MASK) -> bytes:
    msg = mavlink.MAVLink_set_position_target_local_ned_message(
        0,
        1,
        1,
        frame,
        mask,
        0,
        0,
        0,
        float(v[0]),
        float(v[1]),
        float(v[2]),
        0,
        0,
        0,
        0,
        float(v[3]),
    )
    out = msg.pack(mav)
    mav.seq = (mav.seq + 1) & 0xFF
    return bytes(out)


class Rig:
    """Sender, guard and scripted autopilot on 127.0.0.1."""

    def __init__(self, spec: Any = None) -> None:
        self.clock = Clock()
        self.sender = _udp()
        self.ap = _udp()
        off = open_endpoint("udpin:127.0.0.1:0")
        apt = open_endpoint(f"udpout:127.0.0.1:{self.ap.getsockname()[1]}")
        self.guard = Guard(
            GuardCore(spec or _spec(), rate=RATE, timeout=TIMEOUT), off, apt, clock=self.clock
        )
        self.guard_addr = off.address
        self.mav = mavlink.MAVLink(None, srcSystem=42, srcComponent=191)
        self.parser = mavlink.MAVLink(None)
        self.received: list[tuple[float, bytes, Any]] = []  # (virtual time, bytes, message)

    def send(self, data: bytes) -> None:
        self.sender.sendto(data, self.guard_addr)
        for _ in range(200):  # bounded: the datagram is on loopback already
            if self.guard.poll(0.05):
                break
        self.collect()

    def collect(self) -> None:
        for d in _recv_all(self.ap):
            msgs = self.parser.parse_buffer(d) or []
            for m in msgs:
                self.received.append((self.clock.t, bytes(m.get_msgbuf()), m))

    def close(self) -> None:
        self.guard.close()
        self.sender.close()
        self.ap.close()


def test_guard_streams_10k_setpoints_with_jumps_bursts_and_a_silence() -> None:
    rng = np.random.default_rng(9)
    rig = Rig()
    others: list[bytes] = []  # every non-setpoint message sent, in order
    arrivals: list[float] = []  # arrival time of each scaled setpoint
    silence_at, silence = 4000, 4.0
    try:
        target = np.zeros(4)
        t = rig.clock.t
        k = 0
        while k < 10_000:
            if k % 250 == 0:  # a jump: a new, often infeasible target
                target = rng.uniform(-2, 2, 4) * np.array([4.0, 4.0, 3.0, 2.0])
            burst = k % 997 == 0  # five setpoints within 1 ms
            for j in range(5 if burst else 1):
                cmd = target + rng.normal(scale=0.05, size=4)
                rig.clock.t = t + 2e-4 * j
                rig.send(_setpoint(rig.mav, cmd))
                arrivals.append(rig.clock.t)
                k += 1
            if k % 10 == 0:  # heartbeat and a command pass unchanged
                hb = bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(rig.mav))
                others.append(hb)
                rig.send(hb)
            if k % 50 == 0:  # a setpoint in a frame the guard does not scale, and a position one
                unscaled = _setpoint(rig.mav, np.array([9.0, 0, 0, 0]), frame=21)
                pos_only = _setpoint(rig.mav, np.array([9.0, 0, 0, 0]), mask=0b0000_1111_1111_1000)
                others += [unscaled, pos_only]
                rig.send(unscaled)
                rig.send(pos_only)
            t += 0.02
            if silence_at <= k < silence_at + 1:  # a silence: the guard must brake
                last = arrivals[-1]
                end = last + silence
                while rig.clock.t < end:
                    rig.clock.t = min(end, rig.clock.t + 1.0 / RATE / 7)
                    rig.guard.poll(0.0)
                    rig.collect()
                t = end + 0.02
                silence_at = -1
        rig.collect()
        stats = rig.guard.stats()
    finally:
        rig.close()
    assert stats["setpoints_scaled"] == len(arrivals) >= 10_000
    # every other message arrives unchanged and in order
    passed = [b for (_, b, m) in rig.received if b in set(others)]
    assert passed == others
    # the scaled and braking setpoints: limits with the guard's sample times
    samples = [
        (tt, m)
        for (tt, b, m) in rig.received
        if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
        and m.coordinate_frame == 1
        and m.type_mask in (VEL_MASK, BRAKE_TYPE_MASK)
    ]
    times = np.array([tt for tt, _ in samples])
    v = np.array([[m.vx, m.vy, m.vz, m.yaw_rate] for _, m in samples])
    braking = np.array([m.type_mask == BRAKE_TYPE_MASK for _, m in samples])
    assert np.all(np.abs(v) <= NU_MAX * (1 + F32))
    dt = np.diff(np.concatenate([[arrivals[0] - 1.0 / RATE], times]))
    dv = np.abs(np.diff(np.vstack([np.zeros(4), v]), axis=0))
    assert np.all(dv <= A_MAX * dt[:, None] + F32 * (1 + np.abs(v)))
    # braking: starts within one period of the timeout, never overshoots, ends at zero and holds
    b = np.flatnonzero(braking)
    assert b.size >= int(silence * RATE) - 12
    last_sp = times[b[0] - 1]
    assert 0.0 <= times[b[0]] - (last_sp + TIMEOUT) <= 1.0 / RATE + 1e-12
    vb = np.vstack([v[b[0] - 1], v[b]])
    assert np.all(np.abs(vb[1:]) <= np.abs(vb[:-1]) + F32)  # magnitudes never grow
    assert np.all(vb[1:] * vb[0] >= -F32)  # never changes sign
    np.testing.assert_array_equal(v[b[-5:]], 0.0)
    assert stats["braking_episodes"] == 1
    assert stats["setpoints_passed_unscaled_frame"] > 0
    assert stats["setpoints_passed_without_velocity"] > 0
    assert (
        stats["offboard_to_autopilot_in"]["HEARTBEAT"]
        == stats["offboard_to_autopilot_out"]["HEARTBEAT"]
    )


def test_guard_on_loopback_brakes_at_a_decel_within_the_asymmetric_box() -> None:
    # issue 8's limits through the real sockets: climb at most 1 m/s (vz >= -1), braking at a_decel
    nu_min = np.array([-3.0, -3.0, -1.0, -1.0])
    a_decel = np.array([3.0, 3.0, 1.5, 3.0])
    spec = block_spec(
        {
            "method": "I",
            "timeout": TIMEOUT,
            "limits": {
                "axes": ["vx", "vy", "vz", "yaw_rate"],
                "nu_max": NU_MAX.tolist(),
                "a_max": A_MAX.tolist(),
                "nu_min": nu_min.tolist(),
                "a_decel": a_decel.tolist(),
            },
        }
    )
    rig = Rig(spec)
    arrivals: list[float] = []
    try:
        t = rig.clock.t
        for _ in range(400):  # 8 s at 50 Hz toward a climbing, turning target beyond the box
            rig.clock.t = t
            rig.send(_setpoint(rig.mav, np.array([4.0, -4.0, -3.0, 2.0])))
            arrivals.append(t)
            t += 0.02
        end = t + 3.0  # a 3-s silence
        while rig.clock.t < end:
            rig.clock.t = min(end, rig.clock.t + 1.0 / RATE / 7)
            rig.guard.poll(0.0)
            rig.collect()
        rig.collect()
    finally:
        rig.close()
    samples = [
        (tt, m) for (tt, _, m) in rig.received if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
    ]
    times = np.array([tt for tt, _ in samples])
    v = np.array([[m.vx, m.vy, m.vz, m.yaw_rate] for _, m in samples])
    braking = np.array([m.type_mask == BRAKE_TYPE_MASK for _, m in samples])
    assert len(samples) - int(braking.sum()) == len(arrivals)
    assert np.all(v <= NU_MAX * (1 + F32))
    assert np.all(v >= nu_min * (1 + F32))
    assert v[:, 2].min() == pytest.approx(-1.0, rel=F32)  # the climb limit, not -nu_max = -2
    b = np.flatnonzero(braking)
    held = v[b[0] - 1]
    assert 0.0 <= times[b[0]] - (times[b[0] - 1] + TIMEOUT) <= 1.0 / RATE + 1e-12
    steps = np.abs(np.diff(np.vstack([held, v[b]]), axis=0))
    assert np.all(steps <= a_decel / RATE * (1 + F32) + F32)
    assert np.any(steps > A_MAX / RATE * (1 + 1e-3))  # faster than a_max: a_decel is used
    assert np.all(v[b] * np.sign(held) >= -F32)  # never overshoots zero
    assert np.all(np.abs(v[b][1:]) <= np.abs(v[b][:-1]) + F32)
    np.testing.assert_array_equal(v[b[-5:]], 0.0)


def test_guard_with_the_issue_limits_file_keeps_the_horizontal_norm_with_arrival_times() -> None:
    # issue 9's limits file ([[limits.groups]] on vx, vy) through the real sockets: 1500 setpoints
    # at jittery 50 Hz, diagonal dashes and jumps, bursts (1 ms apart) and a 2-s silence
    import tomllib

    from velscale.logs.block import block_spec

    text = LIMITS_TOML.replace(
        "[limits]", "[limits]\nnu_min = [-3.0, -3.0, -1.0, -1.0]\na_decel = [3.0, 3.0, 1.5, 3.0]"
    ) + ('[[limits.groups]]\naxes = ["vx", "vy"]\nnu_max = 2.0\na_max = 2.5\n')
    spec = block_spec(tomllib.loads(text))
    rng = np.random.default_rng(4)
    rig = Rig(spec)
    arrivals: list[float] = []
    try:
        t = rig.clock.t
        for k in range(1500):
            if k == 900:  # a silence: the guard brakes, both axes of the group together
                end = t + 2.0
                while rig.clock.t < end:
                    rig.clock.t = min(end, rig.clock.t + 1.0 / RATE / 5)
                    rig.guard.poll(0.0)
                    rig.collect()
                t = end
            heading, speed = (k // 100) * 2.1, 4.5 * ((k // 100) % 3) / 2
            v = np.array(
                [
                    speed * np.cos(heading),
                    speed * np.sin(heading),
                    (-1.5, 0.2, 2.5)[(k // 100) % 3],
                    0.1,
                ]
            ) + rng.normal(0.0, 0.01, 4)
            rig.clock.t = t
            rig.send(_setpoint(rig.mav, v))
            arrivals.append(t)
            t += 0.001 if k % 97 < 3 else rng.uniform(0.015, 0.025)  # bursts
        rig.collect()
    finally:
        rig.close()
    samples = [
        (tt, m) for (tt, _, m) in rig.received if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
    ]
    times = np.array([tt for tt, _ in samples])
    v = np.array([[m.vx, m.vy, m.vz, m.yaw_rate] for _, m in samples])
    braking = np.array([m.type_mask == BRAKE_TYPE_MASK for _, m in samples])
    assert len(samples) - int(braking.sum()) == len(arrivals)
    np.testing.assert_array_equal(times[~braking], arrivals)  # one forwarded per arrival, in order
    norm = np.hypot(v[:, 0], v[:, 1])
    assert norm.max() <= 2.0 * (1 + F32)  # the ball, on every forwarded and braking setpoint
    assert norm.max() > 1.99  # and the commands pushed it there
    dt = np.diff(times)
    step = np.hypot(*np.diff(v[:, :2], axis=0).T)
    assert np.all(step <= 2.5 * dt * (1 + F32) + 4 * F32)  # the rate ball, with the arrival times
    assert np.all(v[:, 2] >= -1.0 - F32)  # and the climb limit of the box
    b = np.flatnonzero(braking)
    assert b.size > 0
    np.testing.assert_array_equal(v[b[-3:]], 0.0)


def test_guard_keeps_sender_ids_and_passes_telemetry_back_byte_for_byte() -> None:
    rig = Rig()
    try:
        rig.send(_setpoint(rig.mav, np.array([5.0, 0, 0, 0])))
        ((_, _, m),) = rig.received
        hdr = m.get_header()
        assert (hdr.srcSystem, hdr.srcComponent, hdr.seq) == (42, 191, 0)
        assert m.vx == pytest.approx(A_MAX[0] / RATE, rel=1e-6)  # first sample: one period from 0
        # telemetry from the autopilot goes back to the offboard program unchanged
        ap_mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        att = bytes(mavlink.MAVLink_attitude_message(1000, 0.1, 0.2, 0.3, 0, 0, 0).pack(ap_mav))
        garbage = b"\x00not mavlink\xff"
        guard_ap = rig.guard.autopilot.address
        for d in (att, garbage):
            rig.ap.sendto(d, ("127.0.0.1", guard_ap[1]))
            for _ in range(200):
                if rig.guard.poll(0.05):
                    break
        got = _recv_all(rig.sender, wait=1.0)
        assert got[:2] == [att, garbage]
    finally:
        rig.close()


def test_guard_core_brakes_on_schedule_and_resumes_from_the_output() -> None:
    core = GuardCore(_spec(), rate=RATE, timeout=TIMEOUT)
    assert core.due() is None
    t = 0.0
    for _ in range(100):
        t += 0.02
        out = core.setpoint(t, np.array([3.0, 0.0, 0.0, 0.0])).nu_s
    assert out[0] == pytest.approx(3.0)
    assert core.due() == pytest.approx(t + TIMEOUT)
    due = core.due()
    outs = []
    while due is not None and due < t + 5.0:
        outs.append((due, core.brake(due).nu_s[0]))
        due = core.due()
    ts = np.array([a for a, _ in outs])
    vx = np.array([b for _, b in outs])
    np.testing.assert_allclose(np.diff(ts), 1.0 / RATE)
    np.testing.assert_allclose(vx[:5], 3.0 - A_MAX[0] / RATE * np.arange(1, 6))  # at a_max
    assert vx.min() == 0.0
    assert np.all(np.diff(vx) <= 0)
    assert core.episodes == 1
    resumed = core.setpoint(ts[-1] + 0.02, np.array([3.0, 0, 0, 0])).nu_s[0]
    assert resumed == pytest.approx(A_MAX[0] * 0.02)  # from the braked output, no jump


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_guard_cli_stops_cleanly_on_a_signal(tmp_path: Path, sig: int) -> None:
    limits = tmp_path / "limits.toml"
    limits.write_text(LIMITS_TOML, encoding="utf-8")
    ap = _udp()
    probe = _udp()
    listen_port = probe.getsockname()[1]
    probe.close()
    stats_path = tmp_path / "stats.json"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "velscale",
            "guard",
            "--listen",
            f"udpin:127.0.0.1:{listen_port}",
            "--autopilot",
            f"udpout:127.0.0.1:{ap.getsockname()[1]}",
            "--limits",
            str(limits),
            "--stats-json",
            str(stats_path),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert select.select([proc.stderr], [], [], 60)[0], "guard did not start"
        assert proc.stderr is not None
        assert "velscale guard:" in proc.stderr.readline()
        sender = _udp()
        mav = mavlink.MAVLink(None, srcSystem=42, srcComponent=191)
        for _ in range(20):
            sender.sendto(_setpoint(mav, np.array([1.0, 0, 0, 0])), ("127.0.0.1", listen_port))
        got = []
        for _ in range(20):
            got += _recv_all(ap, wait=2.0)
            if len(got) >= 20:
                break
        assert len(got) >= 20
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        ap.close()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert "setpoints scaled: 20" in out
    stats = json.loads(stats_path.read_text(encoding="utf-8"))
    assert stats["setpoints_scaled"] == 20
    assert stats["offboard_to_autopilot_out"]["SET_POSITION_TARGET_LOCAL_NED"] == 20
