"""Reference trajectories of the paper and the desired orientation along them.

A trajectory gives the desired position p_d(t) ∈ ℝ³ in the global NED frame {G} and its first and
second time derivatives in closed form (spec §7), vectorised over an array of times. The VFO controller
needs p_d, ṗ_d and p̈_d (spec §4); the desired Euler angles η_od = [φ_d, θ_d, ψ_d] of eq. 25-27 are needed
only to evaluate the orientation error e_o of eq. 28 (spec §7).

Trajectories
------------
`SimulationTrajectory`
    eq. 24 of the paper (§4): p_d = [a_x cos wt, a_y sin wt, a_z sin 2wt], w = π/25 rad/s.
`ExperimentTrajectory`
    eq. 32 of the paper (§5): a straight run in x, a tanh step in y and a slow sine in z.
`HelixTrajectory`
    a circle in the horizontal plane with a constant vertical speed (TOML kind ``helix``).
`WaypointsTrajectory`, `TableTrajectory`, `SampledTrajectory`
    timed waypoints through a C² cubic spline (``waypoints``), the same from a CSV of t, x, y, z
    (``table``), and a reference stored as samples (``sampled``; `velscale.sim.spline_trajectories`).

A trajectory of your own subclasses `Trajectory` and implements `Trajectory.evaluate`; register it with
`register_trajectory` to give it a TOML kind. A result made with an unregistered trajectory is saved
with its evaluated reference (kind ``sampled``), so it always loads again.

Desired angles (eq. 25-27, corrected as in spec §7 "Misprints")
----------------------------------------------------------------
φ_d = 0, ψ_d = Atan2c(σẏ_d, σẋ_d) (continuous, i.e. unwrapped; the paper prints ż_d in place of ẋ_d in
eq. 26), θ_d = atan(−σż_d / √(ẋ_d² + ẏ_d²)). The last form equals eq. 27 once ψ_d is the azimuth of
σ(ẋ_d, ẏ_d), because ẋ_d cψ_d + ẏ_d sψ_d = σ√(ẋ_d² + ẏ_d²) then.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from velscale._validate import finite_array
from velscale.errors import ConfigError, ValidationError
from velscale.sim._config import build_dataclass, number

FloatArray = NDArray[np.float64]

__all__ = [
    "TRAJECTORY_KINDS",
    "ExperimentTrajectory",
    "HelixTrajectory",
    "Reference",
    "SimulationTrajectory",
    "Trajectory",
    "desired_angles",
    "register_trajectory",
    "trajectory_from_dict",
    "wrap_angle",
]


def wrap_angle(x: ArrayLike) -> FloatArray:
    """Wrap angles to (−π, π] (spec §7: angle differences in e_o are wrapped).

    Parameters
    ----------
    x : array_like
        Angles, rad.

    Returns
    -------
    numpy.ndarray
        ``x`` shifted by a multiple of 2π into (−π, π], rad.
    """
    a = np.asarray(x, dtype=np.float64)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


@dataclass(frozen=True, slots=True, eq=False)
class Reference:
    """Desired position and its derivatives at a set of times (time-major).

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Times, s.
    p : numpy.ndarray, shape (N, 3)
        Desired position p_d in {G}, m.
    dp : numpy.ndarray, shape (N, 3)
        ṗ_d, m/s.
    ddp : numpy.ndarray, shape (N, 3)
        p̈_d, m/s².
    """

    t: FloatArray
    p: FloatArray
    dp: FloatArray
    ddp: FloatArray


class Trajectory:
    """Base class of the references: a desired position with its first and second derivatives.

    To write one, subclass it (a frozen dataclass is the pattern of the built-in kinds), set `kind`
    and implement `evaluate`. Calling the trajectory (``traj(t)``) checks the times, calls `evaluate`
    and checks what it returns.
    """

    kind: ClassVar[str] = ""

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """p_d(t), ṗ_d(t), p̈_d(t) at the times `t` — the method a trajectory implements.

        Contract: `t` is a 1-D float64 array of N finite times (s), not necessarily sorted or
        distinct (the simulator passes every control sample time at once). Return three arrays of
        shape (N, 3): the position p_d in the global NED frame {G} (m), its first (m/s) and its second
        (m/s²) time derivative, row i at t[i]. The derivatives must be those of the position (the VFO
        uses ṗ_d and p̈_d in h and ḣ, spec §4.1), finite everywhere, and the function must be
        vectorised and deterministic (no state between calls). `__call__` checks shapes and
        finiteness of the result.
        """
        raise NotImplementedError(f"{type(self).__name__} must implement evaluate(t)")

    def __call__(self, t: ArrayLike) -> Reference:
        """Evaluate p_d, ṗ_d, p̈_d at the times `t` (scalar or 1-D), s; returns arrays of shape (N, 3)."""
        tt = np.atleast_1d(finite_array("t", t, unit="s"))
        if tt.ndim != 1:
            raise ValidationError(f"t must be a scalar or 1-D, got shape {tt.shape}")
        out = self.evaluate(tt)
        if not (isinstance(out, tuple) and len(out) == 3):
            raise ValidationError(
                f"{type(self).__name__}.evaluate must return (p, dp, ddp), got {type(out).__name__}"
            )
        arrs = []
        for name, unit, a in zip(("p_d", "dp_d", "ddp_d"), ("m", "m/s", "m/s^2"), out, strict=True):
            arr = np.asarray(a, dtype=np.float64)
            if arr.shape != (tt.size, 3):
                raise ValidationError(
                    f"{type(self).__name__}.evaluate: {name} must have shape ({tt.size}, 3), "
                    f"got {arr.shape}"
                )
            arrs.append(finite_array(name, arr, unit=unit))
        return Reference(t=tt, p=arrs[0], dp=arrs[1], ddp=arrs[2])

    def to_dict(self) -> dict[str, Any]:
        """Parameters as a plain dict with the ``kind`` key (for TOML/JSON)."""
        out: dict[str, Any] = {"kind": self.kind}
        if not dataclasses.is_dataclass(self):
            raise TypeError(f"{type(self).__name__}.to_dict: not a dataclass; override to_dict")
        for f in dataclasses.fields(self):
            out[f.name] = float(getattr(self, f.name))
        return out


#: TOML kind → trajectory class (`register_trajectory` adds to it).
TRAJECTORY_KINDS: dict[str, type[Trajectory]] = {}


def register_trajectory(cls: type[Trajectory]) -> type[Trajectory]:
    """Class decorator: make `cls` a TOML/saved-result kind (``cls.kind``, built from its fields).

    Raises
    ------
    velscale.errors.ValidationError
        When ``cls.kind`` is empty or already taken by another class.
    """
    kind = getattr(cls, "kind", "")
    if not isinstance(kind, str) or not kind:
        raise ValidationError(f"{cls.__name__}.kind must be a non-empty string, got {kind!r}")
    other = TRAJECTORY_KINDS.get(kind)
    if other is not None and other is not cls:
        raise ValidationError(f"trajectory kind {kind!r} is taken by {other.__name__}")
    TRAJECTORY_KINDS[kind] = cls
    return cls


def _stack(*cols: FloatArray) -> FloatArray:
    return np.stack(cols, axis=1)


@register_trajectory
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SimulationTrajectory(Trajectory):
    """The simulation reference, paper eq. 24 (§4), with its derivatives (spec §7).

    p_d = [a_x cos wt, a_y sin wt, a_z sin 2wt]
    ṗ_d = [−a_x w sin wt, a_y w cos wt, 2 a_z w cos 2wt]
    p̈_d = [−a_x w² cos wt, −a_y w² sin wt, −4 a_z w² sin 2wt]

    Parameters
    ----------
    a_x, a_y, a_z : float
        Amplitudes, m (paper: 2, 4, 1).
    w : float
        Angular frequency, rad/s (paper: π/25).
    """

    kind: ClassVar[str] = "eq24"
    a_x: float = 2.0
    a_y: float = 4.0
    a_z: float = 1.0
    w: float = math.pi / 25.0

    def __post_init__(self) -> None:
        for name in ("a_x", "a_y", "a_z"):
            object.__setattr__(self, name, number(name, getattr(self, name), unit="m"))
        object.__setattr__(self, "w", number("w", self.w, unit="rad/s", positive=True))

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        w = self.w
        c1, s1 = np.cos(w * t), np.sin(w * t)
        c2, s2 = np.cos(2 * w * t), np.sin(2 * w * t)
        p = _stack(self.a_x * c1, self.a_y * s1, self.a_z * s2)
        dp = _stack(-self.a_x * w * s1, self.a_y * w * c1, 2 * self.a_z * w * c2)
        ddp = _stack(-self.a_x * w**2 * c1, -self.a_y * w**2 * s1, -4 * self.a_z * w**2 * s2)
        return p, dp, ddp


@register_trajectory
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ExperimentTrajectory(Trajectory):
    """The experiment reference, paper eq. 32 (§5), with its derivatives (spec §7).

    With a = k t − a₀:
    p_d = [x₀ + v t, A tanh a − A tanh(−a₀), z₀ − B sin(wt − π/2) + B sin(−π/2)]
    ṗ_d = [v, A k sech²a, −B w cos(wt − π/2)]
    p̈_d = [0, −2 A k² sech²a tanh a, B w² sin(wt − π/2)]

    The paper's numbers are the defaults: x₀ = 0.8 m, v = 0.1 m/s, A = 0.15 m, k = 0.15 1/s, a₀ = 3,
    z₀ = 0.5 m, B = 0.05 m, w = π/40 rad/s (so A k = 0.0225 and 2 A k² = 0.00675, as in spec §7).
    """

    kind: ClassVar[str] = "eq32"
    x0: float = 0.8
    v: float = 0.1
    A: float = 0.15
    k: float = 0.15
    a0: float = 3.0
    z0: float = 0.5
    B: float = 0.05
    w: float = math.pi / 40.0

    def __post_init__(self) -> None:
        units = {"x0": "m", "v": "m/s", "A": "m", "k": "1/s", "a0": "1", "z0": "m", "B": "m"}
        for name, unit in units.items():
            object.__setattr__(self, name, number(name, getattr(self, name), unit=unit))
        object.__setattr__(self, "w", number("w", self.w, unit="rad/s", positive=True))

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        a = self.k * t - self.a0
        th = np.tanh(a)
        sech2 = 1.0 - th**2
        ph = self.w * t - math.pi / 2
        one = np.ones_like(t)
        p = _stack(
            self.x0 + self.v * t,
            self.A * th - self.A * math.tanh(-self.a0),
            self.z0 - self.B * np.sin(ph) + self.B * math.sin(-math.pi / 2),
        )
        dp = _stack(self.v * one, self.A * self.k * sech2, -self.B * self.w * np.cos(ph))
        ddp = _stack(
            0.0 * one,
            -2.0 * self.A * self.k**2 * sech2 * th,
            self.B * self.w**2 * np.sin(ph),
        )
        return p, dp, ddp


@register_trajectory
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class HelixTrajectory(Trajectory):
    """A helix: a circle of radius r in the horizontal plane, climbing at v_z (TOML kind ``helix``).

    With a = wt + φ₀:
    p_d = [c_x + r cos a, c_y + r sin a, z₀ + v_z t]
    ṗ_d = [−r w sin a, r w cos a, v_z]
    p̈_d = [−r w² cos a, −r w² sin a, 0]
    (NED: z is down, so v_z < 0 climbs.)

    Parameters
    ----------
    radius : float
        r, m (> 0).
    w : float
        Angular rate, rad/s (non-zero; negative turns clockwise seen from above).
    phase : float
        φ₀, rad.
    center_x, center_y, z0 : float
        Centre of the circle and the height at t = 0, m.
    v_z : float
        Vertical speed, m/s.
    """

    kind: ClassVar[str] = "helix"
    radius: float = 2.0
    w: float = math.pi / 25.0
    phase: float = 0.0
    center_x: float = 0.0
    center_y: float = 0.0
    z0: float = 0.0
    v_z: float = -0.05

    def __post_init__(self) -> None:
        units = {"phase": "rad", "center_x": "m", "center_y": "m", "z0": "m", "v_z": "m/s"}
        for name, unit in units.items():
            object.__setattr__(self, name, number(name, getattr(self, name), unit=unit))
        object.__setattr__(self, "radius", number("radius", self.radius, unit="m", positive=True))
        w = number("w", self.w, unit="rad/s")
        if w == 0.0:
            raise ValidationError("w = 0.0 must be non-zero (rad/s)")
        object.__setattr__(self, "w", w)

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        r, w = self.radius, self.w
        a = w * t + self.phase
        c, s = np.cos(a), np.sin(a)
        one = np.ones_like(t)
        p = _stack(self.center_x + r * c, self.center_y + r * s, self.z0 + self.v_z * t)
        dp = _stack(-r * w * s, r * w * c, self.v_z * one)
        ddp = _stack(-r * w * w * c, -r * w * w * s, 0.0 * one)
        return p, dp, ddp


def trajectory_from_dict(data: dict[str, Any], *, where: str = "trajectory") -> Trajectory:
    """Build a trajectory from ``{"kind": <a registered kind>, <parameters>}``.

    Raises
    ------
    velscale.errors.ConfigError
        Unknown kind or parameter, or a bad value; the message names the key.
    """
    import velscale.sim.spline_trajectories  # noqa: F401  (registers waypoints, table, sampled)

    if "kind" not in data:
        raise ConfigError(f"{where}.kind is missing (one of {sorted(TRAJECTORY_KINDS)})")
    kind = data["kind"]
    cls = TRAJECTORY_KINDS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise ConfigError(f"{where}.kind = {kind!r} must be one of {sorted(TRAJECTORY_KINDS)}")
    params = {k: v for k, v in data.items() if k != "kind"}
    from_config = getattr(cls, "from_config", None)
    if from_config is not None:
        return from_config(params, where=where)
    return build_dataclass(cls, params, where=where)


def desired_angles(
    dp: ArrayLike, ddp: ArrayLike, *, sigma: int = 1, psi0: float | None = None
) -> tuple[FloatArray, FloatArray]:
    """Desired Euler angles along a trajectory and their rates (eq. 25-27, corrected in spec §7).

    Parameters
    ----------
    dp, ddp : array_like, shape (N, 3)
        ṗ_d (m/s) and p̈_d (m/s²) at increasing times.
    sigma : {1, -1}
        Motion strategy: +1 forward (x^B along ṗ_d), −1 backward.
    psi0 : float, optional
        Yaw to start near, rad: the first ψ_d is the branch of atan2 nearest to it (spec §4.2). Default:
        the principal value.

    Returns
    -------
    eta_od : numpy.ndarray, shape (N, 3)
        [φ_d, θ_d, ψ_d], rad; ψ_d is continuous (Atan2c, i.e. unwrapped along the samples).
    rates : numpy.ndarray, shape (N, 3)
        [φ̇_d, θ̇_d, ψ̇_d], rad/s (spec §4.2 with h → ṗ_d, ḣ → p̈_d).

    Notes
    -----
    Misprint fixed (spec §7): eq. 26 reads atan2(σẏ_d, σż_d); the azimuth uses ẋ_d. θ_d is written as
    atan(−σż_d/ρ), ρ = √(ẋ_d² + ẏ_d²), which equals eq. 27 once ψ_d is that azimuth. Where ρ = 0 (vertical
    motion) ψ_d is held at the previous sample and its rate set to 0, as in the VFO guard of spec §4.6.
    """
    if sigma not in (1, -1):
        raise ValidationError(f"sigma = {sigma!r} must be +1 or -1")
    v = np.atleast_2d(finite_array("dp", dp, shape=(3,), unit="m/s"))
    a = np.atleast_2d(finite_array("ddp", ddp, shape=(3,), unit="m/s^2"))
    if v.shape != a.shape:
        raise ValidationError(f"dp and ddp must have the same shape, got {v.shape} and {a.shape}")
    s = float(sigma)
    rho2, rho, flat, theta, psi = _angles(v, s, psi0)
    safe = np.where(flat, 1.0, rho2)
    dpsi = np.where(flat, 0.0, (a[:, 1] * v[:, 0] - v[:, 1] * a[:, 0]) / safe)
    drho = np.where(flat, 0.0, (v[:, 0] * a[:, 0] + v[:, 1] * a[:, 1]) / np.sqrt(safe))
    den = rho2 + v[:, 2] ** 2
    dtheta = np.where(
        den > 0.0, -s * (a[:, 2] * rho - v[:, 2] * drho) / np.where(den > 0, den, 1.0), 0.0
    )
    zeros = np.zeros_like(psi)
    return np.stack([zeros, theta, psi], axis=1), np.stack([zeros, dtheta, dpsi], axis=1)


def desired_attitude(dp: ArrayLike, *, sigma: int = 1, psi0: float | None = None) -> FloatArray:
    """[φ_d, θ_d, ψ_d] of `desired_angles` without the rates (rad, shape (N, 3)): what the
    simulator logs as η_d's angles, the same values (one implementation, `_angles`)."""
    if sigma not in (1, -1):
        raise ValidationError(f"sigma = {sigma!r} must be +1 or -1")
    v = np.atleast_2d(finite_array("dp", dp, shape=(3,), unit="m/s"))
    _, _, _, theta, psi = _angles(v, float(sigma), psi0)
    out = np.zeros((psi.size, 3))
    out[:, 1] = theta
    out[:, 2] = psi
    return out


def _angles(
    v: FloatArray, s: float, psi0: float | None
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], FloatArray, FloatArray]:
    """ρ², ρ, the samples with ρ = 0, θ_d and the continuous ψ_d of `desired_angles` (eq. 25-27)."""
    rho2 = v[:, 0] ** 2 + v[:, 1] ** 2
    rho = np.sqrt(rho2)
    flat = rho <= 1e-12
    psi = np.arctan2(s * v[:, 1], s * v[:, 0])
    if flat.any():  # hold the previous azimuth where it is undefined
        idx = np.where(~flat, np.arange(psi.size), 0)
        np.maximum.accumulate(idx, out=idx)
        psi = psi[idx]
    psi = np.unwrap(psi)
    if psi0 is not None:
        psi = psi + 2.0 * np.pi * np.round((float(psi0) - psi[0]) / (2.0 * np.pi))
    theta = np.arctan2(-s * v[:, 2], rho)
    return rho2, rho, flat, theta, psi
