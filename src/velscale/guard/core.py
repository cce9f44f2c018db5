r"""The guard's logic without sockets or clocks: scale offboard velocity setpoints, brake when stale.

`GuardCore` holds one scaling block (`velscale.logs.block.make_block`) over the four commanded axes
of a ``SET_POSITION_TARGET_LOCAL_NED`` velocity setpoint, (vx, vy, vz, yaw_rate) [m/s, rad/s]. Every
setpoint is one sample of the block at its arrival time t, so τ_s = t − t_prev is the measured
interval (eq. 13, Remark 3). Times come in as arguments: the proxy passes a monotonic clock, tests
pass scripted times.

Stale commands: the block is made with the guard's ``timeout`` (`velscale.scaling.VelocityScaler`,
issue 8 item 7). When no setpoint arrived for ``timeout`` s, the guard emits braking samples every
1/``rate`` s (`due` says when), each ``block.tick(t)``: target zero velocity, braking at the
deceleration limits a_decel, then holding zero. The first braking sample starts from the output the
autopilot held over the silence (`velscale.logs.block.start_braking`), one period before it; a fresh
setpoint resumes from the current output (the block is not reset then, so the output never jumps).
The first setpoint is scaled from a zero output one braking period earlier (nothing was commanded
before it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.logs.block import BlockSpec, make_block, start_braking

__all__ = ["AXES", "GuardCore", "SetpointResult"]

#: The commanded fields of the setpoint, in block order.
AXES = ("vx", "vy", "vz", "yaw_rate")


@dataclass(frozen=True, slots=True)
class SetpointResult:
    """One scaled sample: the output (vx, vy, vz, yaw_rate) and the block's masks."""

    nu_s: FloatArray
    amp_mask: int
    rate_mask: int
    braking: bool


class GuardCore:
    """Scaling and stale-command braking for one offboard stream.

    Parameters
    ----------
    spec : BlockSpec
        Method and limits of the four axes (vx, vy, vz, yaw_rate).
    rate : float
        Braking rate, Hz (> 0; PX4 leaves offboard below 2 Hz).
    timeout : float or None
        Seconds without a setpoint before braking; None never brakes.
    """

    def __init__(self, spec: BlockSpec, *, rate: float = 20.0, timeout: float | None = 0.5):
        if len(spec.axes) != 4:
            raise ValueError(f"the guard scales 4 axes {AXES}, the limits have {len(spec.axes)}")
        if not (np.isfinite(rate) and rate > 0):
            raise ValueError(f"rate = {rate!r} must be finite and > 0 (Hz)")
        self.spec = spec
        self.period = 1.0 / float(rate)
        self.timeout = timeout
        self.block: Any = None
        self.last_setpoint: float | None = None
        self.next_brake: float | None = None
        self.braking = False
        self.episodes = 0
        self.brake_samples = 0
        self.scaled = 0
        self.amp_limited = np.zeros(4, dtype=np.int64)
        self.rate_limited = np.zeros(4, dtype=np.int64)

    def setpoint(self, t: float, command: FloatArray) -> SetpointResult:
        """Scale the command (vx, vy, vz, yaw_rate) that arrived at time `t` (s, increasing)."""
        if self.block is None:
            timeout = math.inf if self.timeout is None else self.timeout
            self.block = make_block(self.spec, t0=t - self.period, timeout=timeout)
        elif t <= self.block.t:  # two arrivals within the clock's resolution: no time passed
            t = float(np.nextafter(self.block.t, np.inf))
        res = self.block.step(float(t), command)
        self.last_setpoint = t
        self.braking = False
        self.next_brake = None if self.timeout is None else t + self.timeout
        self.scaled += 1
        self._count(res)
        return SetpointResult(res.nu_s, int(res.amp_mask), int(res.rate_mask), False)

    def due(self) -> float | None:
        """Time of the next braking sample, s (None when no setpoint yet or no timeout)."""
        return self.next_brake

    def brake(self, t: float) -> SetpointResult:
        """The braking sample at time `t` (call when ``t >= due()``)."""
        if self.block is None or self.next_brake is None:
            raise RuntimeError("brake() before a setpoint or without a timeout")
        assert self.timeout is not None
        if not self.braking:  # the autopilot held the last setpoint until now: brake from it,
            self.braking = True  # one period per step (not one step over the whole silence)
            self.episodes += 1
            res = start_braking(self.block, float(t), self.period, self.timeout)
        else:
            t = max(float(t), float(np.nextafter(self.block.t, np.inf)))
            res = self.block.tick(t)
        self.brake_samples += 1
        nxt = self.next_brake + self.period
        self.next_brake = nxt if nxt > t else t + self.period  # no burst after a stall
        return SetpointResult(res.nu_s, int(res.amp_mask), int(res.rate_mask), True)

    def _count(self, res: Any) -> None:
        for i in range(4):
            if (res.amp_mask >> i) & 1:
                self.amp_limited[i] += 1
            if (res.rate_mask >> i) & 1:
                self.rate_limited[i] += 1
