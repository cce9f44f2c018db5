"""The paper's simulation studies: reference trajectories, scenarios, the closed loop, metrics, results.

The closed loop is the cascade of the paper's Fig. 2 — VFO kinematic controller → velocity scaling →
error-based ADR → 6-DOF plant — with the timing of the controller spec §3, compiled with Numba::

    from velscale.sim import paper_simulation, simulate

    result = simulate(paper_simulation("I"))        # §4 study, 50 s, tau_s = 0.01 s
    print(result.metrics(5, 50))                    # J_p, J_o, J_tau of eq. 29-31 (Table 1)
    result.save("run.npz")

`Scenario` is a frozen dataclass (``scenario.replace(method="II", nominal_mass_scale=0.7)``) that also
loads from TOML (`load_scenario`, see ``examples/*.toml``).
"""

from velscale.sim.metrics import Metrics, mean_over_window, performance_indices, tracking_errors
from velscale.sim.paper import paper_experiment, paper_simulation
from velscale.sim.results import SimResult
from velscale.sim.scenario import (
    METHODS,
    MeasurementNoise,
    SamplingJitter,
    Scenario,
    load_scenario,
)
from velscale.sim.simulate import controller_for, sample_times, simulate
from velscale.sim.spline_trajectories import (
    SampledTrajectory,
    TableTrajectory,
    WaypointsTrajectory,
)
from velscale.sim.stepping import Plant, simulate_stepwise
from velscale.sim.trajectories import (
    TRAJECTORY_KINDS,
    ExperimentTrajectory,
    HelixTrajectory,
    Reference,
    SimulationTrajectory,
    Trajectory,
    desired_angles,
    register_trajectory,
    wrap_angle,
)

__all__ = [
    "METHODS",
    "TRAJECTORY_KINDS",
    "ExperimentTrajectory",
    "HelixTrajectory",
    "MeasurementNoise",
    "Metrics",
    "Plant",
    "Reference",
    "SampledTrajectory",
    "SamplingJitter",
    "Scenario",
    "SimResult",
    "SimulationTrajectory",
    "TableTrajectory",
    "Trajectory",
    "WaypointsTrajectory",
    "controller_for",
    "desired_angles",
    "load_scenario",
    "mean_over_window",
    "paper_experiment",
    "paper_simulation",
    "performance_indices",
    "register_trajectory",
    "sample_times",
    "simulate",
    "simulate_stepwise",
    "tracking_errors",
    "wrap_angle",
]
