"""Performance indices of the paper, eq. 29-31 (spec §8).

J_p^{T1,T2} = 1/(T2−T1) ∫ ‖e_p‖ dt,  J_o^{T1,T2} = 1/(T2−T1) ∫ ‖e_o‖ dt,  J_τ^{T1,T2} = 1/(T2−T1) ∫ ‖τ‖² dt,

with e = η_d − η (eq. 28); each angle difference of e_o is wrapped to (−π, π] (spec §7). The integrals
use the trapezoid rule on the control samples (spec §8): the integrand is taken as the piecewise-linear
interpolant of its sampled values, and a window edge that falls between samples (a jittered time grid)
is handled by interpolating the integrand there, so the result is the exact integral of that
interpolant over [T1, T2]. τ mixes N and N·m, as in the paper.

The orientation error has two readings (`ORIENTATION_READINGS`). ``"tangent"`` (the default, spec §7)
measures e_o against the tangent angles of eq. 25-27, η_od = [0, θ_d, ψ_d] from ṗ_d. ``"aim"`` — an
inferred reading, not stated by the paper (spec §10; issue 10) — measures it against the VFO's aim
direction, the direction of the convergence field h = k_p e_p + ṗ_d (spec §4.1-4.2): η_od =
[0, θ_a, ψ_a], recomputed from the logged measured configuration and reference by `aim_angles`. With
the aim reading the paper's J_o(Sat)/J_o(I) ≈ 0.47 of Table 1 can appear; with the tangent one it
stays near 0.7-1 over plausible setups (spec §10).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from velscale._validate import finite_array, finite_scalar
from velscale.errors import ValidationError
from velscale.sim.trajectories import wrap_angle

FloatArray = NDArray[np.float64]

__all__ = [
    "ORIENTATION_READINGS",
    "Metrics",
    "aim_angles",
    "mean_over_window",
    "orientation_reading",
    "performance_indices",
    "tracking_errors",
]

#: The readings of e_o: against the tangent angles of eq. 25-27 (default) or the VFO's aim (h).
ORIENTATION_READINGS = ("tangent", "aim")


@dataclass(frozen=True, slots=True)
class Metrics:
    """J_p (m), J_o (rad) and J_τ ((N or N·m)²) over the window [T1, T2] (eq. 29-31)."""

    J_p: float
    J_o: float
    J_tau: float
    T1: float
    T2: float

    def as_dict(self) -> dict[str, float]:
        """The fields as a plain dict of floats."""
        return {k: float(v) for k, v in asdict(self).items()}


def mean_over_window(t: ArrayLike, f: ArrayLike, T1: float, T2: float) -> float:
    """(1/(T2−T1)) ∫_{T1}^{T2} f dt for samples f(t_k), trapezoid rule on the piecewise-linear interpolant.

    Parameters
    ----------
    t : array_like, shape (N,)
        Strictly increasing sample times, s.
    f : array_like, shape (N,)
        Integrand at the samples.
    T1, T2 : float
        Window, s, with t[0] ≤ T1 < T2 ≤ t[-1].
    """
    tt = finite_array("t", t, unit="s")
    ff = finite_array("f", f)
    if tt.ndim != 1 or ff.shape != tt.shape:
        raise ValidationError(
            f"t and f must be 1-D of the same length, got {tt.shape} and {ff.shape}"
        )
    T1 = finite_scalar("T1", T1, unit="s")
    T2 = finite_scalar("T2", T2, unit="s")
    if not T2 > T1:
        raise ValidationError(f"T2 = {T2!r} must be > T1 = {T1!r} (s)")
    eps = 1e-9 * max(1.0, abs(T2))
    if tt.size < 2 or tt[0] - eps > T1 or tt[-1] + eps < T2:
        lo, hi = (tt[0], tt[-1]) if tt.size else (float("nan"), float("nan"))
        raise ValidationError(f"window [{T1}, {T2}] s is not inside the samples [{lo}, {hi}] s")
    T1c, T2c = max(T1, float(tt[0])), min(T2, float(tt[-1]))
    inside = (tt > T1c) & (tt < T2c)
    tw = np.concatenate([[T1c], tt[inside], [T2c]])
    fw = np.concatenate([[np.interp(T1c, tt, ff)], ff[inside], [np.interp(T2c, tt, ff)]])
    return float(np.trapezoid(fw, tw) / (T2 - T1))


def tracking_errors(eta: ArrayLike, eta_d: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Position and orientation errors of eq. 28, e_p = η_pd − η_p (m), e_o = wrap(η_od − η_o) (rad)."""
    e = finite_array("eta_d", eta_d, shape=(6,)) - finite_array("eta", eta, shape=(6,))
    return e[..., :3], wrap_angle(e[..., 3:])


def orientation_reading(orientation: str) -> str:
    """`orientation` checked against `ORIENTATION_READINGS` (a `ValidationError` names it otherwise)."""
    if orientation not in ORIENTATION_READINGS:
        raise ValidationError(
            f"orientation = {orientation!r} is not a reading of e_o; use one of "
            f"{', '.join(repr(r) for r in ORIENTATION_READINGS)}"
        )
    return orientation


def aim_angles(
    eta_meas: ArrayLike,
    p_d: ArrayLike,
    dp_d: ArrayLike,
    *,
    k_p: float,
    sigma: int = 1,
    theta_max: float = 1.3,
    eps_h: float = 1e-6,
) -> FloatArray:
    """The VFO's aim orientation [0, θ_a, ψ_a] (N, 3) recomputed from logs (spec §4.1-4.2, §4.6).

    h = k_p (p_d − p) + ṗ_d with p the measured position (what the VFO saw), ρ = ‖h_xy‖,
    ψ_a = Atan2c(σh_y, σh_x; ψ_a,prev), θ_a = atan(−σh_z/ρ) clamped to ±θ_max. Guards as in the
    kernel (`velscale.control._kernels.vfo_core`): ‖h‖ < ε_h holds both angles, ρ < 1e-6 + 1e-3‖h‖
    holds ψ_a (θ_a = atan2(−σh_z, ρ)); the first sample holds from ψ(0), θ(0). φ's aim is 0 (the
    roll loop of spec §4.4). An inferred reading of e_o (module docstring), not the paper's stated one.

    Parameters
    ----------
    eta_meas : array_like, shape (N, 6)
        Measured configuration at the control samples, m and rad.
    p_d, dp_d : array_like, shape (N, 3)
        Reference position (m) and velocity (m/s) at the same samples.
    k_p : float
        VFO position gain, 1/s.
    sigma : {1, -1}
        Motion strategy σ.
    theta_max, eps_h : float
        The VFO guards θ_max (rad) and ε_h (m/s), spec §4.6.

    Returns
    -------
    numpy.ndarray, shape (N, 3)
        [0, θ_a, ψ_a] per sample, rad (ψ_a continuous, on the branch nearest ψ(0) at the start).
    """
    em = finite_array("eta_meas", eta_meas, shape=(6,))
    pd = finite_array("p_d", p_d, shape=(3,))
    dpd = finite_array("dp_d", dp_d, shape=(3,))
    if em.ndim != 2 or pd.shape[0] != em.shape[0] or dpd.shape[0] != em.shape[0]:
        raise ValidationError(
            f"eta_meas, p_d, dp_d must be time-major with the same N, got {em.shape}, "
            f"{pd.shape}, {dpd.shape}"
        )
    s = float(sigma)
    h = finite_scalar("k_p", k_p, unit="1/s") * (pd - em[:, :3]) + dpd
    rho = np.hypot(h[:, 0], h[:, 1])
    hn = np.sqrt(rho * rho + h[:, 2] * h[:, 2])
    both = hn < eps_h
    psi_held = ~both & (rho < 1e-6 + 1e-3 * hn)
    free = ~both & ~psi_held
    n = em.shape[0]
    theta = np.full(n, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        theta[free] = np.arctan(-s * h[free, 2] / rho[free])
    theta[psi_held] = np.arctan2(-s * h[psi_held, 2], rho[psi_held])
    theta = np.clip(theta, -theta_max, theta_max)  # NaN (held) stays NaN
    raw_psi = np.full(n, np.nan)
    raw_psi[free] = np.arctan2(s * h[free, 1], s * h[free, 0])
    out = np.zeros((n, 3))
    out[:, 1] = _hold(theta, float(em[0, 4]))
    # Atan2c: each value on the branch nearest the previous one (src:S1), from ψ(0)
    psi = _hold(raw_psi, float(em[0, 5]))
    steps = wrap_angle(np.diff(np.concatenate([[float(em[0, 5])], psi])))
    out[:, 2] = float(em[0, 5]) + np.cumsum(steps)
    return out


def _hold(x: FloatArray, first: float) -> FloatArray:
    """`x` with each NaN replaced by the previous value (`first` before any)."""
    y = np.concatenate([[first], x])
    idx = np.where(np.isnan(y), 0, np.arange(y.size))
    return np.asarray(y[np.maximum.accumulate(idx)][1:])


def performance_indices(
    t: ArrayLike,
    eta: ArrayLike,
    eta_d: ArrayLike,
    tau: ArrayLike,
    T1: float,
    T2: float,
    *,
    eta_od: ArrayLike | None = None,
) -> Metrics:
    """J_p, J_o, J_τ of eq. 29-31 over [T1, T2] from time-major logs.

    Parameters
    ----------
    t : array_like, shape (N,)
        Control sample times, s.
    eta, eta_d : array_like, shape (N, 6)
        Actual and desired configuration [x, y, z, φ, θ, ψ], m and rad.
    tau : array_like, shape (N, 6)
        Commanded generalised forces, N and N·m.
    T1, T2 : float
        Window, s.
    eta_od : array_like, shape (N, 3), optional
        The desired orientation that e_o is measured against, rad (e.g. `aim_angles`); default: the
        tangent angles in ``eta_d[:, 3:]`` (eq. 25-28, spec §7). Angle differences are wrapped.
    """
    e_p, e_o = tracking_errors(eta, eta_d)
    if eta_od is not None:
        od = finite_array("eta_od", eta_od, shape=(3,))
        if od.shape != e_o.shape:
            raise ValidationError(f"eta_od must have the shape {e_o.shape}, got {od.shape}")
        e_o = wrap_angle(od - np.asarray(eta, dtype=np.float64)[..., 3:])
    tau_a = finite_array("tau", tau, shape=(6,))
    return Metrics(
        J_p=mean_over_window(t, np.linalg.norm(e_p, axis=1), T1, T2),
        J_o=mean_over_window(t, np.linalg.norm(e_o, axis=1), T1, T2),
        J_tau=mean_over_window(t, np.einsum("ij,ij->i", tau_a, tau_a), T1, T2),
        T1=float(T1),
        T2=float(T2),
    )
