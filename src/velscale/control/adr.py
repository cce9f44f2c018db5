"""Error-based ADR dynamic controllers [reconstructed, spec §6; bandwidth tuning src:S2, S3].

**Output feedback** (`ADRController`, the cascade's inner loop; it needs only η and ν_s, as the paper
says). The virtual configuration η_ν(t) = η(0) + ∫ J(η)ν_s dt gives the measurable error ξ = η_ν − η,
whose derivative ξ̇ = J(η)(ν_s − ν) is the velocity error seen in {G}, and

    ξ̈ = −J B̂ τ + F,   F = J̇e_ν + J(ν̇_s − f) − J(B − B̂)τ   (total disturbance; ν̇_s is never computed)

with the nominal B̂ = M̂⁻¹S_act, M̂ = diag(M). A 3rd-order ESO per component (`eso_update`, b = J(η)B̂τ)
estimates ẑ₂ ≈ ξ̇, ẑ₃ ≈ F, and

    τ = B̂⁺ J⁻¹(η)(ω_c ẑ₂ + ẑ₃)                (B̂⁺ Moore-Penrose: unactuated rows are dropped)

so that ξ̈ ≈ −ω_c ξ̇: a first-order velocity-error loop of bandwidth ω_c. The velocity estimate for the
kinematic loop is ν̂ = ν_s,k−1 − J⁻¹(η_k) ẑ₂ (spec §6, §3 step 2).

Timing (spec §3): at a sample t_k the observer and η_ν are first advanced over t_k − t_{k−1} with the
data of sample k−1 (ξ_{k−1}, τ_{k−1}, ν_s,k−1, J(η_{k−1})), then τ_k is computed from ẑ(t_k). For
t < T_start the controller is dormant: τ = 0 and ν_s = 0 (the command is ignored), so η_ν stays at η(0)
and ξ = η(0) − η records the passive drift of the vehicle, while the observer runs with τ = 0 fed to
it (spec §3 start-up) and learns that drift.

**State feedback** (`StateFeedbackADR`, spec §6 end, for tests or when ν is measured): e = ν_s − ν,
ė = −B̂τ + F_ν, a 2nd-order ESO per axis (gains 2ω_o, ω_o²) estimates F̂_ν = ẑ₂ and
τ_k = B̂⁺(ω_c e_k + F̂_ν) with the *measured* e_k (the observer's ẑ₁ is only a one-step prediction of
e_k from e_{k−1}; using it would delay a new command by one sample).

The laws are `velscale.control._kernels.adr_observe` / `adr_control` / `sf_adr_step`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from velscale._validate import FloatArray, finite_scalar
from velscale.control import _kernels as K
from velscale.control._common import check_eso_dt, check_time, eta_vec, ro, time_value, vec
from velscale.control._records import ADRLaw, ObserverState, SFADRState
from velscale.control.gains import ADR_SIM, ADRGains
from velscale.errors import ValidationError
from velscale.vehicle._kernels import is_diagonal
from velscale.vehicle.model import RigidBody


def nominal_matrices(
    vehicle_nominal: RigidBody, mass_scale: float
) -> tuple[FloatArray, FloatArray]:
    """(B̂, B̂⁺) with B̂ = (mass_scale · diag(M))⁻¹ S_act (spec §6), both (6, 6) contiguous."""
    if not isinstance(vehicle_nominal, RigidBody):
        raise ValidationError(
            f"vehicle_nominal must be a RigidBody, got {type(vehicle_nominal).__name__}"
        )
    B_hat = np.ascontiguousarray(vehicle_nominal.nominal_input_matrix(mass_scale))
    B_pinv = np.ascontiguousarray(np.linalg.pinv(B_hat))
    return B_hat, B_pinv


def command6(nu_s: Any) -> FloatArray:
    """ν_s as a 6-vector: a reduced [u, p, q, r] is expanded to [u, 0, 0, p, q, r] (paper eq. 8).

    Only the shapes (6,) and (4,) are accepted (one sample, no batches).
    """
    try:
        shape = np.shape(nu_s)
    except (TypeError, ValueError):  # ragged nesting
        shape = None
    if shape == (4,):
        r = vec("nu_s", nu_s, 4, "m/s, rad/s")
        return np.array([r[0], 0.0, 0.0, r[1], r[2], r[3]])
    if shape != (6,):
        raise ValidationError(
            f"nu_s must have shape (6,) [u, v, w, p, q, r] or (4,) [u, p, q, r], got {shape}"
        )
    return vec("nu_s", nu_s, 6, "m/s, rad/s")


@dataclass(frozen=True, slots=True, eq=False)
class ADRStep:
    """One ADR sample (a new record; arrays read-only).

    Attributes
    ----------
    t : float
        Sample time, s.
    active : bool
        False while dormant (t < T_start): τ = 0 and ν_s = 0.
    tau : numpy.ndarray, shape (6,)
        Generalised forces τ, N and N m.
    nu_s : numpy.ndarray, shape (6,)
        The command applied (stored for the next observer update), m/s and rad/s.
    nu_hat : numpy.ndarray, shape (6,)
        Velocity estimate ν̂ at `t`, m/s and rad/s: ν_s,k−1 − J⁻¹(η)ẑ₂ for the output feedback; the
        measured ν itself for the state feedback (ν is measured there, nothing is estimated).
    z : numpy.ndarray, shape (3, 6) or (2, 6)
        Observer state at `t`.
    xi : numpy.ndarray, shape (6,)
        Output feedback: ξ = η_ν − η at `t` (m, rad); state feedback: e = ν_s − ν (m/s, rad/s).
    """

    t: float
    active: bool
    tau: FloatArray
    nu_s: FloatArray
    nu_hat: FloatArray
    z: FloatArray
    xi: FloatArray


class _ADRBlock:
    """What `ADRController` and `StateFeedbackADR` share: the constructor's checks (spec §6), the
    nominal B̂ = (mass_scale · diag(M))⁻¹ S_act and B̂⁺, the buffers of the applied command ν_s and of
    τ, the kernels' scratch rows and the time of the last step."""

    __slots__ = (
        "B_hat",
        "B_pinv",
        "T_start",
        "_nu_s",
        "_t0",
        "_t_done",
        "_tau",
        "_work",
        "dt",
        "gains",
        "mass_scale",
    )

    def __init__(
        self,
        vehicle_nominal: RigidBody,
        gains: Any,
        dt: Any,
        T_start: Any,
        mass_scale: Any,
        work_rows: int,
    ) -> None:
        """Check the arguments of the public constructor (errors name the field and unit)."""
        if not isinstance(gains, ADRGains):
            raise ValidationError(f"gains must be an ADRGains, got {type(gains).__name__}")
        self.gains = gains
        self.dt = finite_scalar("dt", dt, unit="s", positive=True)
        self.T_start = finite_scalar("T_start", T_start, unit="s")
        self.mass_scale = finite_scalar("mass_scale", mass_scale, positive=True)
        check_eso_dt(gains.omega_o, self.dt, where=type(self).__name__)
        self.B_hat, self.B_pinv = nominal_matrices(vehicle_nominal, self.mass_scale)
        self._work = np.zeros((work_rows, 6))
        self._nu_s = np.zeros(6)
        self._tau = np.zeros(6)
        self._t0 = 0.0
        self._t_done = -math.inf


class ADRController(_ADRBlock):
    """Output-feedback, error-based ADR controller with its ESO [reconstructed, spec §6].

    Parameters
    ----------
    vehicle_nominal : RigidBody
        Nominal model; only diag(M) and S_act are used (B̂ = diag(M)⁻¹S_act).
    gains : ADRGains
        ω_c, ω_o (default `ADR_SIM`).
    dt : float
        Nominal sampling period τ_s, s (ESO check: ω_o τ_s < 2 required, ≤ 0.35 recommended, a
        warning above). Measured intervals are checked against 2 only (an error). In the cascade the
        closed loop diverges beyond ω_o τ_s ≈ 0.9 (`velscale.control._common.ESO_CLOSED_LOOP`).
    T_start : float
        End of the dormant phase, s (absolute time; τ = ν_s = 0 for t < T_start). Default 5 (spec §3,
        §9); `StateFeedbackADR` defaults to 0.
    mass_scale : float
        M̂ = mass_scale · diag(M) (robustness tests: 0.7-1.3).

    Notes
    -----
    Use `estimate` (advance the observer, get ν̂) before the kinematic loop, then `step` with the scaled
    command; `step` calls `estimate` itself when it has not been called at that time.
    """

    __slots__ = ("_law", "_nu_hat", "_obs", "_t_est")

    def __init__(
        self,
        vehicle_nominal: RigidBody,
        gains: ADRGains = ADR_SIM,
        *,
        dt: float = 0.01,
        T_start: float = 5.0,
        mass_scale: float = 1.0,
    ) -> None:
        # the kernels' scratch: 8 rows, of which 6-7 keep the attitude of the last sample
        super().__init__(vehicle_nominal, gains, dt, T_start, mass_scale, work_rows=8)
        self._obs = ObserverState(
            float(gains.omega_o),
            self.B_hat,
            np.zeros((3, 6)),
            np.zeros(6),
            np.zeros(6),
            np.zeros(1),
            np.zeros(1),
            is_diagonal(self.B_hat),
        )
        self._law = ADRLaw(float(gains.omega_c), self.B_pinv, is_diagonal(self.B_pinv))
        self._nu_hat = np.zeros(6)
        self.reset(0.0, np.zeros(6))

    def reset(self, t0: float, eta0: Any) -> None:
        """Restart at `t0` s from the configuration `eta0` (6,): ẑ = 0, η_ν = η_prev = eta0, ν_s = τ = 0."""
        self._t0 = check_time("t0", t0, -math.inf, allow_equal=True)
        e = eta_vec("eta0", eta0)
        o = self._obs
        o.z[:] = 0.0
        o.eta_v[:] = e
        o.eta_prev[:] = e
        o.t_prev[0] = self._t0
        o.dt_last[0] = 0.0
        self._nu_s[:] = 0.0
        self._tau[:] = 0.0
        self._nu_hat[:] = 0.0
        self._t_done = -math.inf
        self._t_est = -math.inf

    @property
    def t_prev(self) -> float:
        """Time of the last observer update (the previous sample; t0 after `reset`), s."""
        return float(self._obs.t_prev[0])

    def estimate(self, t: float, eta_meas: Any) -> FloatArray:
        """Advance the ESO and η_ν to `t` and return ν̂ = ν_s,prev − J⁻¹(η)ẑ₂ (spec §6), shape (6,).

        Idempotent within one sample: calling it again at the same `t` before `step` changes nothing.
        `t` is checked first (a number, finite, increasing); `eta_meas` must be a finite (6,) array
        with |θ| < THETA_GUARD (`velscale.errors.SingularityError` otherwise: J(η) in the ESO update
        is singular at ±π/2).
        """
        tf = time_value("t", t)
        e = eta_vec("eta_meas", eta_meas)
        pending = self._t_est > self._t_done  # estimated at a sample that has no step yet
        if pending and tf == self._t_est:
            return self._nu_hat.copy()
        first = self._t_done == -math.inf and not pending
        t_last = max(self._t_done, self._t_est) if not first else self._t0
        tf = check_time("t", tf, t_last, allow_equal=first)
        dt = tf - self._obs.t_prev[0]
        if dt > 0.0 and self.gains.omega_o * dt >= 2.0:
            check_eso_dt(self.gains.omega_o, dt, where="ADRController.estimate")
        K.adr_observe(tf, e, self._obs, self._nu_s, self._tau, self._nu_hat, self._work)
        self._t_est = tf
        return self._nu_hat.copy()

    def step(self, t: float, eta_meas: Any, nu_s: Any) -> ADRStep:
        """τ at time `t` for the measured η and the scaled command ν_s (spec §6).

        Parameters
        ----------
        t : float
            Sample time, s.
        eta_meas : array_like, shape (6,)
            Measured configuration, m and rad.
        nu_s : array_like, shape (6,) or (4,)
            Scaled command [u, 0, 0, p, q, r] or reduced [u, p, q, r], m/s and rad/s; ignored
            (taken as 0) while dormant.

        Returns
        -------
        ADRStep
        """
        tf = time_value("t", t)
        e = eta_vec("eta_meas", eta_meas)
        cmd = command6(nu_s)
        if not (self._t_est > self._t_done and tf == self._t_est):
            self.estimate(tf, e)
        tf = self._t_est
        active = tf >= self.T_start
        K.adr_control(active, e, cmd, self._law, self._obs.z, self._nu_s, self._tau, self._work)
        self._t_done = tf
        return ADRStep(
            tf,
            bool(active),
            ro(self._tau),
            ro(self._nu_s),
            ro(self._nu_hat),
            ro(self._obs.z),
            ro(self._obs.eta_v - e),
        )


class StateFeedbackADR(_ADRBlock):
    """State-feedback error-based ADR [reconstructed, spec §6 end]: e = ν_s − ν, τ = B̂⁺(ω_c e + F̂).

    Parameters are those of `ADRController`, except that `T_start` defaults to 0 (active from the
    first sample): this block is meant for unit tests and for plants with measured ν, which start from
    a known state and need no dormant phase for the observer to settle; pass ``T_start=5.0`` for the
    start-up of spec §3. `step(t, nu_meas, nu_s)` first advances the 2nd-order ESO over the measured
    interval with the previous sample's e and τ, then applies τ_k = B̂⁺(ω_c e_k + ẑ₂) with the measured
    e_k = ν_s,k − ν_k (so τ responds to a new command or error at the same sample).

    Notes
    -----
    Deviation from the spec's "τ = B̂⁺(ω_c ê + F̂_ν)": ê is the measured e_k, not ẑ₁. With the
    predictor-form ESO (updated at the next sample, spec §3 step 7) ẑ₁ at t_k is predicted from
    e_{k−1}, which made τ react one sample late; pinned by
    ``test_state_feedback_reacts_at_the_first_active_sample``. ADRStep.nu_hat is the measured ν.
    """

    __slots__ = ("_sf",)

    def __init__(
        self,
        vehicle_nominal: RigidBody,
        gains: ADRGains = ADR_SIM,
        *,
        dt: float = 0.01,
        T_start: float = 0.0,
        mass_scale: float = 1.0,
    ) -> None:
        super().__init__(vehicle_nominal, gains, dt, T_start, mass_scale, work_rows=2)
        self._sf = SFADRState(
            float(gains.omega_c),
            float(gains.omega_o),
            self.B_hat,
            self.B_pinv,
            np.zeros((2, 6)),
            np.zeros(1),
            np.zeros(6),
        )
        self.reset(0.0)

    def reset(self, t0: float = 0.0, nu0: Any = None) -> None:
        """Restart at `t0` s: ẑ = 0 (ẑ₁ = −ν0 when `nu0` is given), ν_s = τ = 0."""
        self._t0 = check_time("t0", t0, -math.inf, allow_equal=True)
        sf = self._sf
        sf.z[:] = 0.0
        sf.e[:] = 0.0
        sf.t_prev[0] = self._t0
        if nu0 is not None:
            n = vec("nu0", nu0, 6, "m/s, rad/s")
            sf.z[0] = -n
            sf.e[:] = -n
        self._nu_s[:] = 0.0
        self._tau[:] = 0.0
        self._t_done = -math.inf

    def step(self, t: float, nu_meas: Any, nu_s: Any) -> ADRStep:
        """τ at time `t` for the measured ν (6,) and the command ν_s ((6,) or reduced (4,))."""
        t_last = self._t_done if self._t_done > -math.inf else self._t0
        tf = check_time("t", t, t_last, allow_equal=self._t_done == -math.inf)
        n = vec("nu_meas", nu_meas, 6, "m/s, rad/s")
        cmd = command6(nu_s)
        dt = tf - self._sf.t_prev[0]
        if dt > 0.0 and self.gains.omega_o * dt >= 2.0:
            check_eso_dt(self.gains.omega_o, dt, where="StateFeedbackADR.step")
        active = tf >= self.T_start
        K.sf_adr_step(tf, n, cmd, active, self._sf, self._nu_s, self._tau, self._work)
        self._t_done = tf
        return ADRStep(
            tf, bool(active), ro(self._tau), ro(self._nu_s), ro(n), ro(self._sf.z), ro(self._sf.e)
        )
