"""The cascaded VFO-ADR controller with the velocity-scaling block between the loops (paper Fig. 2).

One sample at time t_k (spec §3; `velscale.control._kernels.cascade_step`):

1. (step 7 of sample k−1, done now that the interval dt = t_k − t_{k−1} is known) advance the ESO and
   the virtual configuration η_ν with the data of sample k−1 (spec §6);
2. ν̂_k = ν_s,k−1 − J⁻¹(η_k)ẑ₂ (spec §6);
3. VFO (spec §4) → ν_c,k, ν̄_c,k = ν_c[[0, 3, 4, 5]];
4. dormant (t_k < T_start): ν_s = 0, τ = 0 and the scaling memory stays 0 (spec §3 start-up);
   otherwise ν̄_s,k = Scale(ν̄_c,k, ν̄_s,k−1, dt) (spec §5, paper eq. 13-22) — at the first active sample
   the memory is 0, or clip(ν̂ reduced, D_ν) with ``bumpless=True`` (spec §3) — and
   τ_k = B̂⁺J⁻¹(η_k)(ω_c ẑ₂ + ẑ₃) (ADR, spec §6).

The scaling is `velscale.scaling._kernels.scale_row` (one implementation of each law). To insert a
different scaler (e.g. the DAQP QP for Table 3), pass ``scaler=`` to `CascadeController.step`: the same
compiled stages run before and after it (`cascade_pre`, `cascade_post`), and the start-up rules stay here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from velscale._validate import FloatArray, finite_scalar, positive_vector
from velscale.control import _kernels as K
from velscale.control._common import (
    check_eso_dt,
    check_time,
    eta_vec,
    ro,
    vec,
    warn_theta_large,
)
from velscale.control.adr import nominal_matrices
from velscale.control.gains import ADR_SIM, VFO_SIM, ADRGains, VFOGains
from velscale.control.vfo import check_sigma, vfo_par
from velscale.errors import ValidationError
from velscale.scaling.methods import METHOD_CODES, canonical_method
from velscale.vehicle.model import RigidBody

#: Scaling method names accepted by `CascadeController` and their kernel codes (METHOD_*).
#: Kernel code of each canonical method name (the one table lives in `velscale.scaling.methods`).
METHODS: dict[str, int] = METHOD_CODES

# Positions of the elements of CascadeController.kernel_args() (the `*cascade_args` of cascade_step).
ARG_METHOD = 0
ARG_BUMPLESS = 1
ARG_NU_MAX = 2
ARG_A_MAX = 3
ARG_VFO_PAR = 4
ARG_VFO_STATE = 5
ARG_ADR_PAR = 6
ARG_B_HAT = 7
ARG_B_PINV = 8
ARG_Z = 9
ARG_ETA_V = 10
ARG_ETA_PREV = 11
ARG_ADR_STATE = 12
ARG_CASC_STATE = 13
ARG_WORK = 14
ARG_NUBAR_C = 15
ARG_NUBAR_S = 16
ARG_NU_C = 17
ARG_NU_S = 18
ARG_TAU = 19
ARG_NU_HAT = 20
ARG_VFO_AUX = 21

#: A scaler for `CascadeController.step(..., scaler=...)`: ``scaler(nubar_c, nubar_prev, dt)`` with
#: ν̄_c (4,), the memory ν̄_s(t − τ_s) (4,) and the interval dt (s); returns ν̄_s (4,) as an array, or
#: an object with an attribute ``nu_s`` (e.g. `velscale.scaling.ScalingStep`) or ``nubar_s``.
Scaler = Callable[[FloatArray, FloatArray, float], Any]


def method_code(method: Any) -> int:
    """The kernel code of a method name or alias (`velscale.scaling.canonical_method`)."""
    return METHOD_CODES[canonical_method(method)]


class CascadeBuffers(NamedTuple):
    """The live output arrays of a `CascadeController` (the same objects as in `kernel_args`).

    After every `cascade_step(..., *ctrl.kernel_args())` they hold that sample's values; a compiled
    loop copies them into its logs. Do not keep references across samples expecting old values.
    """

    nubar_c: FloatArray  #: (4,) ν̄_c = [u_c, p_c, q_c, r_c], m/s, rad/s
    nubar_s: FloatArray  #: (4,) ν̄_s (0 while dormant), also the scaling memory
    nu_c: FloatArray  #: (6,) ν_c = [u_c, 0, 0, p_c, q_c, r_c]
    nu_s: FloatArray  #: (6,) ν_s = [u_s, 0, 0, p_s, q_s, r_s] applied to the ADR (0 while dormant)
    tau: FloatArray  #: (6,) τ, N and N m (0 while dormant)
    nu_hat: FloatArray  #: (6,) ν̂ from the ESO, m/s and rad/s
    vfo_aux: FloatArray  #: (8,) [θ_a, ψ_a, θ̇_a, ψ̇_a, ‖h‖, ρ, u_c, flags] (see `_kernels`)


@dataclass(frozen=True, slots=True, eq=False)
class CascadeStep:
    """One sample of the cascade (a new record; arrays are read-only copies).

    Attributes
    ----------
    t, dt : float
        Sample time and the interval used by the scaling and the observer, s.
    active : bool
        False while dormant (t < T_start).
    nubar_c, nubar_s : numpy.ndarray, shape (4,)
        Commanded and scaled reduced velocities [u, p, q, r], m/s and rad/s.
    nu_c, nu_s : numpy.ndarray, shape (6,)
        The same as 6-vectors with v = w = 0.
    tau : numpy.ndarray, shape (6,)
        Generalised forces, N and N m.
    nu_hat : numpy.ndarray, shape (6,)
        ESO velocity estimate ν̂.
    s_v, s_a : float
        Scaling factors of eq. 14 and 17 (1.0 for laws without them and while dormant).
    amp_mask, rate_mask : int
        Bits of the reduced axes whose amplitude / rate limit was active (see `velscale.scaling`).
    theta_a, psi_a : float
        VFO auxiliary angles, rad.
    vfo_flags : int
        VFO guard bits (1 ψ_a held, 2 both held, 4 θ_a clamped, 8 |θ| > θ_max).
    """

    t: float
    dt: float
    active: bool
    nubar_c: FloatArray
    nubar_s: FloatArray
    nu_c: FloatArray
    nu_s: FloatArray
    tau: FloatArray
    nu_hat: FloatArray
    s_v: float
    s_a: float
    amp_mask: int
    rate_mask: int
    theta_a: float
    psi_a: float
    vfo_flags: int


class CascadeController:
    """VFO kinematic loop → velocity scaling → output-feedback ADR (paper Fig. 2, spec §3-6).

    Parameters
    ----------
    vehicle_nominal : RigidBody
        Nominal model for the ADR: B̂ = (mass_scale · diag(M))⁻¹ S_act (spec §6).
    vfo_gains : VFOGains
        Default `VFO_SIM` (k_p = 1, k_a = k_φ = 2).
    adr_gains : ADRGains
        Default `ADR_SIM` (ω_c = 7, ω_o = 35).
    nu_max, a_max : float or array_like, shape (4,)
        Limits ν_im (m/s, rad/s ×3) and a_im (m/s², rad/s² ×3) of the reduced axes [u, p, q, r]
        (paper eq. 9-10); default 1 (paper §4).
    method : {"I", "II", "saturation", "none"}
        Scaling law (spec §5).
    dt : float
        Nominal sampling period τ_s, s (the interval of the very first sample). ESO check:
        ω_o τ_s < 2 required, > 0.35 a warning; measured intervals are checked against 2 only.
    T_start : float
        End of the dormant phase, s (absolute time; default 5).
    sigma : {1, -1}
        VFO motion strategy (spec §4.2).
    bumpless : bool
        Start the scaling memory from clip(ν̂[[0, 3, 4, 5]], D_ν) instead of 0 at the first active
        sample (spec §3). Only the reduced axes [u, p, q, r] can be initialised (ν_s has v = w = 0), so
        a vehicle that sinks or slips sideways while dormant still sees a heave/sway velocity error at
        T_start (spec §9, B_f = 0.8W: the same ≈42 N peak with either start).
    mass_scale : float
        Scales M̂ (robustness tests 0.7-1.3).

    Examples
    --------
    The built-in law runs compiled; any other scaler goes between the same compiled stages, e.g.
    method II through the DAQP QP (Table 3)::

        from velscale.scaling import ScalingLimits, scale_method_two_qp
        lim = ScalingLimits(nu_max=1.0, a_max=1.0)
        ctrl = CascadeController(SIM, method="II")
        ctrl.reset(0.0, eta0)
        out = ctrl.step(t, eta, p_d, dp_d, ddp_d,
                        scaler=lambda c, prev, dt: scale_method_two_qp(c, prev, lim, dt))

    Notes
    -----
    ``reset(t0, eta0)`` must be called before the first step. Time must increase strictly between
    steps; the first step may be at t0. The compiled equivalent of `step` is
    ``velscale.control._kernels.cascade_step(t, eta_m, p_d, dp_d, ddp_d, *ctrl.kernel_args())``; it
    mutates the same state, so Python and compiled calls can be mixed.
    """

    __slots__ = (
        "B_hat",
        "B_pinv",
        "T_start",
        "_a_max",
        "_adr_par",
        "_adr_state",
        "_args",
        "_bufs",
        "_casc_state",
        "_eta_prev",
        "_eta_v",
        "_nu_max",
        "_prev",
        "_t0",
        "_t_done",
        "_vfo_par",
        "_vfo_state",
        "_warned",
        "_work",
        "_z",
        "adr_gains",
        "bumpless",
        "dt",
        "mass_scale",
        "method",
        "sigma",
        "vfo_gains",
    )

    def __init__(
        self,
        vehicle_nominal: RigidBody,
        vfo_gains: VFOGains = VFO_SIM,
        adr_gains: ADRGains = ADR_SIM,
        *,
        nu_max: Any = 1.0,
        a_max: Any = 1.0,
        method: str = "I",
        dt: float = 0.01,
        T_start: float = 5.0,
        sigma: int = 1,
        bumpless: bool = False,
        mass_scale: float = 1.0,
    ) -> None:
        if not isinstance(vfo_gains, VFOGains):
            raise ValidationError(f"vfo_gains must be a VFOGains, got {type(vfo_gains).__name__}")
        if not isinstance(adr_gains, ADRGains):
            raise ValidationError(f"adr_gains must be an ADRGains, got {type(adr_gains).__name__}")
        self.vfo_gains = vfo_gains
        self.adr_gains = adr_gains
        self.method = method_code(method)
        self.dt = finite_scalar("dt", dt, unit="s", positive=True)
        self.T_start = finite_scalar("T_start", T_start, unit="s")
        self.sigma = check_sigma(sigma)
        if not isinstance(bumpless, bool | np.bool_):
            raise ValidationError(f"bumpless = {bumpless!r} must be a bool")
        self.bumpless = bool(bumpless)
        self.mass_scale = finite_scalar("mass_scale", mass_scale, positive=True)
        check_eso_dt(adr_gains.omega_o, self.dt, where="CascadeController")
        units4 = ("m/s", "rad/s", "rad/s", "rad/s")
        self._nu_max = np.array(positive_vector("nu_max", nu_max, size=4, unit=units4))
        self._a_max = np.array(
            positive_vector("a_max", a_max, size=4, unit=("m/s^2", "rad/s^2", "rad/s^2", "rad/s^2"))
        )
        self.B_hat, self.B_pinv = nominal_matrices(vehicle_nominal, self.mass_scale)
        self._vfo_par = vfo_par(vfo_gains, self.sigma)
        self._vfo_state = np.zeros(3)
        self._adr_par = np.array([adr_gains.omega_c, adr_gains.omega_o, self.T_start, self.dt])
        self._z = np.zeros((3, 6))
        self._eta_v = np.zeros(6)
        self._eta_prev = np.zeros(6)
        self._adr_state = np.zeros(2)
        self._casc_state = np.zeros(2)
        self._work = np.zeros((6, 6))
        self._prev = np.zeros(4)
        self._bufs = CascadeBuffers(
            np.zeros(4), np.zeros(4), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6),
            np.zeros(8),
        )  # fmt: skip
        b = self._bufs
        self._args: tuple[Any, ...] = (
            self.method, self.bumpless, self._nu_max, self._a_max, self._vfo_par,
            self._vfo_state, self._adr_par, self.B_hat, self.B_pinv, self._z, self._eta_v,
            self._eta_prev, self._adr_state, self._casc_state, self._work, b.nubar_c, b.nubar_s,
            b.nu_c, b.nu_s, b.tau, b.nu_hat, b.vfo_aux,
        )  # fmt: skip
        self._t0 = 0.0
        self._t_done = -math.inf
        self._warned = False
        self.reset(0.0, np.zeros(6))

    # ------------------------------------------------------------------ state
    @property
    def nu_max(self) -> FloatArray:
        """ν_im, shape (4,) (copy)."""
        return self._nu_max.copy()

    @property
    def a_max(self) -> FloatArray:
        """a_im, shape (4,) (copy)."""
        return self._a_max.copy()

    @property
    def outputs(self) -> CascadeBuffers:
        """The live output arrays (the same objects as in `kernel_args`), for logging from a loop."""
        return self._bufs

    def reset(self, t0: float, eta0: Any) -> None:
        """Start again at time `t0` s from the configuration `eta0` (6,) (spec §3, §9).

        ẑ = 0, η_ν = eta0 (so ξ(0) = 0), ν_s = τ = 0, scaling memory 0, ψ_a on the branch of ψ(0).
        """
        self._t0 = check_time("t0", t0, -math.inf, allow_equal=True)
        e = eta_vec("eta0", eta0)
        self._vfo_state[:] = (e[5], e[4], 1.0)
        self._z[:] = 0.0
        self._eta_v[:] = e
        self._eta_prev[:] = e
        self._adr_state[:] = (self._t0, 0.0)
        self._casc_state[:] = 0.0
        self._work[:] = 0.0
        for buf in self._bufs:
            buf[:] = 0.0
        self._t_done = -math.inf
        self._warned = False

    def kernel_args(self) -> tuple[Any, ...]:
        """The ``*cascade_args`` of `velscale.control._kernels.cascade_step` (live state, not copies).

        Returns
        -------
        tuple
            22 elements (positions `ARG_*` in this module); arrays are float64, C-contiguous:

            0. ``method`` int — scaling code (`velscale.scaling._kernels.METHOD_*`).
            1. ``bumpless`` bool — memory from clip(ν̂, D_ν) at the first active sample.
            2. ``nu_max`` (4,) — ν_im. 3. ``a_max`` (4,) — a_im.
            4. ``vfo_par`` (6,) — [k_p, k_a, k_φ, σ, θ_max, ε_h].
            5. ``vfo_state`` (3,) — [ψ_a, θ_a, initialised].
            6. ``adr_par`` (4,) — [ω_c, ω_o, T_start, dt_nominal].
            7. ``B_hat`` (6, 6) — B̂. 8. ``B_pinv`` (6, 6) — B̂⁺.
            9. ``z`` (3, 6) — ESO state. 10. ``eta_v`` (6,) — η_ν. 11. ``eta_prev`` (6,) — η_{k−1}.
            12. ``adr_state`` (2,) — [t_prev, last dt]. 13. ``casc_state`` (2,) — [scaling started,
            active]. 14. ``work`` (6, 6) — scratch.
            15. ``nubar_c`` (4,), 16. ``nubar_s`` (4,), 17. ``nu_c`` (6,), 18. ``nu_s`` (6,),
            19. ``tau`` (6,), 20. ``nu_hat`` (6,), 21. ``vfo_aux`` (8,) — outputs, see `outputs`.

            The tuple refers to this controller's state: a compiled loop that calls ``cascade_step``
            with it advances this controller. One loop at a time per controller.
        """
        return self._args

    # ------------------------------------------------------------------ one sample
    def step(
        self,
        t: float,
        eta_meas: Any,
        p_d: Any,
        dp_d: Any,
        ddp_d: Any,
        *,
        scaler: Scaler | None = None,
    ) -> CascadeStep:
        """One control sample at absolute time `t` (spec §3).

        Parameters
        ----------
        t : float
            Sample time, s (≥ t0 at the first call, then strictly increasing).
        eta_meas : array_like, shape (6,)
            Measured configuration [x, y, z, φ, θ, ψ], m and rad (ψ unwrapped); |θ| < THETA_GUARD,
            else `velscale.errors.SingularityError` (J(η) in the ESO is singular at ±π/2).
        p_d, dp_d, ddp_d : array_like, shape (3,)
            Reference position (m), velocity (m/s) and acceleration (m/s²) at `t` (spec §7).
        scaler : callable, optional
            Replaces the built-in law between the VFO and the ADR: ``scaler(nubar_c, nubar_prev, dt)``
            → ν̄_s (4,) or an object with ``nu_s``/``nubar_s`` (see `Scaler`). Not called while
            dormant; the start-up rules (memory 0 or bumpless) still apply. ``s_v``/``s_a``/masks are
            taken from the returned object when present, else 1.0 / 0. If the scaler raises or
            returns a bad value, the sample is half done: `reset` the controller.

        Returns
        -------
        CascadeStep
        """
        t_last = self._t_done if self._t_done > -math.inf else self._t0
        tf = check_time("t", t, t_last, allow_equal=self._t_done == -math.inf)
        e = eta_vec("eta_meas", eta_meas)
        a = vec("p_d", p_d, 3, "m")
        b = vec("dp_d", dp_d, 3, "m/s")
        c = vec("ddp_d", ddp_d, 3, "m/s^2")
        dt_obs = tf - self._adr_state[0]
        if dt_obs > 0.0 and self.adr_gains.omega_o * dt_obs >= 2.0:
            check_eso_dt(self.adr_gains.omega_o, dt_obs, where="CascadeController.step")
        if scaler is None:
            s_v, s_a, amp, rate = K.cascade_step(tf, e, a, b, c, *self._args)
            dt = dt_obs if dt_obs > 0.0 else self.dt
        else:
            s_v, s_a, amp, rate, dt = self._step_with(tf, e, a, b, c, scaler)
        self._t_done = tf
        return self._record(tf, dt, s_v, s_a, amp, rate)

    def _step_with(
        self, t: float, e: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray, scaler: Scaler
    ) -> tuple[float, float, int, int, float]:
        (_method, bumpless, nu_max, _a_max, vfo_par_, vfo_state, adr_par, B_hat, B_pinv, z, eta_v,
         eta_prev, adr_state, casc_state, work, nubar_c, nubar_s, nu_c, nu_s, tau, nu_hat,
         vfo_aux) = self._args  # fmt: skip
        dt = K.cascade_pre(
            t, e, a, b, c, vfo_par_, vfo_state, adr_par, B_hat, z, eta_v, eta_prev, adr_state,
            casc_state, work, nubar_c, nu_s, tau, nu_hat, nu_c, vfo_aux,
        )  # fmt: skip
        s_v, s_a, amp, rate = 1.0, 1.0, 0, 0
        active = casc_state[1] != 0.0
        if K.scaling_memory(active, bumpless, nu_hat, nu_max, casc_state, nubar_s, self._prev):
            out = scaler(nubar_c.copy(), self._prev.copy(), float(dt))
            val = getattr(out, "nu_s", None)
            if val is None:
                val = getattr(out, "nubar_s", out)
            arr = np.asarray(val, dtype=np.float64)
            if arr.shape == (6,):
                arr = arr[[0, 3, 4, 5]]
            if arr.shape != (4,) or not np.isfinite(arr).all():
                raise ValidationError(
                    f"scaler returned {arr!r}: must be a finite (4,) array [u, p, q, r] (m/s, rad/s)"
                )
            nubar_s[:] = arr
            s_v = float(getattr(out, "s_v", 1.0))
            s_a = float(getattr(out, "s_a", 1.0))
            amp = int(getattr(out, "amp_mask", 0))
            rate = int(getattr(out, "rate_mask", 0))
        K.cascade_post(e, adr_par, B_pinv, z, casc_state, work, nubar_s, nu_s, tau)
        return s_v, s_a, amp, rate, float(dt)

    def _record(
        self, t: float, dt: float, s_v: float, s_a: float, amp: int, rate: int
    ) -> CascadeStep:
        bf = self._bufs
        aux = bf.vfo_aux
        flags = int(aux[7])
        if flags & K.FLAG_THETA_LARGE and not self._warned:
            self._warned = True
            warn_theta_large("CascadeController", self.vfo_gains.theta_max, t)
        return CascadeStep(
            t, float(dt), bool(self._casc_state[1] != 0.0), ro(bf.nubar_c), ro(bf.nubar_s),
            ro(bf.nu_c), ro(bf.nu_s), ro(bf.tau), ro(bf.nu_hat), float(s_v), float(s_a),
            int(amp), int(rate), float(aux[0]), float(aux[1]), flags,
        )  # fmt: skip
