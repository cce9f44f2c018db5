"""The paper's two scenarios as `Scenario` records: the §4 simulation study and the §5 airship
experiment, with the settings the spec reconstructs (spec §2, §9).

The simulation study has two setups (`SIMULATION_SETUPS`): ``"spec"``, the settings of spec §9 (the
default), and ``"table1-fit"``, an *inferred* alternative found by a search (issue 10 study 2,
``examples/sweeps/table1_fit_search.py``) whose absolute J_p, J_o (read against the VFO's aim,
``orientation="aim"``) and J_τ come close to the paper's Table 1. Neither is stated by the paper.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from velscale.control.gains import ADR_AIRSHIP, ADR_SIM, VFO_AIRSHIP, VFO_SIM
from velscale.scaling.limits import ScalingLimits
from velscale.scaling.registry import canonical_method
from velscale.sim.scenario import MeasurementNoise, SamplingJitter, Scenario
from velscale.sim.trajectories import ExperimentTrajectory, SimulationTrajectory
from velscale.vehicle import AIRSHIP, SIM

__all__ = [
    "SIMULATION_SETUPS",
    "SLOW_ZONE",
    "TABLE1_FIT",
    "TABLE1_FIT_ORIENTATION",
    "paper_experiment",
    "paper_simulation",
    "paper_slow_zone",
    "table1_fit_scenario",
]

#: The setups of `paper_simulation`: spec §9 (default) and the inferred Table 1 fit.
SIMULATION_SETUPS = ("spec", "table1-fit")

#: The e_o reading under which "table1-fit" matches Table 1 (`velscale.sim.metrics`).
TABLE1_FIT_ORIENTATION = "aim"

#: Parameters of the inferred "table1-fit" setup (`table1_fit_scenario`; found by
#: examples/sweeps/table1_fit_search.py, inferred, not from the paper).
TABLE1_FIT: dict[str, Any] = {
    "d": 8.219,
    "beta": -2.866,
    "dz": -2.206,
    "dpsi": 2.926,
    "net": 9.424,
    "I_py": 0.8,
    "M_A": 0.4,
    "k_p": 2.0,
    "omega_o": 72.88,
    "omega_c": 9.514,
    "bumpless": False,
}

#: Sampling interval of the "table1-fit" setup, s (spec §10: a 0.0002 steady state needs ω_o ≈ 100
#: rad/s, which the forward-Euler ESO wants at τ_s ≈ 1 ms).
TABLE1_FIT_DT = 0.001


def table1_fit_scenario(method: str = "I", **params: Any) -> Scenario:
    """The simulation study with the search parameters of the Table 1 fit (spec §10; inferred).

    The spec §9 scenario (`paper_simulation`) with τ_s = 1 ms and:

    - η₀ = [p_d(5) − d·(cos β, sin β, 0) − (0, 0, dz), 0, 0, β + δψ]: `d` m from the reference's
      position at T_start = 5 s along the bearing β, `dz` m higher (NED z down: −dz), heading β + δψ;
    - the net weight W − B_f = `net` N (B_f = W − net), the vehicle free while dormant;
    - pitch and yaw rigid-body inertia times `I_py`, added mass times `M_A` (the controller's model
      follows the plant);
    - k_p = `k_p` with k_a = k_φ = 2 k_p (spec §4.5), ω_o = `omega_o`, ω_c = `omega_c` (spec §6);
    - `bumpless` start (spec §3).

    Parameters
    ----------
    method : {"I", "II", "saturation", "none"}
        Scaling method.
    **params
        The keys of `TABLE1_FIT` (any missing one takes its `TABLE1_FIT` value): d (m), beta (rad),
        dz (m), dpsi (rad), net (N), I_py, M_A (dimensionless), k_p (1/s), omega_o, omega_c (rad/s),
        bumpless (bool).

    Returns
    -------
    Scenario
        Named ``"paper-simulation-table1-fit"``.
    """
    from velscale.control.gains import ADRGains, VFOGains
    from velscale.errors import ValidationError

    unknown = sorted(set(params) - set(TABLE1_FIT))
    if unknown:
        raise ValidationError(
            f"table1_fit_scenario: unknown parameter {unknown[0]!r}; use {sorted(TABLE1_FIT)}"
        )
    p = {**TABLE1_FIT, **params}
    d, beta, dz, dpsi = (float(p[k]) for k in ("d", "beta", "dz", "dpsi"))
    p5 = SimulationTrajectory()(np.array([5.0])).p[0]
    eta0 = np.array(
        [p5[0] - d * math.cos(beta), p5[1] - d * math.sin(beta), p5[2] - dz, 0.0, 0.0, beta + dpsi]
    )
    inertia = SIM.I_b * np.array([1.0, float(p["I_py"]), float(p["I_py"])])
    vehicle = SIM.replace(B_f=SIM.W - float(p["net"]), I_b=inertia, M_A=SIM.M_A * float(p["M_A"]))
    k_p = float(p["k_p"])
    return paper_simulation(
        method,
        name="paper-simulation-table1-fit",
        vehicle=vehicle,
        eta0=eta0,
        dt=TABLE1_FIT_DT,
        vfo_gains=VFOGains(k_p=k_p, k_a=2.0 * k_p, k_phi=2.0 * k_p),
        adr_gains=ADRGains(omega_c=float(p["omega_c"]), omega_o=float(p["omega_o"])),
        bumpless=bool(p["bumpless"]),
    )


def paper_limits(nu_max: Any, a_max: Any, method: str, omega_c: float) -> ScalingLimits:
    """The paper's limits ν_im, a_im (eq. 9-10); for "I-jerk" (issue 11, not in the paper) also the
    jerk bound j_im = ω_c a_im [this project's choice]: the rate then ramps to a_im in 1/ω_c, the
    time constant of the ADR loop (ω_c its controller bandwidth, rad/s), which follows a change of
    the commanded acceleration on about that scale; faster changes it cannot follow anyway. Chosen
    from the loop, not from the experiment's figures (override with ``limits=``)."""
    if canonical_method(method) != "I-jerk":
        return ScalingLimits(nu_max=nu_max, a_max=a_max)
    return ScalingLimits(nu_max=nu_max, a_max=a_max, j_max=omega_c * np.asarray(a_max))


def paper_simulation(method: str = "I", *, setup: str = "spec", **overrides: Any) -> Scenario:
    """The paper's simulation study (§4, Table 1, Fig. 4) with the settings of spec §9.

    With ``setup="table1-fit"``, the inferred alternative `table1_fit_scenario` (`TABLE1_FIT`; module
    docstring) instead: it matches Table 1's absolute numbers when J_o is read against the VFO's aim
    (``SimResult.metrics(orientation="aim")``). It is inferred from Table 1, not stated by the paper.

    SIM vehicle (spec §2, S_act = I₆), reference eq. 24, ν_im = a_im = 1 (i = 1..4), gains k_p = 1,
    k_a = k_φ = 2, ω_c = 7, ω_o = 35, τ_s = 0.01 s with RK4 in 5 substeps, T_start = 5 s, 50 s,
    σ = +1, η₀ = [−6, −6, −2, 0, 0, 0] (a guess calibrated to J_p^{5,50} ≈ 2, spec §9), ν₀ = 0.

    Parameters
    ----------
    method : {"I", "II", "saturation", "none", "I-jerk"}
        Scaling method ("I-jerk": j_max of `paper_limits`).
    setup : {"spec", "table1-fit"}
        Spec §9's settings (default) or the inferred Table 1 fit.
    **overrides
        Any `Scenario` field, e.g. ``nominal_mass_scale=0.7`` or ``tau_dist=[1, 0.5, 0, 0, 0, 0.2]``.

    Notes
    -----
    Reconstructed, not from the paper: the vehicle parameters (spec §2 SIM), the gains (spec §4.5, §6)
    and η₀ (spec §9); the paper states the trajectory, the limits, T_start and the horizon.
    """
    if setup not in SIMULATION_SETUPS:
        from velscale.errors import ValidationError

        raise ValidationError(
            f"setup = {setup!r} is not a setup of the simulation study; use one of "
            f"{', '.join(repr(s) for s in SIMULATION_SETUPS)}"
        )
    if setup == "table1-fit":
        sc = table1_fit_scenario(method)
        return sc.replace(**overrides) if overrides else sc
    sc = Scenario(
        name="paper-simulation",
        vehicle=SIM,
        limits=paper_limits(np.full(4, 1.0), np.full(4, 1.0), method, ADR_SIM.omega_c),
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
    method : {"I", "II", "saturation", "none", "I-jerk"}
        Scaling method ("I-jerk": j_max of `paper_limits`).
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
        limits=paper_limits(
            np.array([0.25, 0.2, 0.2, 0.2]),
            np.array([0.1, 0.4, 0.4, 0.4]),
            method,
            ADR_AIRSHIP.omega_c,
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


#: The slow zone of `paper_slow_zone` (issue 8 item 8; this project's variant, not in the paper):
#: entered at ``t_in`` s, left at ``t_out`` s; inside it ν_1m is ``factor`` × the paper's 0.25 m/s and
#: u_s brakes at ``a_decel`` m/s² (a_1m stays 0.1 m/s² for speeding up); the eq. 32 reference runs at
#: ``v`` m/s, faster than the zone's limit, so that the lowered limit binds.
SLOW_ZONE: dict[str, float] = {
    "t_in": 30.0,
    "t_out": 40.0,
    "factor": 0.5,
    "a_decel": 0.05,
    "v": 0.15,
}


def paper_slow_zone(
    method: str = "I", noise: bool = True, seed: int = 0, **overrides: Any
) -> Scenario:
    """The airship experiment with a slow zone: ν_1m halves from t = 30 s to t = 40 s (issue 8 item 8).

    `paper_experiment` with two changes, both this project's (not the paper's):

    - the eq. 32 reference runs at v = 0.15 m/s instead of 0.1 m/s. With the paper's 0.1 m/s the
      airship flies u_s ≈ 0.10 m/s at t = 30 s, below the halved limit 0.125 m/s, and the zone would
      change nothing; at 0.15 m/s it is tracking at ≈ 0.153 m/s when it enters the zone;
    - a limit schedule (`Scenario.limit_schedule`): from t = 30 s ν_1m = 0.125 m/s with a braking limit
      a_decel,1 = 0.05 m/s² (half of a_1m: the airship brakes gently), from t = 40 s the paper's limits
      again. From an output above the new box the scaler ramps down at a_decel
      (`velscale.scaling.VelocityScaler.set_limits`). Inside the zone the reference (0.15 m/s) is
      faster than the limit, so the position error grows there and shrinks after the zone.

    Parameters
    ----------
    method : {"I", "II", "saturation", "none"}
        Scaling method ("I-jerk" is refused: its block cannot ramp into a lowered box yet).
    noise : bool
        Measurement noise and sampling jitter on (True) or both off.
    seed : int
        Seed of the noise and jitter generator.
    **overrides
        Any `Scenario` field. With ``t_end``, schedule entries after it are dropped.

    Returns
    -------
    Scenario
        Named ``"paper-slow-zone"``; the zone's numbers are `SLOW_ZONE`.
    """
    from velscale.errors import ValidationError
    from velscale.scaling import canonical_method

    if canonical_method(method) == "I-jerk":
        raise ValidationError(
            "method = 'I-jerk' cannot run the slow zone: its block does not ramp into a lowered "
            "box yet (VelocityScaler.set_limits refuses a memory outside it); use I, II or saturation"
        )
    z = SLOW_ZONE
    base = paper_experiment(method, noise=noise, seed=seed)
    lim = base.limits
    nu_zone = lim.nu_max.copy()
    nu_zone[0] *= z["factor"]
    a_decel = lim.a_max.copy()
    a_decel[0] = z["a_decel"]
    zone = ScalingLimits(nu_zone, lim.a_max, a_decel=a_decel, j_max=lim.j_max)
    t_end = float(overrides.get("t_end", base.t_end))
    schedule = tuple((t, x) for t, x in ((z["t_in"], zone), (z["t_out"], lim)) if t <= t_end)
    sc = base.replace(
        name="paper-slow-zone",
        trajectory=ExperimentTrajectory(v=z["v"]),
        limit_schedule=schedule,
        t_end=t_end,
    )
    overrides.pop("t_end", None)
    return sc.replace(**overrides) if overrides else sc
