"""The MAVLink offboard guard on the wire: the forwarding loop between two ends.

``Guard`` sits between an offboard program (``--listen``, e.g. ``udpin:127.0.0.1:14550`` or
``tcpin:127.0.0.1:5761``) and the autopilot (``--autopilot``, e.g. ``udpout:127.0.0.1:14560`` or
ArduPilot SITL's ``tcp:127.0.0.1:5760``); the ends are `velscale.guard.endpoints`. What arrives is
parsed with pymavlink (MAVLink 2, common dialect; MAVLink 1 frames are read too):

- a ``SET_POSITION_TARGET_LOCAL_NED`` in a scaled frame (`SCALED_FRAMES`) whose type_mask uses a
  velocity field is re-encoded with (vx, vy, vz, yaw_rate) from `GuardCore.setpoint` (ignored fields
  enter the block as 0 and keep their bits); its sender's system, component and sequence number
  are kept;
- every other message, in both directions, is forwarded as the bytes received (a datagram without a
  setpoint is forwarded whole, byte for byte; from a TCP end, each frame as pymavlink completes it);
- when the offboard stream is stale the guard sends braking setpoints itself (`GuardCore.brake`),
  with the last setpoint's target and frame and a velocity-only type_mask.

The loop is `Guard.poll` (wait for one batch of datagrams or the next braking sample, at most
`timeout` s), so tests drive it with a scripted clock and bounded counts; `Guard.serve` repeats it
until told to stop. Added latency is measured per forwarded setpoint from the return of ``recvfrom``
to the return of ``sendto`` (``time.perf_counter_ns``).
"""

from __future__ import annotations

import contextlib
import select
import socket
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from velscale.guard.core import AXES, GuardCore
from velscale.guard.endpoints import Endpoint, TcpEndpoint, open_endpoint
from velscale.logs._extras import require

__all__ = ["SCALED_FRAMES", "Endpoint", "Guard", "TcpEndpoint", "open_endpoint"]

#: MAV_FRAME values whose velocities are scaled: LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED.
SCALED_FRAMES = frozenset({1, 7, 8, 9})
#: type_mask bits (POSITION_TARGET_TYPEMASK): vx, vy, vz ignore; yaw_rate ignore.
_VEL_IGNORE = (8, 16, 32)
_YAW_RATE_IGNORE = 2048
#: Velocity + yaw rate only (positions, accelerations and yaw ignored): the braking setpoints.
BRAKE_TYPE_MASK = 1 | 2 | 4 | 64 | 128 | 256 | 1024
_SETPOINT_ID = 84  # SET_POSITION_TARGET_LOCAL_NED


class Guard:
    """The proxy: offboard ↔ guard ↔ autopilot (see the module docstring).

    Parameters
    ----------
    core : GuardCore
        Scaling and braking.
    offboard, autopilot : Endpoint or TcpEndpoint
        The two ends.
    clock : callable
        Seconds, monotonic (default ``time.monotonic``): arrival times τ_s and braking schedule.
    """

    def __init__(
        self,
        core: GuardCore,
        offboard: Endpoint | TcpEndpoint,
        autopilot: Endpoint | TcpEndpoint,
        *,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        mavlink = require("pymavlink.dialects.v20.common", "mavlink", "velscale guard")
        self._mavlink = mavlink
        self.core = core
        self.offboard = offboard
        self.autopilot = autopilot
        self.clock = clock
        self._parse_off = mavlink.MAVLink(None)
        self._parse_off.robust_parsing = True
        self._parse_ap = mavlink.MAVLink(None)
        self._parse_ap.robust_parsing = True
        self._enc = mavlink.MAVLink(None)
        self._setpoint_cls = mavlink.MAVLink_set_position_target_local_ned_message
        self.to_autopilot: Counter[str] = Counter()
        self.to_offboard: Counter[str] = Counter()
        self.sent_to_autopilot: Counter[str] = Counter()
        self.sent_to_offboard: Counter[str] = Counter()
        self.unscaled_frame = 0
        self.no_velocity = 0
        self.signed_passed = 0
        self.no_peer_dropped = 0
        self._lat = np.empty(1 << 16, dtype=np.int64)
        self._n_lat = 0
        self._template: Any = None
        self._template_t = 0.0
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self.stopping = False

    # -------------------------------------------------------------------------------------------
    def warm_up(self) -> None:
        """Run the setpoint path once off the wire (loads the compiled kernel, pymavlink's codecs),
        so the first real setpoint does not pay for it. Leaves no state behind."""
        from velscale.logs.block import make_block

        make_block(self.core.spec).step(1.0, np.zeros(4))
        msg = self._setpoint_cls(0, 1, 1, 1, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0)
        parser = self._mavlink.MAVLink(None)
        buf = bytes(msg.pack(self._mavlink.MAVLink(None)))
        for m in parser.parse_buffer(buf) or []:
            m.get_header()
            self._setpoint_cls(m.time_boot_ms, 1, 1, 1, 0, 0, 0, 0, 0.0, 0, 0, 0, 0, 0, 0, 0).pack(
                self._mavlink.MAVLink(None)
            )
        np.percentile(np.zeros(3), 50)

    def wakeup_fd(self) -> int:
        """A file descriptor for `signal.set_wakeup_fd`: a signal then interrupts `poll` at once."""
        return self._wake_w.fileno()

    def stop(self) -> None:
        """Ask `serve` to return (safe from a signal handler)."""
        self.stopping = True
        with contextlib.suppress(OSError):
            self._wake_w.send(b"\0")

    def poll(self, timeout: float) -> int:
        """Wait up to `timeout` s for datagrams or the next braking sample; handle them.

        Returns
        -------
        int
            Datagrams handled plus braking setpoints sent.
        """
        due = self.core.due()
        wait = timeout
        if due is not None:
            wait = max(0.0, min(timeout, due - self.clock()))
        for end in (self.offboard, self.autopilot):
            if isinstance(end, TcpEndpoint):
                end.maintain()  # a ``tcp:`` end whose peer closed connects again
        ends: list[Any] = [e for e in (self.offboard, self.autopilot) if e.fileno() >= 0]
        r, _, _ = select.select([*ends, self._wake_r], [], [], wait)
        handled = 0
        if self._wake_r in r:
            try:
                while self._wake_r.recv(4096):
                    pass
            except (BlockingIOError, InterruptedError):
                pass
        if self.offboard in r:
            handled += self._drain(self.offboard)
        if self.autopilot in r:
            handled += self._drain(self.autopilot)
        due = self.core.due()
        if due is not None:
            now = self.clock()
            if now >= due:
                self._send_brake(now)
                handled += 1
        return handled

    def serve(
        self,
        *,
        max_datagrams: int | None = None,
        duration: float | None = None,
        tick: float = 0.1,
    ) -> None:
        """Run `poll` until `stop`, `max_datagrams` handled or `duration` s (by `clock`) passed."""
        end = None if duration is None else self.clock() + duration
        done = 0
        while not self.stopping:
            if end is not None:
                left = end - self.clock()
                if left <= 0:
                    break
                done += self.poll(min(tick, left))
            else:
                done += self.poll(tick)
            if max_datagrams is not None and done >= max_datagrams:
                break

    def close(self) -> None:
        """Close both endpoints."""
        self.offboard.close()
        self.autopilot.close()
        self._wake_r.close()
        self._wake_w.close()

    # -------------------------------------------------------------------------------------------
    def _drain(self, end: Endpoint | TcpEndpoint) -> int:
        n = 0
        from_offboard = end is self.offboard
        while True:
            data = end.recv()
            if data is None:
                return n
            t_ns = time.perf_counter_ns()
            n += 1
            if from_offboard:
                self._from_offboard(data, t_ns)
            else:
                self._from_autopilot(data)

    def _parse(self, parser: Any, data: bytes, counts: Counter[str], stream: bool) -> list[Any]:
        try:
            msgs = parser.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some malformed frames even when robust
            msgs = []
        if not msgs and not stream:  # on a stream the bytes may end inside a frame
            counts["UNPARSED_DATAGRAM"] += 1
        for m in msgs:
            counts[m.get_type()] += 1
        return msgs

    def _from_autopilot(self, data: bytes) -> None:
        stream = self.autopilot.stream
        msgs = self._parse(self._parse_ap, data, self.to_offboard, stream)
        if stream:  # the frames pymavlink completed, each as received
            data = b"".join(bytes(m.get_msgbuf()) for m in msgs)
            if not data:
                return
        if self.offboard.send(data):
            for m in msgs:
                self.sent_to_offboard[m.get_type()] += 1
            if not msgs:
                self.sent_to_offboard["UNPARSED_DATAGRAM"] += 1
        else:
            self.no_peer_dropped += 1

    def _from_offboard(self, data: bytes, t_recv_ns: int) -> None:
        stream = self.offboard.stream
        msgs = self._parse(self._parse_off, data, self.to_autopilot, stream)
        if stream:  # the frames pymavlink completed, each as received
            data = b"".join(bytes(m.get_msgbuf()) for m in msgs)
            if not data:
                return
        if not any(m.get_msgId() == _SETPOINT_ID for m in msgs):
            self.autopilot.send(data)  # byte for byte
            for m in msgs:
                self.sent_to_autopilot[m.get_type()] += 1
            if not msgs:
                self.sent_to_autopilot["UNPARSED_DATAGRAM"] += 1
            return
        t = self.clock()
        scaled = False
        out = bytearray()
        for m in msgs:
            if m.get_msgId() == _SETPOINT_ID:
                buf = self._scale(m, t)
                scaled = scaled or buf is not None
                out += m.get_msgbuf() if buf is None else buf
            else:
                out += m.get_msgbuf()
            self.sent_to_autopilot[m.get_type()] += 1
        if not scaled:  # nothing rewritten: the datagram as received (also any stray bytes)
            self.autopilot.send(data)
            return
        self.autopilot.send(bytes(out))
        self._record_latency(time.perf_counter_ns() - t_recv_ns)

    def _scale(self, m: Any, t: float) -> bytes | None:
        if m.coordinate_frame not in SCALED_FRAMES:
            self.unscaled_frame += 1
            return None
        mask = int(m.type_mask)
        if all(mask & b for b in _VEL_IGNORE):
            self.no_velocity += 1
            return None
        if m.get_signed():
            self.signed_passed += 1  # a signed message cannot be re-signed without the key
            return None
        cmd = np.array(
            [
                0.0 if mask & _VEL_IGNORE[0] else m.vx,
                0.0 if mask & _VEL_IGNORE[1] else m.vy,
                0.0 if mask & _VEL_IGNORE[2] else m.vz,
                0.0 if mask & _YAW_RATE_IGNORE else m.yaw_rate,
            ],
            dtype=np.float64,
        )
        if not np.isfinite(cmd).all():
            cmd = np.where(np.isfinite(cmd), cmd, 0.0)  # a NaN field means "not commanded"
        res = self.core.setpoint(t, cmd)
        v = res.nu_s
        new = self._setpoint_cls(
            m.time_boot_ms,
            m.target_system,
            m.target_component,
            m.coordinate_frame,
            mask,
            m.x,
            m.y,
            m.z,
            float(v[0]),
            float(v[1]),
            float(v[2]),
            m.afx,
            m.afy,
            m.afz,
            m.yaw,
            float(v[3]),
        )
        hdr = m.get_header()
        enc = self._enc
        enc.seq, enc.srcSystem, enc.srcComponent = hdr.seq, hdr.srcSystem, hdr.srcComponent
        v1 = m.get_msgbuf()[0] == 0xFE
        buf = new.pack(enc, force_mavlink1=v1)
        self._template = new
        self._template_t = t
        return bytes(buf)

    def _send_brake(self, now: float) -> None:
        res = self.core.brake(now)
        tmpl = self._template
        if tmpl is None:
            return
        v = res.nu_s
        elapsed_ms = round((now - self._template_t) * 1000.0)
        msg = self._setpoint_cls(
            (int(tmpl.time_boot_ms) + elapsed_ms) & 0xFFFFFFFF,
            tmpl.target_system,
            tmpl.target_component,
            tmpl.coordinate_frame,
            BRAKE_TYPE_MASK,
            0.0,
            0.0,
            0.0,
            float(v[0]),
            float(v[1]),
            float(v[2]),
            0.0,
            0.0,
            0.0,
            0.0,
            float(v[3]),
        )
        enc = self._enc
        enc.seq = (enc.seq + 1) & 0xFF
        self.autopilot.send(bytes(msg.pack(enc)))
        self.sent_to_autopilot["SET_POSITION_TARGET_LOCAL_NED (braking)"] += 1

    def _record_latency(self, ns: int) -> None:
        if self._n_lat == self._lat.shape[0]:
            self._lat = np.concatenate([self._lat, np.empty_like(self._lat)])
        self._lat[self._n_lat] = ns
        self._n_lat += 1

    # -------------------------------------------------------------------------------------------
    def latencies_us(self) -> np.ndarray:
        """Added latency of every scaled setpoint, µs."""
        return self._lat[: self._n_lat] / 1000.0

    def stats(self) -> dict[str, Any]:
        """Counts per message type and direction, scaling, braking and latency, JSON-ready."""
        lat = self.latencies_us()
        core = self.core
        return {
            "offboard_to_autopilot_in": dict(sorted(self.to_autopilot.items())),
            "offboard_to_autopilot_out": dict(sorted(self.sent_to_autopilot.items())),
            "autopilot_to_offboard_in": dict(sorted(self.to_offboard.items())),
            "autopilot_to_offboard_out": dict(sorted(self.sent_to_offboard.items())),
            "autopilot_to_offboard_dropped_no_peer": self.no_peer_dropped,
            "setpoints_scaled": core.scaled,
            "setpoints_passed_unscaled_frame": self.unscaled_frame,
            "setpoints_passed_without_velocity": self.no_velocity,
            "setpoints_passed_signed": self.signed_passed,
            "limited_per_axis": {
                a: {"amplitude": int(core.amp_limited[i]), "rate": int(core.rate_limited[i])}
                for i, a in enumerate(AXES)
            },
            "braking_episodes": core.episodes,
            "braking_setpoints": core.brake_samples,
            "latency_us": {
                "count": int(lat.size),
                "p50": float(np.percentile(lat, 50)) if lat.size else None,
                "p99": float(np.percentile(lat, 99)) if lat.size else None,
                "max": float(lat.max()) if lat.size else None,
            },
        }
