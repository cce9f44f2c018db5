"""The vehicle: Euler-angle kinematics J(η) (paper eq. 1-4, spec §1), the 6-DOF rigid-body model
(spec §2, Fossen's standard equations), the presets `SIM` and `AIRSHIP`, and a fixed-step RK4 plant.

The compiled kernels (`velscale.vehicle._kernels`) are what the simulator calls; the functions and the
`RigidBody` methods here are checked NumPy-friendly wrappers around them::

    from velscale.vehicle import SIM, jacobian
    deta, dnu = SIM.dynamics(eta, nu, tau)
"""

from velscale.vehicle.kinematics import (
    THETA_GUARD,
    body_axis,
    euler_rate_matrix,
    euler_rate_matrix_inv,
    jacobian,
    jacobian_inv,
    rotation_matrix,
)
from velscale.vehicle.model import RigidBody
from velscale.vehicle.presets import AIRSHIP, G_STD, RHO_AIR, SIM, airship, lamb_factors

__all__ = [
    "AIRSHIP",
    "G_STD",
    "RHO_AIR",
    "SIM",
    "THETA_GUARD",
    "RigidBody",
    "airship",
    "body_axis",
    "euler_rate_matrix",
    "euler_rate_matrix_inv",
    "jacobian",
    "jacobian_inv",
    "lamb_factors",
    "rotation_matrix",
]
