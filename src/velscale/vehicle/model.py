"""The 6-DOF rigid-body vehicle of spec §2 (Fossen's standard equations), as a frozen parameter record.

    M ν̇ + C(ν)ν + D(ν)ν + g(η) = S_act τ + τ_dist(t),      η̇ = J(η)ν          (spec §2, paper eq. 2, 5)

- {B} has its origin at the centre of gravity (paper §2.1), so r_g = 0; the centre of buoyancy is BG
  metres above it, r_b = [0, 0, −BG] ({B} is forward-right-down).
- M = M_RB + M_A, M_RB = blkdiag(m I₃, I_b); M_A is the added mass (diagonal in the presets).
- C(ν) is the single Coriolis formula linear in M (rigid body and added mass together), with
  a₁ = M₁₁ν₁ + M₁₂ν₂, a₂ = M₂₁ν₁ + M₂₂ν₂ and C = [[0, −S(a₁)], [−S(a₁), −S(a₂)]].
- D(ν) = diag(d_l) + diag(d_q ⊙ |ν|).
- g(η) = [(W−B)sθ, −(W−B)cθsφ, −(W−B)cθcφ, BG·B·cθsφ, BG·B·sθ, 0], W = m g, B = buoyancy `B_f`.
- In the paper's form (eq. 5): f = −M⁻¹(Cν + Dν + g − τ_dist), B = M⁻¹S_act; the controller uses the
  nominal B̂ = diag(M)⁻¹ S_act (spec §6), see `RigidBody.nominal_input_matrix`.

Disturbances τ_dist (N, N m, body frame) are an argument of the plant, not a parameter of the vehicle:
a constant 6-vector, or a callable ``tau_dist(t) -> (6,)``. The compiled closed loop holds τ_dist over
each control period like τ (zero-order hold), so a callable is evaluated by the simulator at the control
sample times before the loop starts.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from velscale._validate import FloatArray, finite_array, finite_scalar, positive_int, readonly
from velscale.errors import ValidationError
from velscale.vehicle import _kernels as _k
from velscale.vehicle._kernels import PlantModel
from velscale.vehicle.kinematics import _check_theta, _vec6

_DOF_UNITS = ("kg", "kg", "kg", "kg m^2", "kg m^2", "kg m^2")


def _square(name: str, value: Any, n: int, unit: str, *, psd: bool, pd: bool) -> FloatArray:
    """An n-vector (taken as a diagonal) or an (n, n) symmetric matrix, checked; a read-only copy."""
    arr = finite_array(name, value, unit=unit)
    if arr.shape == (n,):
        for i, v in enumerate(arr.tolist()):
            if pd and not v > 0.0:
                raise ValidationError(f"{name}[{i}] = {v!r} must be > 0 ({unit})")
            if psd and not v >= 0.0:
                raise ValidationError(f"{name}[{i}] = {v!r} must be >= 0 ({unit})")
        arr = np.diag(arr)
    elif arr.shape != (n, n):
        raise ValidationError(f"{name} must have shape ({n},) or ({n}, {n}), got {arr.shape}")
    if (psd or pd) and not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12):
        asym = np.abs(arr - arr.T)
        i, j = (int(k) for k in np.unravel_index(int(np.argmax(asym)), asym.shape))
        raise ValidationError(
            f"{name}[{i}, {j}] = {float(arr[i, j])!r} must equal {name}[{j}, {i}] = "
            f"{float(arr[j, i])!r}: {name} must be symmetric ({unit})"
        )
    if pd or psd:
        ev = np.linalg.eigvalsh(0.5 * (arr + arr.T))
        if pd and not ev.min() > 0.0:
            raise ValidationError(
                f"{name} must be positive definite, min eigenvalue {float(ev.min())!r} ({unit})"
            )
        if psd and ev.min() < -1e-12 * max(1.0, float(np.abs(ev).max())):
            raise ValidationError(
                f"{name} must be positive semidefinite, min eigenvalue {float(ev.min())!r} ({unit})"
            )
    return readonly(arr)


def _nonneg6(name: str, value: Any, units: tuple[str, ...]) -> FloatArray:
    arr = finite_array(name, value)
    if arr.shape != (6,):
        raise ValidationError(f"{name} must have shape (6,), got {arr.shape}")
    for i, v in enumerate(arr.tolist()):
        if not v >= 0.0:
            raise ValidationError(f"{name}[{i}] = {v!r} must be finite and >= 0 ({units[i]})")
    return readonly(arr)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class RigidBody:
    """Parameters of the 6-DOF rigid-body vehicle of spec §2; arrays are stored read-only.

    Parameters
    ----------
    m : float
        Mass, kg (> 0).
    I_b : array_like, shape (3,) or (3, 3)
        Rigid-body inertia about the CG in {B}, kg m² (diagonal or symmetric positive definite).
    M_A : array_like, shape (6,) or (6, 6)
        Added-mass matrix [m_u, m_v, m_w, I_Ap, I_Aq, I_Ar] (kg, kg m²), symmetric positive semidefinite.
    d_l : array_like, shape (6,)
        Linear damping, N s/m (surge, sway, heave) and N m s/rad (roll, pitch, yaw), ≥ 0.
    d_q : array_like, shape (6,)
        Quadratic damping, N s²/m² and N m s²/rad², ≥ 0.
    B_f : float
        Buoyancy force, N (≥ 0); B_f = m g is neutral buoyancy.
    BG : float
        Height of the centre of buoyancy above the CG, m (≥ 0; > 0 makes roll and pitch
        pendulum-stable, 0 is neutral). A centre of buoyancy below the CG (BG < 0, pendulum-unstable)
        is rejected.
    S_act : array_like, shape (6,) or (6, 6)
        Actuation matrix (ν̇ gets M⁻¹S_act τ); a 6-vector is a diagonal (1 = actuated, 0 = not).
    g : float
        Gravitational acceleration, m/s² (default 9.81).

    Notes
    -----
    Derived (read-only) attributes: `M` = M_RB + M_A (6, 6), `M_inv`, `W` = m g (N). The plant itself
    is `dynamics` / `step_rk4` (checked) or the compiled `velscale.vehicle._kernels.plant_rhs` /
    `plant_step_rk4` with ``body.kernel_record()``. The checked wrappers share one cached copy of the
    parameters and allocate only their (8, 6) scratch per call, so they may be called from several
    threads at once.
    """

    m: float
    I_b: FloatArray
    M_A: FloatArray
    d_l: FloatArray
    d_q: FloatArray
    B_f: float
    BG: float
    S_act: FloatArray
    g: float = 9.81
    M: FloatArray = field(init=False, repr=False)
    M_inv: FloatArray = field(init=False, repr=False)
    W: float = field(init=False, repr=False)
    _plant: PlantModel = field(init=False, repr=False)

    def __post_init__(self) -> None:
        s = object.__setattr__
        m = finite_scalar("m", self.m, unit="kg", positive=True)
        g = finite_scalar("g", self.g, unit="m/s^2", positive=True)
        s(self, "m", m)
        s(self, "g", g)
        s(self, "B_f", finite_scalar("B_f", self.B_f, unit="N", nonnegative=True))
        s(self, "BG", finite_scalar("BG", self.BG, unit="m", nonnegative=True))
        I_b = _square("I_b", self.I_b, 3, "kg m^2", psd=False, pd=True)
        M_A = _square("M_A", self.M_A, 6, "kg, kg m^2", psd=True, pd=False)
        s(self, "I_b", I_b)
        s(self, "M_A", M_A)
        s(self, "d_l", _nonneg6("d_l", self.d_l, ("N s/m",) * 3 + ("N m s/rad",) * 3))
        s(self, "d_q", _nonneg6("d_q", self.d_q, ("N s^2/m^2",) * 3 + ("N m s^2/rad^2",) * 3))
        S = finite_array("S_act", self.S_act)
        if S.shape == (6,):
            S = np.diag(S).astype(np.float64)
        elif S.shape != (6, 6):
            raise ValidationError(f"S_act must have shape (6,) or (6, 6), got {S.shape}")
        if not np.any(S):
            raise ValidationError("S_act must not be all zero (no actuation)")
        s(self, "S_act", readonly(S))
        M = np.zeros((6, 6))
        M[:3, :3] = m * np.eye(3)
        M[3:, 3:] = I_b
        M += M_A
        s(self, "M", readonly(M))
        s(self, "M_inv", readonly(np.asarray(np.linalg.inv(M), dtype=np.float64)))
        s(self, "W", m * g)
        # The parameter part of `kernel_record` for the checked wrappers `dynamics` / `step_rk4`:
        # private writable copies (the same array types as `kernel_record`, so one compiled
        # specialisation serves both), built once; each call adds its own fresh `work` scratch.
        s(self, "_plant", self._plant_params())

    # ------------------------------------------------------------------ derived quantities
    @property
    def neutrally_buoyant(self) -> bool:
        """True when B_f equals W = m g to 1e-12 relative."""
        return math.isclose(self.B_f, self.W, rel_tol=1e-12, abs_tol=0.0)

    def input_matrix(self) -> FloatArray:
        """True input matrix B = M⁻¹ S_act of eq. 5 (spec §2), shape (6, 6)."""
        return np.asarray(self.M_inv @ self.S_act)

    def nominal_input_matrix(self, mass_scale: float = 1.0) -> FloatArray:
        """Nominal B̂ = M̂⁻¹ S_act with M̂ = mass_scale · diag(M) (spec §6; robustness: 0.7-1.3).

        Parameters
        ----------
        mass_scale : float
            Factor applied to the nominal inertia, > 0 (1 = exact diagonal).

        Returns
        -------
        numpy.ndarray, shape (6, 6)
        """
        k = finite_scalar("mass_scale", mass_scale, positive=True)
        return np.asarray(np.diag(1.0 / (k * np.diag(self.M))) @ self.S_act)

    def kinetic_energy(self, nu: Any) -> float:
        """½ νᵀ M ν, J."""
        n = _vec6("nu", nu, "m/s, rad/s")
        return float(0.5 * n @ self.M @ n)

    def potential_energy(self, eta: Any) -> float:
        """Potential of the restoring forces g(η) (spec §2), J, zero at η = 0.

        (W − B_f)·z (z down, NED) plus the righting term BG·B_f·(1 − cφcθ); its gradient mapped by
        J(η)ᵀ is g(η), so that ½νᵀMν + U(η) is non-increasing for the unforced plant.
        """
        e = _vec6("eta", eta, "m, rad")
        return float(
            -(self.W - self.B_f) * e[2]
            + self.BG * self.B_f * (1.0 - math.cos(e[3]) * math.cos(e[4]))
        )

    def _plant_params(self) -> PlantModel:
        """A `PlantModel` of writable copies of the parameters, with an empty ``work``."""
        return PlantModel(
            np.array(self.M),
            np.array(self.M_inv),
            np.array(self.S_act),
            np.array(self.d_l),
            np.array(self.d_q),
            float(self.W),
            float(self.B_f),
            float(self.BG),
            np.zeros((0, 6)),
            _k.is_diagonal(self.M, self.M_inv, self.S_act),
        )

    def kernel_record(self) -> PlantModel:
        """The `velscale.vehicle._kernels.PlantModel` read by `plant_rhs` / `plant_step_rk4`.

        Returns
        -------
        PlantModel
            ``M``, ``M_inv``, ``S_act`` (6, 6), ``d_l``, ``d_q`` (6,), ``W`` (N), ``B_f`` (N), ``BG``
            (m), ``work`` (8, 6) scratch and ``diagonal`` (M, M⁻¹, S_act diagonal: the kernels skip
            the products with their zeros, bit for bit the same results). The arrays are fresh writable float64 copies, so each
            record can be used by one loop at a time (``work`` is not shareable between concurrently
            running loops).
        """
        return self._plant_params()._replace(work=np.zeros((8, 6)))

    def replace(self, **changes: Any) -> RigidBody:
        """A copy with some parameters changed (validated again); derived fields are recomputed."""
        bad = set(changes) - {f.name for f in dataclasses.fields(self) if f.init}
        if bad:
            raise ValidationError(f"RigidBody has no parameter(s) {sorted(bad)}")
        kw = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        kw.update(changes)
        return RigidBody(**kw)

    def dynamics(
        self, eta: Any, nu: Any, tau: Any, tau_dist: Any = None
    ) -> tuple[FloatArray, FloatArray]:
        """Right-hand side of the plant, (η̇, ν̇) (paper eq. 2 and 5, spec §2); checked wrapper.

        Parameters
        ----------
        eta : array_like, shape (6,)
            Configuration [x, y, z, φ, θ, ψ], m and rad; |θ| < `THETA_GUARD`.
        nu : array_like, shape (6,)
            Body velocities [u, v, w, p, q, r], m/s and rad/s.
        tau : array_like, shape (6,)
            Generalised control forces [τ_u … τ_r], N and N m (mapped through S_act).
        tau_dist : array_like, shape (6,), optional
            Disturbance forces in {B}, N and N m (not mapped through S_act); default 0.

        Returns
        -------
        deta, dnu : numpy.ndarray, shape (6,)
            η̇ = J(η)ν and ν̇ = M⁻¹(S_act τ + τ_dist − C(ν)ν − D(ν)ν − g(η)).

        Raises
        ------
        ValidationError
            When an input is not a finite array of shape exactly (6,).
        SingularityError
            When |θ| = |eta[4]| ≥ `THETA_GUARD` (paper Remark 1).
        """
        e, n, t, d = self._inputs(eta, nu, tau, tau_dist)
        deta = np.empty(6)
        dnu = np.empty(6)
        _k.plant_rhs(e, n, t, d, deta, dnu, self._record_with_work())
        return deta, dnu

    def step_rk4(
        self, eta: Any, nu: Any, tau: Any, dt: float, n_sub: int = 5, tau_dist: Any = None
    ) -> tuple[FloatArray, FloatArray]:
        """Advance (η, ν) over `dt` s with RK4 in `n_sub` substeps, τ and τ_dist held (spec §2, §9).

        Parameters
        ----------
        eta, nu, tau, tau_dist : array_like, shape (6,)
            As in `dynamics` (m and rad; m/s and rad/s; N and N m); |θ| < `THETA_GUARD` at the start.
        dt : float
            Interval, s (> 0).
        n_sub : int
            Number of equal RK4 substeps (an integer ≥ 1; bools are rejected).

        Returns
        -------
        eta, nu : numpy.ndarray, shape (6,)
            New arrays at t + dt; the compiled `plant_step_rk4` is the in-place version the simulator
            uses. Only the initial θ is checked: like the simulator, check the result before the next
            step.

        Raises
        ------
        ValidationError
            Bad shapes, non-finite values, dt ≤ 0 or a bad `n_sub`.
        SingularityError
            When |θ| = |eta[4]| ≥ `THETA_GUARD` (paper Remark 1).
        """
        e, n, t, d = self._inputs(eta, nu, tau, tau_dist)
        h = finite_scalar("dt", dt, unit="s", positive=True)
        ns = positive_int("n_sub", n_sub)
        e = e.copy()
        n = n.copy()
        _k.plant_step_rk4(e, n, t, d, h, ns, self._record_with_work())
        return e, n

    def _record_with_work(self) -> PlantModel:
        """The cached parameters plus a fresh (8, 6) scratch (so concurrent calls never share it)."""
        return self._plant._replace(work=np.zeros((8, 6)))

    def _inputs(
        self, eta: Any, nu: Any, tau: Any, tau_dist: Any
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Checked, contiguous (6,) float64 inputs of the plant wrappers (θ guarded)."""
        e = np.ascontiguousarray(_vec6("eta", eta, "m, rad"))
        n = np.ascontiguousarray(_vec6("nu", nu, "m/s, rad/s"))
        t = np.ascontiguousarray(_vec6("tau", tau, "N, N m"))
        d = (
            np.zeros(6)
            if tau_dist is None
            else np.ascontiguousarray(_vec6("tau_dist", tau_dist, "N, N m"))
        )
        _check_theta(float(e[4]), "eta")
        return e, n, t, d
