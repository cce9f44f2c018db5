"""Vehicle parameter presets of spec §2: `SIM` (paper §4 study) and `AIRSHIP` (paper §5, case (b)).

Both sets are reconstructed (the paper gives no model numbers); their sources are stated per constant.
The airship's added mass is computed here from Lamb's factors for a prolate spheroid (`lamb_factors`).
"""

from __future__ import annotations

import math

import numpy as np

from velscale._validate import finite_scalar
from velscale.errors import ValidationError
from velscale.vehicle.model import RigidBody

#: Standard gravity used by both presets, m/s².
G_STD = 9.81

#: Air density of the airship preset, kg/m³ (indoor air, ≈20 °C; spec §2 AIR).
RHO_AIR = 1.2


def lamb_factors(a: float, b: float) -> tuple[float, float, float]:
    """Lamb's added-mass factors (k₁, k₂, k') of a prolate spheroid with semi-axes a > b > 0 (spec §2).

    e = √(1 − b²/a²), ℓ = ln((1 + e)/(1 − e)),
    α₀ = 2(1 − e²)(ℓ/2 − e)/e³, β₀ = 1/e² − (1 − e²)ℓ/(2e³),
    k₁ = α₀/(2 − α₀) (axial), k₂ = β₀/(2 − β₀) (transverse),
    k' = e⁴(β₀ − α₀)/[(2 − e²)(2e² − (2 − e²)(β₀ − α₀))] (rotation about a transverse axis).

    Parameters
    ----------
    a, b : float
        Semi-major (axial) and semi-minor axes, m.

    Returns
    -------
    k1, k2, k_prime : float
        Dimensionless factors; m_u = k₁ρV, m_v = m_w = k₂ρV, I_Aq = I_Ar = k'ρV(a² + b²)/5.
    """
    a = finite_scalar("a", a, unit="m", positive=True)
    b = finite_scalar("b", b, unit="m", positive=True)
    if not b < a:
        raise ValidationError(f"b = {b!r} must be < a = {a!r} (prolate spheroid) (m)")
    e = math.sqrt(1.0 - (b / a) ** 2)
    ell = math.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e * e) * (0.5 * ell - e) / e**3
    beta0 = 1.0 / (e * e) - (1.0 - e * e) * ell / (2.0 * e**3)
    k1 = alpha0 / (2.0 - alpha0)
    k2 = beta0 / (2.0 - beta0)
    d = beta0 - alpha0
    kp = e**4 * d / ((2.0 - e * e) * (2.0 * e * e - (2.0 - e * e) * d))
    return k1, k2, kp


SIM = RigidBody(
    m=5.0,
    I_b=np.array((0.4, 2.0, 2.0)),
    M_A=np.array((0.5, 4.0, 4.0, 0.0, 1.0, 1.0)),
    d_l=np.array((2.0, 8.0, 8.0, 0.5, 2.0, 2.0)),
    d_q=np.array((3.0, 10.0, 10.0, 0.5, 3.0, 3.0)),
    B_f=5.0 * G_STD,
    BG=0.05,
    S_act=np.array((1.0, 1.0, 1.0, 1.0, 1.0, 1.0)),
    g=G_STD,
)
"""Generic torpedo-like vehicle of the paper's simulation study (§4), spec §2 set SIM, case (a).

All numbers are reconstructed [spec §2 SIM, proto]: chosen so that the force levels match the paper
(≈10 N with methods I/II, ≈100 N with saturation).

- m = 5 kg; I_b = diag(0.4, 2, 2) kg m²;
- M_A = diag(0.5, 4, 4, 0, 1, 1) (kg for surge/sway/heave, kg m² for roll/pitch/yaw);
- d_l = [2, 8, 8, 0.5, 2, 2] (N s/m, N m s/rad); d_q = [3, 10, 10, 0.5, 3, 3] (N s²/m², N m s²/rad²);
- B_f = W = m g = 49.05 N (neutral buoyancy), g = 9.81 m/s²; BG = 0.05 m;
- S_act = I₆ (fully actuated; sway, heave and roll act only as correction, spec §2).
"""


def airship(*, actuate_roll: bool = False, length: float = 2.2, diameter: float = 0.9) -> RigidBody:
    """The small indoor airship of spec §2 set AIR (paper §5, case (b)) [reconstructed from physics].

    Parameters
    ----------
    actuate_roll : bool
        False (default): S_act = diag(1, 0, 1, 0, 1, 1), no sway force (paper §5) and no roll torque
        (roll is held passively by BG). True: S_act = diag(1, 0, 1, 1, 1, 1).
    length, diameter : float
        Envelope of the prolate spheroid, m (spec: L = 2.2 m, D = 0.9 m).

    Returns
    -------
    RigidBody
        Constants and their sources:

        - V = (π/6) L D² (m³; spheroid volume), ρ = `RHO_AIR` = 1.2 kg/m³;
        - m = ρV (kg; neutrally buoyant, B_f = W = m g; 1.12 kg for the default envelope);
        - M_A = diag(k₁m, k₂m, k₂m, 0, k'ρV(a²+b²)/5, k'ρV(a²+b²)/5) from `lamb_factors` with
          a = L/2, b = D/2 (Lamb; spec §2: k₁ = 0.161, k₂ = 0.756, k' = 0.353 →
          diag(0.180, 0.847, 0.847, 0, 0.112, 0.112));
        - I_b = diag(0.12, 0.45, 0.45) kg m² [spec §2 AIR, reconstructed];
        - BG = 0.15 m [spec §2 AIR, reconstructed];
        - d_l = [0.2, 0.6, 0.6, 0.02, 0.1, 0.1], d_q = [0.05, 0.4, 0.4, 0.02, 0.05, 0.05]
          (SI as in `RigidBody`) [spec §2 AIR, reconstructed];
        - g = 9.81 m/s².
    """
    L = finite_scalar("length", length, unit="m", positive=True)
    D = finite_scalar("diameter", diameter, unit="m", positive=True)
    a, b = L / 2.0, D / 2.0
    V = math.pi / 6.0 * L * D * D
    m = RHO_AIR * V
    k1, k2, kp = lamb_factors(a, b)
    i_a = kp * RHO_AIR * V * (a * a + b * b) / 5.0
    return RigidBody(
        m=m,
        I_b=np.array((0.12, 0.45, 0.45)),
        M_A=np.array((k1 * m, k2 * m, k2 * m, 0.0, i_a, i_a)),
        d_l=np.array((0.2, 0.6, 0.6, 0.02, 0.1, 0.1)),
        d_q=np.array((0.05, 0.4, 0.4, 0.02, 0.05, 0.05)),
        B_f=m * G_STD,
        BG=0.15,
        S_act=np.array((1.0, 0.0, 1.0, 1.0 if actuate_roll else 0.0, 1.0, 1.0)),
        g=G_STD,
    )


AIRSHIP = airship()
"""Small indoor airship, spec §2 set AIR, S_act = diag(1, 0, 1, 0, 1, 1); see `airship` for every constant."""
