"""The 3D VFO (Vector Field Orientation) kinematic tracking controller [reconstructed, spec §4].

The 2D VFO law of src:S1 lifted to 3D for a torpedo-like vehicle with ṗ = u x^B(θ, ψ) (v = w = 0):
the *orienting* variables are (θ, ψ), the *pushing* variable is u, and roll has its own loop to φ_d = 0.

- Convergence field h = k_p e_p + ṗ_d, e_p = p_d − p, with rate ḣ = k_p(ṗ_d − ṗ) + p̈_d, ṗ = R(η)ν̂₁
  (spec §4.1).
- Auxiliary orientation, the direction of σh: ψ_a = Atan2c(σh_y, σh_x), θ_a = atan(−σh_z/ρ),
  ρ = √(h_x² + h_y²) (spec §4.2; eq. 26-27 of the paper, corrected, applied to h), with closed-form
  rates ψ̇_a = (ḣ_y h_x − h_y ḣ_x)/ρ², θ̇_a = −σ(ḣ_z ρ − h_z ρ̇)/(ρ² + h_z²).
- Pushing: u_c = hᵀ x^B(θ, ψ) (spec §4.3); once aligned, ė_p = −k_p e_p.
- Orienting: [p_c, q_c, r_c] = T⁻¹(φ, θ)[k_φ(0 − φ), k_a(θ_a − θ) + θ̇_a, k_a(ψ_a − ψ) + ψ̇_a]
  (spec §4.4, paper eq. 4 inverted as in spec §1).
- Output ν_c = [u_c, 0, 0, p_c, q_c, r_c] (paper eq. 6-7, corrected order) and ν̄_c = [u_c, p_c, q_c, r_c].
- Guards (spec §4.6): ρ < 1e-6 + 1e-3‖h‖ holds ψ_a (ψ̇_a = 0); ‖h‖ < ε_h holds both angles (rates 0);
  θ_a is clamped to ±θ_max with θ̇_a = 0 while clamped; |θ| > θ_max raises a `UserWarning` once per
  reset. ψ is the unwrapped yaw and e_ψ = ψ_a − ψ is not wrapped (both angles are continuous).

The law itself is `velscale.control._kernels.vfo_core`; this block only keeps ψ_a, θ_a and checks input.

Notes
-----
Deviation from spec §4.6: when ρ < ε_ρ (h almost vertical) the kernel holds ψ_a *and* sets θ̇_a = 0
(the spec names only ψ̇_a = 0), because the closed-form θ̇_a needs ρ̇ = (h_x ḣ_x + h_y ḣ_y)/ρ, which
divides by ρ → 0. θ_a itself stays exact (atan2(−σh_z, ρ)). For ‖h‖ ≫ 1e-3 m/s the branch means
|θ_a| > atan(1000) ≈ 1.5698 rad, beyond any useful θ_max, so the clamp's θ̇_a = 0 already applies;
for a tiny ‖h‖ (just above ε_h) it can be reached with |θ_a| < θ_max. Pinned by
``test_vertical_h_branch_zeroes_both_rates_below_the_clamp``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.control import _kernels as K
from velscale.control._common import check_time, eta_vec, ro, vec, warn_theta_large
from velscale.control._records import FLAG_THETA_LARGE, Reference, VFOGuide, VFOState
from velscale.control.gains import VFO_SIM, VFOGains
from velscale.errors import ValidationError
from velscale.scaling._axes import to_reduced


def vfo_state(gains: VFOGains, sigma: int) -> VFOState:
    """The kernel's record of the VFO: the gains, σ and a zero memory (not yet initialised)."""
    return VFOState(
        float(gains.k_p),
        float(gains.k_a),
        float(gains.k_phi),
        float(sigma),
        float(gains.theta_max),
        float(gains.eps_h),
        np.zeros(1),
        np.zeros(1),
        np.zeros(1),
    )


def check_sigma(sigma: Any) -> int:
    """σ ∈ {+1, −1} (forward / backward motion strategy, paper eq. 26, spec §4.2)."""
    if (
        isinstance(sigma, bool | np.bool_)
        or not isinstance(sigma, numbers.Real)
        or sigma not in (1, -1)
    ):
        raise ValidationError(f"sigma = {sigma!r} must be +1 (forward) or -1 (backward)")
    return 1 if sigma == 1 else -1


@dataclass(frozen=True, slots=True, eq=False)
class VFOStep:
    """One VFO sample (a new record; arrays read-only).

    Attributes
    ----------
    t : float
        Sample time, s.
    nu_c : numpy.ndarray, shape (6,)
        Commanded velocity [u_c, 0, 0, p_c, q_c, r_c], m/s and rad/s (paper eq. 6-7).
    nubar_c : numpy.ndarray, shape (4,)
        Reduced command [u_c, p_c, q_c, r_c].
    theta_a, psi_a : float
        Auxiliary pitch and (continuous) yaw, rad (spec §4.2).
    dtheta_a, dpsi_a : float
        Their rates, rad/s (0 while held or clamped).
    h_norm : float
        ‖h‖, m/s.
    flags : int
        Guard bits: 1 ψ_a held (ρ small), 2 both held (‖h‖ small), 4 θ_a clamped, 8 |θ| > θ_max.
    """

    t: float
    nu_c: FloatArray
    nubar_c: FloatArray
    theta_a: float
    psi_a: float
    dtheta_a: float
    dpsi_a: float
    h_norm: float
    flags: int


class VFOController:
    """3D VFO kinematic tracking controller block [reconstructed, spec §4]; see the module docstring.

    Parameters
    ----------
    gains : VFOGains
        k_p, k_a, k_φ, θ_max, ε_h (default `VFO_SIM`).
    sigma : {1, -1}
        Motion strategy: +1 forward (x^B along h, u > 0), −1 backward (spec §4.2).

    Examples
    --------
    >>> import numpy as np
    >>> vfo = VFOController()
    >>> vfo.reset(0.0, np.zeros(6))
    >>> out = vfo.step(0.0, np.zeros(6), np.zeros(6), [1.0, 0, 0], [0, 0, 0], [0, 0, 0])
    >>> float(out.nu_c[0])  # u_c = k_p e_p · x^B
    1.0
    """

    __slots__ = ("_guide", "_nu_c", "_rec", "_t0", "_t_done", "_warned", "gains", "sigma")

    def __init__(self, gains: VFOGains = VFO_SIM, *, sigma: int = 1) -> None:
        if not isinstance(gains, VFOGains):
            raise ValidationError(f"gains must be a VFOGains, got {type(gains).__name__}")
        self.gains = gains
        self.sigma = check_sigma(sigma)
        self._rec = vfo_state(gains, self.sigma)
        self._nu_c = np.zeros(6)
        self._guide = VFOGuide(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0)
        self._t0 = 0.0
        self._t_done = -math.inf
        self._warned = False
        self.reset(0.0)

    def reset(self, t0: float = 0.0, eta0: Any = None) -> None:
        """Start again at time `t0` s; with `eta0` (6,), ψ_a starts on the branch nearest ψ(0).

        Without `eta0` the auxiliary angles are initialised from the first measured η.
        """
        self._t0 = check_time("t0", t0, -math.inf, allow_equal=True)
        self._t_done = -math.inf
        self._warned = False
        r = self._rec
        r.psi_a[0] = r.theta_a[0] = r.initialised[0] = 0.0
        if eta0 is not None:
            e = eta_vec("eta0", eta0)
            r.psi_a[0] = e[5]
            r.theta_a[0] = e[4]
            r.initialised[0] = 1.0

    def step(self, t: float, eta: Any, nu_hat: Any, p_d: Any, dp_d: Any, ddp_d: Any) -> VFOStep:
        """One VFO sample at absolute time `t`.

        Parameters
        ----------
        t : float
            Sample time, s (≥ t0 at the first call, then strictly increasing).
        eta : array_like, shape (6,)
            Measured configuration [x, y, z, φ, θ, ψ], m and rad (ψ unwrapped); |θ| < THETA_GUARD
            (`velscale.errors.SingularityError` otherwise).
        nu_hat : array_like, shape (6,)
            Velocity estimate ν̂ (e.g. ESO, spec §6) used in ḣ, m/s and rad/s.
        p_d, dp_d, ddp_d : array_like, shape (3,)
            Reference position p_d (m), velocity ṗ_d (m/s), acceleration p̈_d (m/s²) at `t`.

        Returns
        -------
        VFOStep
        """
        t = check_time("t", t, max(self._t_done, self._t0), allow_equal=self._t_done < self._t0)
        e = eta_vec("eta", eta)
        n = vec("nu_hat", nu_hat, 6, "m/s, rad/s")
        a = vec("p_d", p_d, 3, "m")
        b = vec("dp_d", dp_d, 3, "m/s")
        c = vec("ddp_d", ddp_d, 3, "m/s^2")
        self._guide = K.vfo_core(e, n, Reference(a, b, c), self._rec, self._nu_c)
        self._t_done = t
        return self._record(t)

    def _record(self, t: float) -> VFOStep:
        g = self._guide
        flags = int(g.flags)
        if flags & FLAG_THETA_LARGE and not self._warned:
            self._warned = True
            warn_theta_large("VFO", self.gains.theta_max, t)
        nu_c = ro(self._nu_c)
        nubar = to_reduced(nu_c)
        nubar.setflags(write=False)
        return VFOStep(
            t,
            nu_c,
            nubar,
            float(g.theta_a),
            float(g.psi_a),
            float(g.dtheta_a),
            float(g.dpsi_a),
            float(g.h_norm),
            flags,
        )
