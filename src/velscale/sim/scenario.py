"""Scenarios: everything one closed-loop run needs, as a frozen, validated record.

A `Scenario` fixes the vehicle (plant), the controller's nominal model, gains and limits, the scaling
method, the reference trajectory, the initial state, the time grid (τ_s, RK4 substeps, horizon, T_start)
and the optional disturbance, measurement noise and sampling-interval jitter. `paper_simulation()` is
the paper's §4 study (Table 1, Fig. 4) and `paper_experiment()` its §5 airship experiment (Fig. 6,
Table 3) as far as the spec reconstructs them (spec §2, §9). Change anything with
``dataclasses.replace(scenario, ...)`` (or `Scenario.replace`); every change is validated again.

Scenarios also load from TOML (`load_scenario`, `Scenario.from_toml`); see `examples/*.toml` and
`Scenario.from_dict` for the schema, which lives in `velscale.sim._schema`. Errors name the key:
``limits.a_max[2] = -1 must be > 0 (rad/s^2)``. The paper's two scenarios are in `velscale.sim.paper`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from velscale._validate import finite_array, positive_int, readonly
from velscale.control.gains import ADR_SIM, VFO_SIM, ADRGains, VFOGains
from velscale.errors import ValidationError
from velscale.scaling.limits import ScalingLimits
from velscale.scaling.registry import canonical_method, law_names
from velscale.sim._config import number
from velscale.sim._limits import check_reduced, check_schedule, limits_dict
from velscale.sim.trajectories import (
    Trajectory,
)
from velscale.vehicle import AIRSHIP, SIM, THETA_GUARD, RigidBody

FloatArray = NDArray[np.float64]

__all__ = [
    "MAX_SAMPLES",
    "METHODS",
    "MeasurementNoise",
    "SamplingJitter",
    "Scenario",
    "load_scenario",
]

#: Names of the built-in scaling laws (spec §5; `velscale.scaling.registry`, registered at import);
#: aliases are those of `velscale.scaling.canonical_method`.
METHODS = law_names()

#: Vehicle presets by name (TOML ``vehicle.preset``).
PRESETS: dict[str, RigidBody] = {"SIM": SIM, "AIRSHIP": AIRSHIP}

_ETA_UNITS = ("m", "m", "m", "rad", "rad", "rad")
_NU_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
_TAU_UNITS = ("N", "N", "N", "N m", "N m", "N m")

#: Most control samples a scenario may have (⌊t_end/τ_s⌋ + 1): the logs are preallocated, so the
#: horizon sets the memory of a run before it starts.
MAX_SAMPLES = 50_000_000
#: Approximate memory per control sample of `simulate` (logs, reference, noise, desired angles), bytes.
BYTES_PER_SAMPLE = 640

#: Allowed scenario names: they become file names (``<name>_<method>.npz``), so no separators.
_NAME_RE = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]*")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MeasurementNoise:
    """Zero-mean Gaussian noise added to the measured configuration η_m (spec §3 step 1, §9).

    Parameters
    ----------
    position_std : float
        Standard deviation on x, y, z, m (experiment: 1e-3).
    angle_std : float
        Standard deviation on φ, θ, ψ, rad (experiment: 0.2° = 3.49e-3).
    """

    position_std: float = 0.0
    angle_std: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "position_std",
            number("position_std", self.position_std, unit="m", nonnegative=True),
        )
        object.__setattr__(
            self,
            "angle_std",
            number("angle_std", self.angle_std, unit="rad", nonnegative=True),
        )

    @property
    def enabled(self) -> bool:
        """True when any standard deviation is positive."""
        return self.position_std > 0.0 or self.angle_std > 0.0

    def to_dict(self) -> dict[str, float]:
        """The parameters as a plain dict."""
        return {"position_std": self.position_std, "angle_std": self.angle_std}


_JITTER_KINDS = ("none", "normal", "uniform")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SamplingJitter:
    """Random sampling intervals τ_s,k = τ_s + δ_k around the nominal τ_s (paper Remark 3, Table 3).

    The controller sees the measured interval t_k − t_{k−1} (used by the scaling, eq. 13, and by the
    ESO); the plant is integrated over exactly that interval. Intervals are clipped to at least
    `min_fraction` · τ_s so that time always increases.

    Parameters
    ----------
    kind : {"none", "normal", "uniform"}
        Distribution of δ_k.
    scale : float
        Standard deviation ("normal") or half-width ("uniform") of δ_k, s (Table 3, method I: 3e-4).
    min_fraction : float
        Smallest interval as a fraction of τ_s, in (0, 1].
    """

    kind: str = "none"
    scale: float = 0.0
    min_fraction: float = 0.2

    def __post_init__(self) -> None:
        if self.kind not in _JITTER_KINDS:
            raise ValidationError(f"kind = {self.kind!r} must be one of {list(_JITTER_KINDS)}")
        object.__setattr__(self, "scale", number("scale", self.scale, unit="s", nonnegative=True))
        frac = number("min_fraction", self.min_fraction, positive=True)
        if frac > 1.0:
            raise ValidationError(f"min_fraction = {frac!r} must be in (0, 1]")
        object.__setattr__(self, "min_fraction", frac)

    @property
    def enabled(self) -> bool:
        """True when the intervals are random."""
        return self.kind != "none" and self.scale > 0.0

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a plain dict."""
        return {"kind": self.kind, "scale": self.scale, "min_fraction": self.min_fraction}


def _check_name(name: Any) -> str:
    """`name` if it is a safe file-name stem (letters, digits, '-', '_', '.'; no leading dot)."""
    if not isinstance(name, str):
        raise ValidationError(f"name = {name!r} must be a string")
    if not name or len(name) > 100 or not _NAME_RE.fullmatch(name):
        raise ValidationError(
            f"name = {name!r} must be 1-100 characters of letters, digits, '-', '_' and '.', "
            "not starting with '.' (it becomes part of file names)"
        )
    return name


def _vec6(name: str, value: Any, units: tuple[str, ...]) -> FloatArray:
    if (
        isinstance(value, bool | np.bool_)
        or (isinstance(value, list | tuple) and any(isinstance(v, bool | np.bool_) for v in value))
        or (isinstance(value, np.ndarray) and value.dtype == np.bool_)
    ):
        raise ValidationError(f"{name} = {value!r} must be numbers, not bools ({', '.join(units)})")
    arr = finite_array(name, value, unit=units[0])
    if arr.shape != (6,):
        raise ValidationError(f"{name} must have shape (6,), got {arr.shape}")
    return readonly(arr)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Scenario:
    """One closed-loop run of the cascade VFO → scaling → ADR → plant (spec §3).

    Parameters
    ----------
    vehicle : RigidBody
        The simulated plant (spec §2); `velscale.vehicle.SIM` or `AIRSHIP`, or your own.
    limits : ScalingLimits
        Amplitude ν_im and rate a_im limits of ν̄ = [u, p, q, r] (eq. 9-10), with issue 8's nu_min,
        a_decel and deadband; the limits from t = 0.
    limit_schedule : sequence of (float, ScalingLimits)
        Limits changed in flight (issue 8 item 6, e.g. a slow zone): ``(t_i, limits_i)`` with t_i (s)
        strictly increasing in [0, t_end]; limits_i apply from the first control sample with
        t ≥ t_i. From an output outside the new box the law ramps toward it at the rate limits
        (`velscale.scaling.VelocityScaler.set_limits`). Default: none.
    trajectory : Trajectory
        Reference position p_d(t) with analytic derivatives (eq. 24, eq. 32).
    method : {"I", "II", "saturation", "none"}
        Scaling method (spec §5); aliases such as "sat" or "1" are accepted.
    vfo_gains : velscale.control.gains.VFOGains
        VFO gains k_p, k_a, k_φ and guards θ_max, ε_h (spec §4.5-4.6).
    adr_gains : velscale.control.gains.ADRGains
        ADR and ESO bandwidths ω_c, ω_o (spec §6).
    nominal_mass_scale : float
        The controller's nominal inertia is M̂ = nominal_mass_scale · diag(M) (spec §6; the robustness
        study uses 0.7 and 1.3). Dimensionless, > 0.
    nominal_vehicle : RigidBody, optional
        The controller's nominal model (its M and S_act give B̂); default: the simulated `vehicle`.
    eta0 : array_like, shape (6,)
        Initial configuration [x, y, z, φ, θ, ψ], m and rad (|θ| < THETA_GUARD).
    nu0 : array_like, shape (6,)
        Initial body velocity [u, v, w, p, q, r], m/s and rad/s.
    t_end : float
        Horizon, s (the last sample is at the largest t_k ≤ t_end); at most `MAX_SAMPLES` samples.
    dt : float
        Nominal sampling interval τ_s, s (also sets ν̃ = a_m τ_s, eq. 13).
    n_sub : int
        RK4 substeps per control interval (spec §9: 5).
    t_start : float
        T_start, s, in [0, t_end): before it the dynamic controller is dormant (ν_s = 0, τ = 0, ESO
        running; spec §3).
    sigma : {1, -1}
        Motion strategy σ (forward / backward), spec §4.2.
    tau_dist : array_like, shape (6,)
        Constant part of the disturbance in {B} added to the plant (spec §2 τ_dist), N and N m
        (robustness: [1, 0.5, 0, 0, 0, 0.2]).
    dist_amplitude : array_like, shape (6,)
        Amplitude of the time-varying part, N and N m: the plant sees
        τ_dist + dist_amplitude · sin(2π dist_frequency t), evaluated at each control sample and held
        over the control period like τ (default 0: constant disturbance only).
    dist_frequency : float
        Frequency of the time-varying part, Hz (≥ 0).
    noise : MeasurementNoise
        Measurement noise on η (default off).
    jitter : SamplingJitter
        Random sampling intervals (default off).
    seed : int
        Seed of the `numpy.random.Generator` that draws noise and jitter (≥ 0).
    bumpless : bool
        Start the scaling memory at T_start from the estimate ν̂ clipped to D_ν instead of 0 (spec §3).
    name : str
        A label used in file names and figure titles: 1-100 letters, digits, '-', '_' or '.', not
        starting with '.' (no path separators, so ``<name>_<method>.npz`` stays in its folder).
    """

    vehicle: RigidBody
    limits: ScalingLimits
    trajectory: Trajectory
    limit_schedule: tuple[tuple[float, ScalingLimits], ...] = ()
    method: str = "I"
    vfo_gains: VFOGains = VFO_SIM
    adr_gains: ADRGains = ADR_SIM
    nominal_mass_scale: float = 1.0
    nominal_vehicle: RigidBody | None = None
    eta0: FloatArray = field(default_factory=lambda: readonly(np.zeros(6)))
    nu0: FloatArray = field(default_factory=lambda: readonly(np.zeros(6)))
    t_end: float = 50.0
    dt: float = 0.01
    n_sub: int = 5
    t_start: float = 5.0
    sigma: int = 1
    tau_dist: FloatArray = field(default_factory=lambda: readonly(np.zeros(6)))
    dist_amplitude: FloatArray = field(default_factory=lambda: readonly(np.zeros(6)))
    dist_frequency: float = 0.0
    noise: MeasurementNoise = field(default_factory=MeasurementNoise)
    jitter: SamplingJitter = field(default_factory=SamplingJitter)
    seed: int = 0
    bumpless: bool = False
    name: str = "custom"

    def __post_init__(self) -> None:
        s = object.__setattr__
        for fname, cls in (
            ("vehicle", RigidBody),
            ("limits", ScalingLimits),
            ("trajectory", Trajectory),
            ("vfo_gains", VFOGains),
            ("adr_gains", ADRGains),
            ("noise", MeasurementNoise),
            ("jitter", SamplingJitter),
        ):
            if not isinstance(getattr(self, fname), cls):
                got = type(getattr(self, fname)).__name__
                raise ValidationError(f"{fname} must be a {cls.__name__}, got {got}")
        if self.nominal_vehicle is not None and not isinstance(self.nominal_vehicle, RigidBody):
            got = type(self.nominal_vehicle).__name__
            raise ValidationError(f"nominal_vehicle must be a RigidBody or None, got {got}")
        s(self, "method", canonical_method(self.method))
        s(
            self,
            "nominal_mass_scale",
            number("nominal_mass_scale", self.nominal_mass_scale, positive=True),
        )
        s(self, "eta0", _vec6("eta0", self.eta0, _ETA_UNITS))
        if not abs(self.eta0[4]) < THETA_GUARD:  # the one check of the initial pitch (Remark 1)
            raise ValidationError(
                f"eta0[4] = {float(self.eta0[4])!r} must satisfy |theta| < {THETA_GUARD:.4f} (rad)"
            )
        s(self, "nu0", _vec6("nu0", self.nu0, _NU_UNITS))
        s(self, "tau_dist", _vec6("tau_dist", self.tau_dist, _TAU_UNITS))
        s(self, "dist_amplitude", _vec6("dist_amplitude", self.dist_amplitude, _TAU_UNITS))
        s(
            self,
            "dist_frequency",
            number("dist_frequency", self.dist_frequency, unit="Hz", nonnegative=True),
        )
        dt = number("dt", self.dt, unit="s", positive=True)
        s(self, "dt", dt)
        t_end = number("t_end", self.t_end, unit="s", positive=True)
        if t_end < dt:
            raise ValidationError(f"t_end = {t_end!r} must be >= dt = {dt!r} (s)")
        s(self, "t_end", t_end)
        n = self.n_samples_nominal
        if n > MAX_SAMPLES:
            raise ValidationError(
                f"t_end = {t_end:.6g} with dt = {dt:.6g} gives {n:.4g} control samples, more than "
                f"{MAX_SAMPLES:.0e}; the preallocated logs would need about "
                f"{n * BYTES_PER_SAMPLE / 1e9:.3g} GB (shorten t_end or lengthen dt)"
            )
        t_start = number("t_start", self.t_start, unit="s", nonnegative=True)
        if not t_start < t_end:
            raise ValidationError(
                f"t_start = {t_start!r} must be < t_end = {t_end!r} (s): the dormant phase "
                "(nu_s = 0, tau = 0) would cover the whole run"
            )
        s(self, "t_start", t_start)
        s(self, "n_sub", positive_int("n_sub", self.n_sub))
        if self.sigma not in (1, -1) or isinstance(self.sigma, bool | np.bool_):
            raise ValidationError(f"sigma = {self.sigma!r} must be +1 or -1")
        s(self, "sigma", int(self.sigma))
        s(self, "seed", positive_int("seed", self.seed, minimum=0))
        if not isinstance(self.bumpless, bool | np.bool_):
            raise ValidationError(f"bumpless = {self.bumpless!r} must be true or false")
        s(self, "bumpless", bool(self.bumpless))
        s(self, "name", _check_name(self.name))
        check_reduced(self.limits, "limits")
        s(self, "limit_schedule", check_schedule(self.limit_schedule, t_end))

    # ------------------------------------------------------------------ helpers
    def replace(self, **changes: Any) -> Scenario:
        """A validated copy with some fields changed (like `dataclasses.replace`, with a clear error)."""
        names = {f.name for f in dataclasses.fields(self)}
        bad = sorted(set(changes) - names)
        if bad:
            raise ValidationError(f"Scenario has no field(s) {bad} (fields: {sorted(names)})")
        return dataclasses.replace(self, **changes)

    @property
    def n_samples_nominal(self) -> int:
        """Number of control samples without jitter: ⌊t_end/τ_s⌋ + 1 (t = 0 included)."""
        return math.floor(self.t_end / self.dt + 1e-9) + 1

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        """The scenario as nested plain data in the TOML schema of `from_dict` (JSON-serialisable)."""
        return {
            "name": self.name,
            "method": self.method,
            "seed": self.seed,
            "vehicle": _body_dict(self.vehicle),
            "controller": {
                "t_start": self.t_start,
                "sigma": self.sigma,
                "bumpless": self.bumpless,
                "nominal_mass_scale": self.nominal_mass_scale,
            },
            "gains": _gains_dict(self.vfo_gains, self.adr_gains),
            "limits": limits_dict(self.limits, self.limit_schedule),
            "trajectory": self.trajectory.to_dict(),
            "initial": {"eta0": self.eta0.tolist(), "nu0": self.nu0.tolist()},
            "time": {"t_end": self.t_end, "dt": self.dt, "n_sub": self.n_sub},
            "disturbance": {
                "tau_dist": self.tau_dist.tolist(),
                "amplitude": self.dist_amplitude.tolist(),
                "frequency": self.dist_frequency,
            },
            "noise": self.noise.to_dict(),
            "jitter": self.jitter.to_dict(),
            **(
                {"nominal_vehicle": _body_dict(self.nominal_vehicle)}
                if self.nominal_vehicle is not None
                else {}
            ),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        """Build a scenario from nested plain data (a parsed TOML file or `to_dict()` output).

        Schema (every table and key optional unless stated; units SI)::

            base = "paper-simulation"  # or "paper-experiment"; defaults of every other key.
                                       # Without base, vehicle.preset or all vehicle parameters,
                                       # limits and trajectory are required.
            name = "my-run"
            method = "I"               # "I", "II", "saturation", "none"
            seed = 0
            [vehicle]       preset = "SIM" | "AIRSHIP", then RigidBody parameters to override:
                            m, I_b, M_A, d_l, d_q, B_f, BG, S_act, g
            [nominal_vehicle]  the controller's model, same keys (default: the vehicle); overrides
                            apply to the vehicle above unless a preset is given
            [controller]    t_start (s), sigma (±1), bumpless (bool), nominal_mass_scale
            [gains]         k_p, k_a, k_phi (1/s), theta_max (rad), eps_h (m/s),
                            omega_c, omega_o (rad/s)
            [limits]        nu_max, a_max (required without base), nu_min, a_decel, deadband:
                            a number or 4 numbers for [u, p, q, r] (read by
                            `velscale.scaling.limits_from_mapping`)
            [[limits.schedule]]  t (s), then the limit keys that change from that time on
                            (the rest as before), e.g. t = 30.0, nu_max = [0.5, 1, 1, 1]
            [trajectory]    kind = "eq24" | "eq32" | "helix" | "waypoints" | "table" (or a
                            kind registered with `register_trajectory`), then its parameters:
                            helix: radius, w, phase, center_x, center_y, z0, v_z;
                            waypoints: t (s), points ([x, y, z] rows, m), bc;
                            table: path (CSV of t, x, y, z), bc
            [initial]       eta0, nu0: 6 numbers each
            [time]          t_end, dt (s), n_sub
            [disturbance]   tau_dist: 6 numbers (N, N m), constant; amplitude: 6 numbers (N, N m)
                            and frequency (Hz) of a sinusoidal part
            [noise]         position_std (m), angle_std (rad) or angle_std_deg (deg)
            [jitter]        kind = "none" | "normal" | "uniform", scale (s), min_fraction

        Raises
        ------
        velscale.errors.ConfigError
            Unknown key (with a close-match hint), wrong type or shape, or a value breaking a rule;
            the message names the dotted key.
        """
        from velscale.sim._schema import scenario_from_dict

        return scenario_from_dict(data)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Scenario:
        """Load a scenario from a TOML file (schema: `from_dict`); errors name the file and the key.

        A UTF-8 byte-order mark at the start of the file is accepted (as for CSV logs).
        """
        from velscale.sim._schema import load_scenario

        return load_scenario(path)


_VFO_KEYS = ("k_p", "k_a", "k_phi", "theta_max", "eps_h")
_ADR_KEYS = ("omega_c", "omega_o")


def _gains_dict(vfo: VFOGains, adr: ADRGains) -> dict[str, float]:
    out = {k: float(getattr(vfo, k)) for k in _VFO_KEYS}
    out.update({k: float(getattr(adr, k)) for k in _ADR_KEYS})
    return out


def _body_dict(body: RigidBody) -> dict[str, Any]:
    """Every init parameter of `body` as plain data (diagonal matrices as their diagonal)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(body):
        if not f.init:
            continue
        arr = np.asarray(getattr(body, f.name), dtype=np.float64)
        if arr.ndim == 2 and np.array_equal(arr, np.diag(np.diag(arr))):
            arr = np.diag(arr)
        out[f.name] = arr.tolist() if arr.ndim else float(arr)
    return out


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Load a `Scenario` from a TOML file (same as `Scenario.from_toml`)."""
    return Scenario.from_toml(path)


def __getattr__(name: str) -> Any:
    """`paper_simulation` / `paper_experiment` moved to `velscale.sim.paper` (imported on use)."""
    if name in ("paper_simulation", "paper_experiment"):
        from velscale.sim import paper

        return getattr(paper, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
