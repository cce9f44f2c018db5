"""The paper's two scenarios as `Scenario` records: the §4 simulation study and the §5 airship
experiment, with the settings the spec reconstructs (spec §2, §9).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from velscale.control.gains import ADR_AIRSHIP, ADR_SIM, VFO_AIRSHIP, VFO_SIM
from velscale.scaling.limits import ScalingLimits
from velscale.sim.scenario import MeasurementNoise, SamplingJitter, Scenario
from velscale.sim.trajectories import ExperimentTrajectory, SimulationTrajectory
from velscale.vehicle import AIRSHIP, SIM

__all__ = ["paper_experiment", "paper_simulation"]


def paper_simulation(method: str = "I", **overrides: Any) -> Scenario:
    """The paper's simulation study (§4, Table 1, Fig. 4) with the settings of spec §9.

    SIM vehicle (spec §2, S_act = I₆), reference eq. 24, ν_im = a_im = 1 (i = 1..4), gains k_p = 1,
    k_a = k_φ = 2, ω_c = 7, ω_o = 35, τ_s = 0.01 s with RK4 in 5 substeps, T_start = 5 s, 50 s,
    σ = +1, η₀ = [−6, −6, −2, 0, 0, 0] (a guess calibrated to J_p^{5,50} ≈ 2, spec §9), ν₀ = 0.

    Parameters
    ----------
    method : {"I", "II", "saturation", "none"}
        Scaling method.
    **overrides
        Any `Scenario` field, e.g. ``nominal_mass_scale=0.7`` or ``tau_dist=[1, 0.5, 0, 0, 0, 0.2]``.

    Notes
    -----
    Reconstructed, not from the paper: the vehicle parameters (spec §2 SIM), the gains (spec §4.5, §6)
    and η₀ (spec §9); the paper states the trajectory, the limits, T_start and the horizon.
    """
    sc = Scenario(
        name="paper-simulation",
        vehicle=SIM,
        limits=ScalingLimits(nu_max=np.full(4, 1.0), a_max=np.full(4, 1.0)),
        trajectory=SimulationTrajectory(),
        method=method,
        vfo_gains=VFO_SIM,
        adr_gains=ADR_SIM,
        eta0=np.array([-6.0, -6.0, -2.0, 0.0, 0.0, 0.0]),
        nu0=np.zeros(6),
        t_end=50.0,
        dt=0.01,
        n_sub=5,
        t_start=5.0,
        sigma=1,
    )
    return sc.replace(**overrides) if overrides else sc


def paper_experiment(
    method: str = "I", noise: bool = True, seed: int = 0, **overrides: Any
) -> Scenario:
    """The paper's airship experiment (§5, Fig. 6, Table 3) in simulation, spec §2 AIR and §9.

    AIRSHIP vehicle (S_act = diag(1, 0, 1, 0, 1, 1): no sway force, roll passive), reference eq. 32,
    limits ν_1m = 0.25 m/s, a_1m = 0.1 m/s², ν_im = 0.2 rad/s, a_im = 0.4 rad/s² (i = 2..4), gains
    k_p = 0.5, k_a = k_φ = 1, ω_c = 2, ω_o = 10, τ_s = 0.006 s (≈165 Hz, Table 3), 60 s (a guess),
    T_start = 5 s, η₀ = [0, −0.6, 0.8, 0, 0, 0], bumpless start. With `noise`, motion-capture noise
    σ = 1 mm and 0.2° (spec §9) and Gaussian sampling jitter with σ = 0.3 ms (Table 3, method I); the
    measured interval is what the controller uses.

    Parameters
    ----------
    method : {"I", "II", "saturation", "none"}
        Scaling method.
    noise : bool
        Measurement noise and sampling jitter on (True) or both off.
    seed : int
        Seed of the noise and jitter generator.
    **overrides
        Any `Scenario` field (e.g. ``jitter=SamplingJitter()`` to keep noise but drop jitter).

    Notes
    -----
    Reconstructed, not from the paper: the airship parameters (spec §2 AIR), the gains, η₀, the 60-s
    horizon (spec §9 guesses), the noise levels (spec §9) and the jitter model — the paper gives only
    the mean rate and σ_s of the sampling interval (Table 3), so δ_k is taken Gaussian and independent.
    """
    sc = Scenario(
        name="paper-experiment",
        vehicle=AIRSHIP,
        limits=ScalingLimits(
            nu_max=np.array([0.25, 0.2, 0.2, 0.2]), a_max=np.array([0.1, 0.4, 0.4, 0.4])
        ),
        trajectory=ExperimentTrajectory(),
        method=method,
        vfo_gains=VFO_AIRSHIP,
        adr_gains=ADR_AIRSHIP,
        eta0=np.array([0.0, -0.6, 0.8, 0.0, 0.0, 0.0]),
        nu0=np.zeros(6),
        t_end=60.0,
        dt=0.006,
        n_sub=5,
        t_start=5.0,
        sigma=1,
        noise=MeasurementNoise(position_std=1e-3, angle_std=math.radians(0.2))
        if noise
        else MeasurementNoise(),
        jitter=SamplingJitter(kind="normal", scale=3e-4) if noise else SamplingJitter(),
        seed=seed,
        bumpless=True,
    )
    return sc.replace(**overrides) if overrides else sc
