"""The cascaded VFO-ADR controller with the velocity-scaling block between the loops (paper Fig. 2).

One sample at time t_k (spec §3; `velscale.control._kernels.cascade_step`):

1. (step 7 of sample k−1, done now that the interval dt = t_k − t_{k−1} is known) advance the ESO and
   the virtual configuration η_ν with the data of sample k−1 (spec §6);
2. ν̂_k = ν_s,k−1 − J⁻¹(η_k)ẑ₂ (spec §6);
3. VFO (spec §4) → ν_c,k, ν̄_c,k = ν_c[[0, 3, 4, 5]];
4. dormant (t_k < T_start): ν_s = 0, τ = 0 and the scaling memory stays 0 (spec §3 start-up);
   otherwise ν̄_s,k = Scale(ν̄_c,k, ν̄_s,k−1, dt) (spec §5, paper eq. 13-22) — the start-up rule is a
   reset of the scaler's memory at the first active sample, to 0 or, with ``bumpless=True``, to
   clip(ν̂ reduced, D_ν) (spec §3) — and τ_k = B̂⁺J⁻¹(η_k)(ω_c ẑ₂ + ẑ₃) (ADR, spec §6).

The scaling stage has one call site, `velscale.control._kernels.scale`, reading the scaler's law and
limits from one record (`ScalerState`, built by `scaler_state`); `method_code` is the one place that
turns a method name into a law's code (`velscale.scaling.get_law(name).code`, or for "I-jerk", whose
memory is (ν̄_s, a_s), its `LawBlock.cascade_code`). To insert a different
scaler (e.g. the DAQP QP for Table 3, or a law added with `velscale.scaling.register_law`), pass
``scaler=`` to `CascadeController.step`: the sample then runs through
`velscale.control.composition.cascade_sample`, the composition of the public blocks, on this
controller's own state.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from velscale._validate import FloatArray, finite_scalar, positive_vector
from velscale.control import _kernels as K
from velscale.control._common import check_eso_dt, check_time, eta_vec, ro, vec, warn_theta_large
from velscale.control._records import (
    FLAG_THETA_LARGE,
    JERK_ROWS,
    CascadeBuffers,
    CascadeState,
    ScalerState,
    plain,
)
from velscale.control.adr import ADRController
from velscale.control.composition import (
    CascadeBlocks,
    CascadeStep,
    FunctionScaler,
    Scaler,
    cascade_sample,
)
from velscale.control.gains import ADR_SIM, VFO_SIM, ADRGains, VFOGains
from velscale.control.vfo import VFOController, check_sigma
from velscale.errors import ValidationError
from velscale.scaling import ScalingLimits, get_law
from velscale.scaling._jerk import CASCADE_CODE as JERK_CODE
from velscale.scaling._jerk_support import block_limits, check_memory
from velscale.vehicle.model import RigidBody

__all__ = [
    "CascadeBuffers",
    "CascadeController",
    "CascadeStep",
    "Scaler",
    "method_code",
    "scaler_state",
]


def method_code(method: Any) -> int:
    """The compiled cascade's code of a law's name or alias (`velscale.scaling.get_law`): a built-in
    law's `Law.code`, or the `LawBlock.cascade_code` of a law with its own memory ("I-jerk").

    Raises
    ------
    velscale.errors.ValidationError
        An unknown name, or a law added with `velscale.scaling.register_law` (it has no code: it runs
        through ``CascadeController.step(scaler=...)``, the Python composition of the blocks).
    """
    law = get_law(method)
    if law.code is None and law.block is not None and law.block.cascade_code is not None:
        return int(law.block.cascade_code)
    if law.code is None:
        raise ValidationError(
            f"method = {law.name!r} is a user-registered law, which the compiled cascade cannot run: "
            "pass it as CascadeController.step(..., scaler=...) or simulate the scenario through "
            "velscale.sim.simulate_stepwise(sc, blocks=True) (the Python composition of the blocks)"
        )
    return int(law.code)


def check_cascade_axes(limits: ScalingLimits, where: str = "limits") -> None:
    """The cascade scales the reduced axes [u, p, q, r] (paper eq. 6-8): `limits` must have those 4
    axes (``axes`` None or exactly ("u", "p", "q", "r")); norm groups on them are allowed."""
    if limits.axes != ("u", "p", "q", "r"):
        raise ValidationError(
            f"{where}.axes = {list(limits.axes)!r}: the cascade scales the reduced axes "
            "['u', 'p', 'q', 'r'] (axes None or exactly those; norm groups on them are allowed)"
        )


def scaler_state(code: int, limits: ScalingLimits, bumpless: bool) -> ScalerState:
    """The compiled cascade's scaling record: the law's code (`method_code`), copies of the packed
    limits (`ScalingLimits.packed`, and the law's own packed limits for "I-jerk";
    `CascadeController.set_limits` writes into them) and a zero memory (spec §5).

    Raises
    ------
    velscale.errors.ValidationError
        "I-jerk" with limits it cannot use (no ``j_max``, or issue 8's fields; `jerk_limits`).
    """
    check_cascade_axes(limits)
    packed = np.ascontiguousarray(np.vstack([limits.packed, jerk_limits(code, limits)]))
    return ScalerState(int(code), bool(bumpless), packed, np.zeros(8), np.zeros(1))


def jerk_limits(code: int, limits: ScalingLimits) -> FloatArray:
    """The last `JERK_ROWS` rows of ``ScalerState.limits``: for "I-jerk" its packed limits
    (`velscale.scaling._jerk_support.block_limits`, which checks them), zeros for the other laws
    (which do not read them)."""
    if code == JERK_CODE:
        return block_limits(limits)
    return np.zeros((JERK_ROWS, 4))  # not read


def _limits_of(box: dict[str, Any], limits: ScalingLimits | None) -> ScalingLimits:
    """The controller's `ScalingLimits`: `limits`, or the paper's box from the keywords ``nu_max``,
    ``a_max`` (default 1 each)."""
    unknown = sorted(set(box) - {"nu_max", "a_max"})
    if unknown:
        raise ValidationError(
            f"CascadeController got an unexpected keyword {unknown[0]!r} "
            "(limits are limits=ScalingLimits(...) or nu_max=, a_max=)"
        )
    if limits is not None:
        if box:
            raise ValidationError("give either limits or nu_max/a_max, not both")
        if not isinstance(limits, ScalingLimits):
            raise ValidationError(f"limits must be a ScalingLimits, got {type(limits).__name__}")
        return limits
    nu_m = positive_vector(
        "nu_max", box.get("nu_max", 1.0), size=4, unit=("m/s", "rad/s", "rad/s", "rad/s")
    )
    a_m = positive_vector(
        "a_max", box.get("a_max", 1.0), size=4, unit=("m/s^2", "rad/s^2", "rad/s^2", "rad/s^2")
    )
    return ScalingLimits(nu_m, a_m)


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
    limits : velscale.scaling.ScalingLimits, optional
        The limits of the scaling block, with issue 8's nu_min, a_decel, deadband (change them in
        flight with `set_limits`). Or give the paper's box by keyword:
    nu_max, a_max : float or array_like, shape (4,), keyword only
        Limits ν_im (m/s, rad/s ×3) and a_im (m/s², rad/s² ×3) of the reduced axes [u, p, q, r]
        (paper eq. 9-10); default 1 (paper §4). Not together with `limits`.
    method : {"I", "II", "saturation", "none", "I-jerk"}
        Scaling law (spec §5): a built-in law of `velscale.scaling.get_law`, or "I-jerk" (issue 11;
        needs ``limits`` with ``j_max``; memory (ν̄_s, a_s), a_s = 0 at T_start, see
        `velscale.control._kernels.start_scaler`). A user-registered law runs through
        ``step(..., scaler=...)``.
    dt : float
        Nominal sampling period τ_s, s (the interval of the very first sample). ESO check:
        ω_o τ_s < 2 required, > 0.35 a warning; measured intervals are checked against 2 only. The
        closed loop itself diverges well before 2: beyond ω_o τ_s ≈ 0.9 on the paper run
        (`velscale.control._common.ESO_CLOSED_LOOP`, measured).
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
    The built-in law runs compiled; any other scaler goes between the same blocks (through
    `velscale.control.cascade_sample`), e.g. method II through the DAQP QP (Table 3)::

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
    ``velscale.control._kernels.cascade_step(t, eta_m, Reference(p_d, dp_d, ddp_d),
    ctrl.kernel_record())``; it mutates the same state, so Python and compiled calls (with or
    without ``scaler=``) can be mixed.
    """

    __slots__ = (
        "B_hat",
        "B_pinv",
        "T_start",
        "_adr",
        "_bufs",
        "_limits",
        "_plain",
        "_scaler",
        "_state",
        "_t0",
        "_t_done",
        "_vfo",
        "_warned",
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
        limits: ScalingLimits | None = None,
        method: str = "I",
        dt: float = 0.01,
        T_start: float = 5.0,
        sigma: int = 1,
        bumpless: bool = False,
        mass_scale: float = 1.0,
        **box: Any,
    ) -> None:
        if not isinstance(vfo_gains, VFOGains):
            raise ValidationError(f"vfo_gains must be a VFOGains, got {type(vfo_gains).__name__}")
        if not isinstance(adr_gains, ADRGains):
            raise ValidationError(f"adr_gains must be an ADRGains, got {type(adr_gains).__name__}")
        self.vfo_gains = vfo_gains
        self.adr_gains = adr_gains
        code = method_code(method)  # a built-in law (the compiled cascade dispatches on its code)
        self.method = get_law(method).name  #: the canonical name of the scaling law
        self.dt = finite_scalar("dt", dt, unit="s", positive=True)
        self.T_start = finite_scalar("T_start", T_start, unit="s")
        self.sigma = check_sigma(sigma)
        if not isinstance(bumpless, bool | np.bool_):
            raise ValidationError(f"bumpless = {bumpless!r} must be a bool")
        self.bumpless = bool(bumpless)
        self.mass_scale = finite_scalar("mass_scale", mass_scale, positive=True)
        check_eso_dt(adr_gains.omega_o, self.dt, where="CascadeController")
        self._limits = _limits_of(box, limits)
        # the blocks of Fig. 2; the compiled record below shares their arrays
        self._vfo = VFOController(vfo_gains, sigma=self.sigma)
        self._vfo._warned = True  # this controller warns about |θ| > θ_max itself, once
        with warnings.catch_warnings():  # the ESO step size was checked (and warned about) above
            warnings.simplefilter("ignore")
            self._adr = ADRController(
                vehicle_nominal,
                adr_gains,
                dt=self.dt,
                T_start=self.T_start,
                mass_scale=self.mass_scale,
            )
        self.B_hat, self.B_pinv = self._adr.B_hat, self._adr.B_pinv
        self._scaler = scaler_state(code, self._limits, self.bumpless)
        v, d = self._vfo, self._adr
        self._bufs = CascadeBuffers(np.zeros(4), np.zeros(4), v._nu_c, d._nu_s, d._tau, d._nu_hat)
        self._state = CascadeState(
            self.T_start, self.dt, v._rec, d._obs, self._scaler, d._law, self._bufs, d._work
        )
        self._plain = plain(self._state)
        self._t0 = 0.0
        self._t_done = -math.inf
        self._warned = False
        self.reset(0.0, np.zeros(6))

    # ------------------------------------------------------------------ state
    @property
    def limits(self) -> ScalingLimits:
        """The scaling block's limits (`set_limits` changes them)."""
        return self._limits

    @property
    def nu_max(self) -> FloatArray:
        """ν_im, shape (4,) (copy)."""
        return self._limits.nu_max.copy()

    @property
    def a_max(self) -> FloatArray:
        """a_im, shape (4,) (copy)."""
        return self._limits.a_max.copy()

    def set_limits(self, limits: ScalingLimits) -> None:
        """Change the scaling block's limits in flight (issue 8 item 6); the memory is kept.

        Used from the next sample on, by the compiled step and by ``step(scaler=...)``'s start-up
        box alike. From a previous output outside the new box the law ramps toward it at the rate
        limits, as `velscale.scaling.VelocityScaler.set_limits` does (the same kernels,
        `velscale.scaling._kernels._into_box`). For "I-jerk" the limits need ``j_max`` and the
        memory (ν̄_s, a_s) must satisfy them (`velscale.scaling.jerk.check_memory`), as in
        `VelocityScaler.set_limits`; otherwise nothing changes and the error says why.
        """
        if not isinstance(limits, ScalingLimits):
            raise ValidationError(f"limits must be a ScalingLimits, got {type(limits).__name__}")
        check_cascade_axes(limits)
        sc = self._scaler
        jerk = jerk_limits(sc.code, limits)
        if sc.code == JERK_CODE:  # as `VelocityScaler.set_limits`: the memory must suit them
            check_memory(limits, sc.memory[:4], sc.memory[4:], ("nubar_s", "rate_s"))
        self._limits = limits
        n = limits.packed.shape[0]
        sc.limits[:n] = limits.packed  # the compiled record keeps its (writable) array
        sc.limits[n:] = jerk

    @property
    def outputs(self) -> CascadeBuffers:
        """The live output arrays (the same objects as in `kernel_record`), for logging from a loop."""
        return self._bufs

    def reset(self, t0: float, eta0: Any) -> None:
        """Start again at time `t0` s from the configuration `eta0` (6,) (spec §3, §9).

        ẑ = 0, η_ν = eta0 (so ξ(0) = 0), ν_s = τ = 0, scaling memory 0, ψ_a on the branch of ψ(0).
        """
        self._t0 = check_time("t0", t0, -math.inf, allow_equal=True)
        e = eta_vec("eta0", eta0)
        self._vfo.reset(self._t0, e)
        self._adr.reset(self._t0, e)
        self._scaler.memory[:] = 0.0
        self._scaler.started[0] = 0.0
        self._state.work[:] = 0.0
        for buf in self._bufs:
            buf[:] = 0.0
        self._t_done = -math.inf
        self._warned = False

    def kernel_record(self) -> CascadeState:
        """The `CascadeState` that `velscale.control._kernels.cascade_step` advances (live state).

        Its fields are the records of the blocks (`VFOState`, `ObserverState`, `ScalerState`,
        `ADRLaw`; see `velscale.control._records`), the output buffers (the same objects as
        `outputs`) and scratch. A compiled loop that calls ``cascade_step`` with it advances this
        controller. One loop at a time per controller.
        """
        return self._state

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
        dt_obs = tf - self._adr._obs.t_prev[0]
        if dt_obs > 0.0 and self.adr_gains.omega_o * dt_obs >= 2.0:
            check_eso_dt(self.adr_gains.omega_o, dt_obs, where="CascadeController.step")
        if scaler is None:
            dt, active, s_v, s_a, amp, rate, theta_a, psi_a, flags = K.cascade_step_plain(
                tf, e, a, b, c, self._plain
            )
            self._t_done = tf
            if flags & FLAG_THETA_LARGE:
                self._warn(tf, flags)
            bf = self._bufs
            return CascadeStep(
                tf,
                dt,
                active,
                ro(bf.nubar_c),
                ro(bf.nubar_s),
                ro(bf.nu_c),
                ro(bf.nu_s),
                ro(bf.tau),
                ro(bf.nu_hat),
                s_v,
                s_a,
                amp,
                rate,
                theta_a,
                psi_a,
                flags,
            )
        sc = self._scaler
        blocks = CascadeBlocks(
            self._vfo,
            FunctionScaler(scaler, sc.memory[:4], self._adr.t_prev),
            self._adr,
            self._limits.nu_max,
            self.bumpless,
            sc.started,
            self._limits.nu_min,
        )
        out = cascade_sample(tf, e, a, b, c, blocks)
        self._bufs.nubar_c[:] = out.nubar_c
        self._bufs.nubar_s[:] = out.nubar_s
        self._t_done = tf
        self._warn(tf, out.vfo_flags)
        return out

    def _warn(self, t: float, flags: int) -> None:
        if flags & FLAG_THETA_LARGE and not self._warned:
            self._warned = True
            warn_theta_large("CascadeController", self.vfo_gains.theta_max, t)
