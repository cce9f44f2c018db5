"""``velscale guard``: a MAVLink offboard proxy that scales velocity setpoints on their way to the
autopilot and brakes when they stop (`velscale.guard.core` the logic, `velscale.guard.proxy` the
loop, `velscale.guard.endpoints` the UDP and TCP ends). Needs the optional extra
``velscale[mavlink]`` (pymavlink)."""

from velscale.guard.core import AXES, GuardCore
from velscale.guard.endpoints import Endpoint, TcpEndpoint, open_endpoint
from velscale.guard.proxy import Guard

__all__ = ["AXES", "Endpoint", "Guard", "GuardCore", "TcpEndpoint", "open_endpoint"]
