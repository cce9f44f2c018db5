"""``velscale guard``: a MAVLink offboard proxy that scales velocity setpoints on their way to the
autopilot and brakes when they stop (`velscale.guard.core` the logic, `velscale.guard.proxy` the
sockets). Needs the optional extra ``velscale[mavlink]`` (pymavlink)."""

from velscale.guard.core import AXES, GuardCore
from velscale.guard.proxy import Endpoint, Guard, open_endpoint

__all__ = ["AXES", "Endpoint", "Guard", "GuardCore", "open_endpoint"]
