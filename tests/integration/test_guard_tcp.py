"""`velscale guard` over TCP on loopback (127.0.0.1 only), bounded in count and time.

The offboard sender connects to the guard's ``tcpin:`` end, the guard connects to a scripted
autopilot's server through its ``tcp:`` end. The bytes are written in pieces that cut frames
anywhere (a TCP stream has no message boundaries): every setpoint must arrive scaled within the
limits, every other message byte for byte and in order, both ways; a peer that closes is replaced.
The guard runs in-process with a scripted clock.
"""

from __future__ import annotations

import select
import socket
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pymavlink")
from pymavlink.dialects.v20 import common as mavlink

from velscale.errors import ValidationError
from velscale.guard import Guard, GuardCore, endpoints, open_endpoint
from velscale.logs.block import block_spec

NU_MAX = np.array([3.0, 3.0, 2.0, 1.0])
A_MAX = np.array([2.0, 2.0, 1.0, 2.0])
TIMEOUT, RATE = 0.5, 20.0
VEL_MASK = 0b0000_0001_1100_0111
F32 = 1e-6


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _setpoint(mav: Any, v: np.ndarray) -> bytes:
    msg = mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, 1, VEL_MASK, 0, 0, 0, *map(float, v[:3]), 0, 0, 0, 0, float(v[3])
    )
    return bytes(msg.pack(mav))


def _read(sock: socket.socket, wait: float = 0.0) -> bytes:
    out = b""
    while select.select([sock], [], [], wait)[0]:
        data = sock.recv(65536)
        if not data:
            break
        out += data
        wait = 0.0
    return out


class TcpRig:
    """Sender -> guard (tcpin) -> scripted autopilot (a TCP server the guard's tcp: end joins)."""

    def __init__(self) -> None:
        self.server = socket.create_server(("127.0.0.1", 0))
        ap_port = self.server.getsockname()[1]
        self.clock = Clock()
        spec = block_spec(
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
        off = open_endpoint("tcpin:127.0.0.1:0")
        apt = open_endpoint(f"tcp:127.0.0.1:{ap_port}")
        self.guard = Guard(GuardCore(spec, rate=RATE, timeout=TIMEOUT), off, apt, clock=self.clock)
        self.ap, _ = self.server.accept()
        self.sender = self.connect()

    def connect(self) -> socket.socket:
        sock = socket.create_connection(self.guard.offboard.address, timeout=5.0)
        self.pump()  # the guard accepts it
        return sock

    def pump(self) -> None:
        """Let the guard handle what is waiting: until a poll finds nothing (bounded)."""
        handled = False
        for _ in range(100):
            n = self.guard.poll(0.01 if handled else 0.2)
            if handled and not n:
                return
            handled = handled or bool(n)

    def close(self) -> None:
        for s in (self.sender, self.ap, self.server):
            s.close()
        self.guard.close()


def test_guard_over_tcp_scales_setpoints_cut_anywhere_and_passes_the_rest_byte_for_byte() -> None:
    rig = TcpRig()
    try:
        mav = mavlink.MAVLink(None, srcSystem=42, srcComponent=191)
        rng = np.random.default_rng(7)
        hb = bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav))
        parser = mavlink.MAVLink(None)
        setpoints: list[Any] = []
        heartbeats: list[bytes] = []
        for k in range(120):
            rig.clock.t += 1.0 / RATE
            data = _setpoint(mav, rng.normal(scale=4.0, size=4)) + (hb if k % 10 == 0 else b"")
            cut = int(rng.integers(1, len(data)))  # a frame split across two writes
            for piece in (data[:cut], data[cut:]):
                rig.sender.sendall(piece)
                rig.pump()
            for m in parser.parse_buffer(_read(rig.ap, wait=0.5)) or []:
                if m.get_type() == "HEARTBEAT":
                    heartbeats.append(bytes(m.get_msgbuf()))
                else:
                    setpoints.append(m)
        assert len(setpoints) == 120
        assert heartbeats == [hb] * 12
        v = np.array([[m.vx, m.vy, m.vz, m.yaw_rate] for m in setpoints])
        assert np.all(np.abs(v) <= NU_MAX * (1 + F32))
        steps = np.abs(np.diff(np.vstack([np.zeros(4), v]), axis=0))
        assert np.all(steps <= A_MAX / RATE * (1 + F32) + F32)
        # the autopilot's telemetry reaches the offboard program unchanged, cut anywhere too
        ap_mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        att = bytes(mavlink.MAVLink_attitude_message(1000, 0.1, 0.2, 0.3, 0, 0, 0).pack(ap_mav))
        for piece in (att[:5], att[5:]):
            rig.ap.sendall(piece)
            rig.pump()
        assert _read(rig.sender, wait=1.0) == att
    finally:
        rig.close()


def test_guard_over_tcp_serves_a_new_sender_and_reconnects_to_the_autopilot(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(endpoints, "RECONNECT_S", 0.0)
    rig = TcpRig()
    try:
        mav = mavlink.MAVLink(None, srcSystem=42, srcComponent=191)
        rig.sender.close()  # the offboard program goes away ...
        rig.pump()
        rig.sender = rig.connect()  # ... and a new one connects
        rig.clock.t += 1.0 / RATE
        rig.sender.sendall(_setpoint(mav, np.array([1.0, 0, 0, 0])))
        rig.pump()
        assert len(mavlink.MAVLink(None).parse_buffer(_read(rig.ap, wait=1.0)) or []) == 1
        rig.ap.close()  # the autopilot closes the link: the guard connects again
        rig.pump()
        rig.ap, _ = rig.server.accept()
        rig.clock.t += 1.0 / RATE
        rig.sender.sendall(_setpoint(mav, np.array([1.0, 0, 0, 0])))
        rig.pump()
        (m,) = mavlink.MAVLink(None).parse_buffer(_read(rig.ap, wait=1.0)) or []
        assert m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
    finally:
        rig.close()


def test_tcp_endpoints_name_what_is_wrong() -> None:
    free = socket.socket()
    free.bind(("127.0.0.1", 0))
    port = free.getsockname()[1]
    free.close()  # nothing listens there now
    with pytest.raises(ValidationError, match=r"tcp:127.0.0.1:\d+'.*cannot connect"):
        open_endpoint(f"tcp:127.0.0.1:{port}")
    with pytest.raises(ValidationError, match="tcpin:HOST:PORT or tcp:HOST:PORT"):
        open_endpoint("serial:/dev/ttyUSB0:57600")
    with pytest.raises(ValidationError, match="port 70000 must be <= 65535"):
        open_endpoint("tcpin:127.0.0.1:70000")
