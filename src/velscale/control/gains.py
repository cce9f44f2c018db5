"""Gains of the VFO kinematic controller (spec §4.5) and of the ADR dynamic controller (spec §6).

Frozen, validated records with the spec's defaults: `VFO_SIM`, `ADR_SIM` (paper §4 study, τ_s = 0.01 s)
and `VFO_AIRSHIP`, `ADR_AIRSHIP` (paper §5 experiment, τ_s = 0.006 s). Design rules (spec §4.5, §6):
k_a ≥ k_p (orient faster than push; k_a = 2k_p), ω_c ≥ 3k_a, ω_o ≈ 5ω_c, ω_o τ_s ≤ 0.35.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from velscale._validate import finite_scalar
from velscale.errors import ValidationError


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class VFOGains:
    """Gains of the 3D VFO tracking law [reconstructed, spec §4].

    Parameters
    ----------
    k_p : float
        Position gain in h = k_p e_p + ṗ_d, 1/s (> 0; spec §4.1). Default 1.
    k_a : float
        Orientation gain of the pitch/yaw loops, 1/s (> 0; spec §4.4). Default 2 (= 2k_p).
    k_phi : float
        Roll gain driving φ to 0, 1/s (> 0; spec §4.4). Default 2.
    theta_max : float
        Clamp of the auxiliary pitch θ_a, rad, in (0, π/2) (spec §4.6, ≈1.3). Default 1.3.
    eps_h : float
        ‖h‖ below which both auxiliary angles are held, m/s (> 0; spec §4.6). Default 1e-6.
    """

    k_p: float = 1.0
    k_a: float = 2.0
    k_phi: float = 2.0
    theta_max: float = 1.3
    eps_h: float = 1e-6

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "k_p", finite_scalar("k_p", self.k_p, unit="1/s", positive=True))
        s(self, "k_a", finite_scalar("k_a", self.k_a, unit="1/s", positive=True))
        s(self, "k_phi", finite_scalar("k_phi", self.k_phi, unit="1/s", positive=True))
        tm = finite_scalar("theta_max", self.theta_max, unit="rad", positive=True)
        if not tm < math.pi / 2.0:
            raise ValidationError(f"theta_max = {tm!r} must be in (0, pi/2) (rad)")
        s(self, "theta_max", tm)
        s(self, "eps_h", finite_scalar("eps_h", self.eps_h, unit="m/s", positive=True))

    def replace(self, **changes: float) -> VFOGains:
        """A validated copy with some gains changed."""
        kw = {
            "k_p": self.k_p,
            "k_a": self.k_a,
            "k_phi": self.k_phi,
            "theta_max": self.theta_max,
            "eps_h": self.eps_h,
        }
        bad = set(changes) - set(kw)
        if bad:
            raise ValidationError(f"VFOGains has no field(s) {sorted(bad)}")
        kw.update(changes)
        return VFOGains(**kw)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ADRGains:
    """Bandwidths of the error-based ADR controller and its ESO (spec §6, bandwidth tuning src:S2, S3).

    Parameters
    ----------
    omega_c : float
        Controller bandwidth ω_c, rad/s (> 0): the velocity-error loop is ξ̈ ≈ −ω_c ξ̇. Default 7.
    omega_o : float
        Observer bandwidth ω_o, rad/s (> 0): all ESO poles at −ω_o. Default 35.
    """

    omega_c: float = 7.0
    omega_o: float = 35.0

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "omega_c", finite_scalar("omega_c", self.omega_c, unit="rad/s", positive=True))
        s(self, "omega_o", finite_scalar("omega_o", self.omega_o, unit="rad/s", positive=True))

    def replace(self, **changes: float) -> ADRGains:
        """A validated copy with some gains changed."""
        kw = {"omega_c": self.omega_c, "omega_o": self.omega_o}
        bad = set(changes) - set(kw)
        if bad:
            raise ValidationError(f"ADRGains has no field(s) {sorted(bad)}")
        kw.update(changes)
        return ADRGains(**kw)


#: VFO gains of the simulation study (spec §4.5): k_p = 1, k_a = k_φ = 2 (1/s).
VFO_SIM = VFOGains(k_p=1.0, k_a=2.0, k_phi=2.0)
#: VFO gains of the airship (spec §4.5): k_p = 0.5, k_a = 1 (1/s); k_φ = k_a = 1 [reconstructed:
#: the spec gives no roll gain for the airship, and its roll is not actuated by default].
VFO_AIRSHIP = VFOGains(k_p=0.5, k_a=1.0, k_phi=1.0)
#: ADR gains of the simulation study (spec §6): ω_c = 7, ω_o = 35 (rad/s), for τ_s = 0.01 s.
ADR_SIM = ADRGains(omega_c=7.0, omega_o=35.0)
#: ADR gains of the airship (spec §6): ω_c = 2, ω_o = 10 (rad/s), for τ_s = 0.006 s.
ADR_AIRSHIP = ADRGains(omega_c=2.0, omega_o=10.0)
