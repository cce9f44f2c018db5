"""velscale — scaling of commanded velocities in cascaded controllers of torpedo-like vehicles.

Reference implementation of K. Łakomy and M. M. Michałek, *Scaling of commanded signals in a cascade
control system addressing velocity and acceleration limitations of robotic UAVs*: the velocity-scaling
block (paper eq. 9-22) between a kinematic (VFO) and a dynamic (ADR) loop, the cascaded controller, a
6-DOF rigid-body vehicle and the paper's simulation and experiment studies.

The scaling block is usable on its own::

    from velscale.scaling import ScalingLimits, VelocityScaler

Subpackages
-----------
scaling
    Limits, the pure scaling laws (saturation, method I, method II), the stateful `VelocityScaler`.
vehicle
    Kinematics J(η) and the 6-DOF rigid-body model with presets.
control
    VFO kinematic controller, extended state observer, ADR dynamic controller.
sim
    Reference trajectories, the closed loop, metrics and the paper's scenarios.
"""

from velscale.errors import (
    ConfigError,
    DivergenceError,
    MissingExtraError,
    SingularityError,
    ValidationError,
    VelscaleError,
)

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "DivergenceError",
    "MissingExtraError",
    "SingularityError",
    "ValidationError",
    "VelscaleError",
    "__version__",
]
