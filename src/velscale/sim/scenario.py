"""Scenarios: everything one closed-loop run needs, as a frozen, validated record.

A `Scenario` fixes the vehicle (plant), the controller's nominal model, gains and limits, the scaling
method, the reference trajectory, the initial state, the time grid (τ_s, RK4 substeps, horizon, T_start)
and the optional disturbance, measurement noise and sampling-interval jitter. `paper_simulation()` is
the paper's §4 study (Table 1, Fig. 4) and `paper_experiment()` its §5 airship experiment (Fig. 6,
Table 3) as far as the spec reconstructs them (spec §2, §9). Change anything with
``dataclasses.replace(scenario, ...)`` (or `Scenario.replace`); every change is validated again.

Scenarios also load from TOML (`load_scenario`, `Scenario.from_toml`); see `examples/*.toml` and
`Scenario.from_dict` for the schema. Errors name the key: ``limits.a_max[2] = -1 must be > 0 (rad/s^2)``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from velscale._validate import finite_array, positive_int, readonly
from velscale.control.gains import ADR_AIRSHIP, ADR_SIM, VFO_AIRSHIP, VFO_SIM, ADRGains, VFOGains
from velscale.errors import ConfigError, ValidationError
from velscale.scaling.limits import RATE_UNITS, VELOCITY_UNITS, ScalingLimits
from velscale.scaling.methods import METHOD_NAMES, canonical_method
from velscale.sim import _config as cfg
from velscale.sim._config import number
from velscale.sim.trajectories import (
    ExperimentTrajectory,
    SimulationTrajectory,
    Trajectory,
    trajectory_from_dict,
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
    "paper_experiment",
    "paper_simulation",
]

#: Canonical scaling-method names (spec §5); aliases are those of `velscale.scaling.canonical_method`.
METHODS = METHOD_NAMES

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
            self, "position_std",
            number("position_std", self.position_std, unit="m", nonnegative=True),
        )  # fmt: skip
        object.__setattr__(
            self, "angle_std",
            number("angle_std", self.angle_std, unit="rad", nonnegative=True),
        )  # fmt: skip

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
        Amplitude ν_im and rate a_im limits of ν̄ = [u, p, q, r] (eq. 9-10).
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
        for fname, cls in (("vehicle", RigidBody), ("limits", ScalingLimits),
                           ("trajectory", Trajectory), ("vfo_gains", VFOGains),
                           ("adr_gains", ADRGains),
                           ("noise", MeasurementNoise), ("jitter", SamplingJitter)):  # fmt: skip
            if not isinstance(getattr(self, fname), cls):
                got = type(getattr(self, fname)).__name__
                raise ValidationError(f"{fname} must be a {cls.__name__}, got {got}")
        if self.nominal_vehicle is not None and not isinstance(self.nominal_vehicle, RigidBody):
            got = type(self.nominal_vehicle).__name__
            raise ValidationError(f"nominal_vehicle must be a RigidBody or None, got {got}")
        s(self, "method", canonical_method(self.method))
        s(self, "nominal_mass_scale",
          number("nominal_mass_scale", self.nominal_mass_scale, positive=True))  # fmt: skip
        s(self, "eta0", _vec6("eta0", self.eta0, _ETA_UNITS))
        if not abs(self.eta0[4]) < THETA_GUARD:  # the one check of the initial pitch (Remark 1)
            raise ValidationError(
                f"eta0[4] = {float(self.eta0[4])!r} must satisfy |theta| < {THETA_GUARD:.4f} (rad)"
            )
        s(self, "nu0", _vec6("nu0", self.nu0, _NU_UNITS))
        s(self, "tau_dist", _vec6("tau_dist", self.tau_dist, _TAU_UNITS))
        s(self, "dist_amplitude", _vec6("dist_amplitude", self.dist_amplitude, _TAU_UNITS))
        s(self, "dist_frequency",
          number("dist_frequency", self.dist_frequency, unit="Hz", nonnegative=True))  # fmt: skip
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
            "limits": {"nu_max": self.limits.nu_max.tolist(), "a_max": self.limits.a_max.tolist()},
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
            [limits]        nu_max, a_max: a number or 4 numbers for [u, p, q, r]
            [trajectory]    kind = "eq24" | "eq32", then its parameters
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
        if not isinstance(data, dict):
            raise ConfigError(f"a scenario must be a table, got {type(data).__name__}")
        top = ("base", "name", "method", "seed", "vehicle", "nominal_vehicle", "controller", "gains",
               "limits",
               "trajectory", "initial", "time", "disturbance", "noise", "jitter")  # fmt: skip
        cfg.check_keys(data, top, where="")
        base_name = data.get("base")
        if base_name is None:
            base: Scenario | None = None
        elif base_name in _BASES:
            base = _BASES[base_name]()
        else:
            raise ConfigError(f"base = {base_name!r} must be one of {sorted(_BASES)}")
        kw: dict[str, Any] = {}
        if "name" in data:
            if not isinstance(data["name"], str):
                raise ConfigError(f"name = {data['name']!r} must be a string")
            kw["name"] = data["name"]
        elif base is None:
            kw["name"] = "custom"
        if "method" in data:
            try:
                kw["method"] = canonical_method(data["method"])
            except ValidationError as exc:
                raise ConfigError(str(exc)) from exc
        if "seed" in data:
            seed = data["seed"]
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise ConfigError(f"seed = {seed!r} must be an integer >= 0")
            kw["seed"] = seed
        kw.update(_vehicle_from(data, base))
        if "nominal_vehicle" in data:
            default = kw.get("vehicle", base.vehicle if base is not None else None)
            kw["nominal_vehicle"] = _body_from(data, "nominal_vehicle", default)
        kw.update(_controller_from(data))
        if "gains" in data:
            g = cfg.table(data, "gains", where="")
            cur = (
                _gains_dict(base.vfo_gains, base.adr_gains)
                if base is not None
                else _gains_dict(VFOGains(), ADRGains())
            )
            cfg.check_keys(g, cur, where="gains")
            for key, val in g.items():
                cur[key] = cfg.scalar(val, f"gains.{key}", unit=_GAIN_UNITS[key], positive=True)
            vfo = {k: cur[k] for k in _VFO_KEYS}
            adr = {k: cur[k] for k in _ADR_KEYS}
            kw["vfo_gains"] = _wrap(lambda: VFOGains(**vfo), "gains")
            kw["adr_gains"] = _wrap(lambda: ADRGains(**adr), "gains")
        kw.update(_limits_from(data, base))
        if "trajectory" in data:
            kw["trajectory"] = trajectory_from_dict(cfg.table(data, "trajectory", where=""))
        elif base is None:
            raise ConfigError(
                "trajectory is missing (add [trajectory] with kind = 'eq24' or 'eq32')"
            )
        kw.update(_initial_time_from(data))
        if "disturbance" in data:
            d = cfg.table(data, "disturbance", where="")
            cfg.check_keys(d, ("tau_dist", "amplitude", "frequency"), where="disturbance")
            if "tau_dist" in d:
                kw["tau_dist"] = cfg.vector(d["tau_dist"], "disturbance.tau_dist", size=6,
                                            unit=_TAU_UNITS)  # fmt: skip
            if "amplitude" in d:
                kw["dist_amplitude"] = cfg.vector(d["amplitude"], "disturbance.amplitude", size=6,
                                                  unit=_TAU_UNITS)  # fmt: skip
            if "frequency" in d:
                kw["dist_frequency"] = d["frequency"]
        if "noise" in data:
            kw["noise"] = _noise_from(cfg.table(data, "noise", where=""), base)
        if "jitter" in data:
            j = cfg.table(data, "jitter", where="")
            cur_j = (base.jitter if base is not None else SamplingJitter()).to_dict()
            cfg.check_keys(j, cur_j, where="jitter")
            if "kind" in j:
                if j["kind"] not in _JITTER_KINDS:
                    raise ConfigError(
                        f"jitter.kind = {j['kind']!r} must be one of {list(_JITTER_KINDS)}"
                    )
                cur_j["kind"] = j["kind"]
            if "scale" in j:
                cur_j["scale"] = cfg.scalar(j["scale"], "jitter.scale", unit="s", nonnegative=True)
            if "min_fraction" in j:
                cur_j["min_fraction"] = cfg.scalar(
                    j["min_fraction"], "jitter.min_fraction", positive=True
                )
            kw["jitter"] = _wrap(lambda: SamplingJitter(**cur_j), "jitter")
        if base is not None:
            return _wrap_scenario(lambda: base.replace(**kw))
        return _wrap_scenario(lambda: cls(**kw))

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Scenario:
        """Load a scenario from a TOML file (schema: `from_dict`); errors name the file and the key."""
        try:
            with open(path, "rb") as fh:
                data = tomllib.load(fh)
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{os.fspath(path)}: invalid TOML: {exc}") from exc
        try:
            return cls.from_dict(data)
        except ValidationError as exc:  # ConfigError included: every message gets the file name
            raise ConfigError(f"{os.fspath(path)}: {exc}") from exc


_GAIN_UNITS = {"k_p": "1/s", "k_a": "1/s", "k_phi": "1/s", "theta_max": "rad", "eps_h": "m/s",
               "omega_c": "rad/s", "omega_o": "rad/s"}  # fmt: skip
_VFO_KEYS = ("k_p", "k_a", "k_phi", "theta_max", "eps_h")
_ADR_KEYS = ("omega_c", "omega_o")


def _gains_dict(vfo: VFOGains, adr: ADRGains) -> dict[str, float]:
    out = {k: float(getattr(vfo, k)) for k in _VFO_KEYS}
    out.update({k: float(getattr(adr, k)) for k in _ADR_KEYS})
    return out


_VEHICLE_UNITS = {"m": "kg", "B_f": "N", "BG": "m", "g": "m/s^2"}


def _wrap(fn: Any, where: str) -> Any:
    """Run `fn`, turning a ValidationError into a ConfigError prefixed by `where`."""
    try:
        return fn()
    except ConfigError:
        raise
    except ValidationError as exc:
        prefix = f"{where}." if where else ""
        raise ConfigError(f"{prefix}{exc}") from exc


#: TOML key of each `Scenario` field whose key is not the field name itself.
_FIELD_KEYS = {
    "t_start": "controller.t_start", "sigma": "controller.sigma",
    "bumpless": "controller.bumpless", "nominal_mass_scale": "controller.nominal_mass_scale",
    "eta0": "initial.eta0", "nu0": "initial.nu0", "t_end": "time.t_end", "dt": "time.dt",
    "n_sub": "time.n_sub", "tau_dist": "disturbance.tau_dist",
    "dist_amplitude": "disturbance.amplitude", "dist_frequency": "disturbance.frequency",
}  # fmt: skip


def _wrap_scenario(fn: Any) -> Any:
    """Run `fn` (building the Scenario), naming the TOML key in a ValidationError of a field."""
    try:
        return fn()
    except ConfigError:
        raise
    except ValidationError as exc:
        msg = str(exc)
        for name, key in _FIELD_KEYS.items():
            if msg.startswith((name + " ", name + "[")):
                msg = key + msg[len(name) :]
                break
        raise ConfigError(msg) from exc


def _vehicle_from(data: dict[str, Any], base: Scenario | None) -> dict[str, Any]:
    if "vehicle" not in data:
        if base is None:
            raise ConfigError("vehicle is missing (add [vehicle] with preset = 'SIM' or 'AIRSHIP')")
        return {}
    return {"vehicle": _body_from(data, "vehicle", base.vehicle if base is not None else None)}


def _body_from(data: dict[str, Any], key: str, default: RigidBody | None) -> RigidBody:
    """A RigidBody from table `key`: ``preset`` plus parameter overrides, or every parameter."""
    v = cfg.table(data, key, where="")
    params = [f.name for f in dataclasses.fields(RigidBody) if f.init]
    cfg.check_keys(v, ["preset", *params], where=key)
    preset = v.pop("preset", None)
    if preset is not None:
        if preset not in PRESETS:
            raise ConfigError(f"{key}.preset = {preset!r} must be one of {sorted(PRESETS)}")
        body = PRESETS[preset]
    elif default is not None and not set(params) - {"g"} <= set(v):
        body = default
    else:
        missing = [p for p in params if p not in v and p != "g"]
        if missing:
            raise ConfigError(f"{key}: give preset = 'SIM' | 'AIRSHIP' or all of {missing}")
        vals = _vehicle_values(v, key)
        return _wrap(lambda: RigidBody(**vals), key)
    if not v:
        return body
    vals = _vehicle_values(v, key)
    return _wrap(lambda: body.replace(**vals), key)


def _vehicle_values(v: dict[str, Any], key: str = "vehicle") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, val in v.items():
        if name in _VEHICLE_UNITS:
            out[name] = cfg.scalar(val, f"{key}.{name}", unit=_VEHICLE_UNITS[name])
        else:
            try:
                out[name] = np.asarray(val, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"{key}.{name} = {val!r} must be numbers") from exc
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


def _controller_from(data: dict[str, Any]) -> dict[str, Any]:
    if "controller" not in data:
        return {}
    c = cfg.table(data, "controller", where="")
    cfg.check_keys(c, ("t_start", "sigma", "bumpless", "nominal_mass_scale"), where="controller")
    kw: dict[str, Any] = {}
    if "t_start" in c:
        kw["t_start"] = cfg.scalar(c["t_start"], "controller.t_start", unit="s", nonnegative=True)
    if "sigma" in c:
        if c["sigma"] not in (1, -1) or isinstance(c["sigma"], bool):
            raise ConfigError(f"controller.sigma = {c['sigma']!r} must be 1 or -1")
        kw["sigma"] = int(c["sigma"])
    if "bumpless" in c:
        if not isinstance(c["bumpless"], bool):
            raise ConfigError(f"controller.bumpless = {c['bumpless']!r} must be true or false")
        kw["bumpless"] = c["bumpless"]
    if "nominal_mass_scale" in c:
        kw["nominal_mass_scale"] = cfg.scalar(
            c["nominal_mass_scale"], "controller.nominal_mass_scale", positive=True
        )
    return kw


def _limits_from(data: dict[str, Any], base: Scenario | None) -> dict[str, Any]:
    if "limits" not in data:
        if base is None:
            raise ConfigError("limits is missing (add [limits] with nu_max and a_max)")
        return {}
    lim = cfg.table(data, "limits", where="")
    cfg.check_keys(lim, ("nu_max", "a_max"), where="limits")
    cur: dict[str, Any] = {"nu_max": None, "a_max": None}
    if base is not None:
        cur = {"nu_max": base.limits.nu_max, "a_max": base.limits.a_max}
    for key, units in (("nu_max", VELOCITY_UNITS), ("a_max", RATE_UNITS)):
        if key in lim:
            cur[key] = cfg.vector(lim[key], f"limits.{key}", size=4, unit=units, positive=True,
                                  broadcast=True)  # fmt: skip
        elif cur[key] is None:
            raise ConfigError(f"limits.{key} is missing")
    return {"limits": _wrap(lambda: ScalingLimits(nu_max=cur["nu_max"], a_max=cur["a_max"]),
                            "limits")}  # fmt: skip


def _initial_time_from(data: dict[str, Any]) -> dict[str, Any]:
    kw: dict[str, Any] = {}
    if "initial" in data:
        ini = cfg.table(data, "initial", where="")
        cfg.check_keys(ini, ("eta0", "nu0"), where="initial")
        if "eta0" in ini:
            kw["eta0"] = cfg.vector(ini["eta0"], "initial.eta0", size=6, unit=_ETA_UNITS)
        if "nu0" in ini:
            kw["nu0"] = cfg.vector(ini["nu0"], "initial.nu0", size=6, unit=_NU_UNITS)
    if "time" in data:
        tm = cfg.table(data, "time", where="")
        cfg.check_keys(tm, ("t_end", "dt", "n_sub"), where="time")
        if "t_end" in tm:
            kw["t_end"] = cfg.scalar(tm["t_end"], "time.t_end", unit="s", positive=True)
        if "dt" in tm:
            kw["dt"] = cfg.scalar(tm["dt"], "time.dt", unit="s", positive=True)
        if "n_sub" in tm:
            n = tm["n_sub"]
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise ConfigError(f"time.n_sub = {n!r} must be an integer >= 1")
            kw["n_sub"] = n
    return kw


def _noise_from(n: dict[str, Any], base: Scenario | None) -> MeasurementNoise:
    cfg.check_keys(n, ("position_std", "angle_std", "angle_std_deg"), where="noise")
    cur = (base.noise if base is not None else MeasurementNoise()).to_dict()
    if "angle_std" in n and "angle_std_deg" in n:
        raise ConfigError("noise: give angle_std (rad) or angle_std_deg (deg), not both")
    if "position_std" in n:
        cur["position_std"] = cfg.scalar(n["position_std"], "noise.position_std", unit="m",
                                         nonnegative=True)  # fmt: skip
    if "angle_std" in n:
        cur["angle_std"] = cfg.scalar(
            n["angle_std"], "noise.angle_std", unit="rad", nonnegative=True
        )
    if "angle_std_deg" in n:
        deg = cfg.scalar(n["angle_std_deg"], "noise.angle_std_deg", unit="deg", nonnegative=True)
        cur["angle_std"] = math.radians(deg)
    return _wrap(lambda: MeasurementNoise(**cur), "noise")


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Load a `Scenario` from a TOML file (same as `Scenario.from_toml`)."""
    return Scenario.from_toml(path)


# ---------------------------------------------------------------------------- the paper's scenarios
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


_BASES = {"paper-simulation": paper_simulation, "paper-experiment": paper_experiment}
