"""Performance indices of the paper, eq. 29-31 (spec §8).

J_p^{T1,T2} = 1/(T2−T1) ∫ ‖e_p‖ dt,  J_o^{T1,T2} = 1/(T2−T1) ∫ ‖e_o‖ dt,  J_τ^{T1,T2} = 1/(T2−T1) ∫ ‖τ‖² dt,

with e = η_d − η (eq. 28); each angle difference of e_o is wrapped to (−π, π] (spec §7). The integrals
use the trapezoid rule on the control samples (spec §8): the integrand is taken as the piecewise-linear
interpolant of its sampled values, and a window edge that falls between samples (a jittered time grid)
is handled by interpolating the integrand there, so the result is the exact integral of that
interpolant over [T1, T2]. τ mixes N and N·m, as in the paper.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from velscale._validate import finite_array, finite_scalar
from velscale.errors import ValidationError
from velscale.sim.trajectories import wrap_angle

FloatArray = NDArray[np.float64]

__all__ = ["Metrics", "mean_over_window", "performance_indices", "tracking_errors"]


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


def performance_indices(
    t: ArrayLike, eta: ArrayLike, eta_d: ArrayLike, tau: ArrayLike, T1: float, T2: float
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
    """
    e_p, e_o = tracking_errors(eta, eta_d)
    tau_a = finite_array("tau", tau, shape=(6,))
    return Metrics(
        J_p=mean_over_window(t, np.linalg.norm(e_p, axis=1), T1, T2),
        J_o=mean_over_window(t, np.linalg.norm(e_o, axis=1), T1, T2),
        J_tau=mean_over_window(t, np.einsum("ij,ij->i", tau_a, tau_a), T1, T2),
        T1=float(T1),
        T2=float(T2),
    )
