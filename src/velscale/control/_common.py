"""Helpers shared by the control blocks: cheap per-step input checks, time and ESO-step checks, the
read-only copies of the result records and the |θ| > θ_max warning."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from velscale._validate import FloatArray, finite_array, finite_scalar, positive_int
from velscale.errors import ValidationError
from velscale.vehicle.kinematics import _check_theta

__all__ = [
    "ESO_CLOSED_LOOP",
    "ESO_RECOMMENDED",
    "ESO_STABILITY",
    "check_eso_dt",
    "check_time",
    "eta_vec",
    "positive_int",
    "ro",
    "time_value",
    "vec",
    "warn_theta_large",
]

_F64 = np.dtype(np.float64)

#: Recommended bound on ω_o τ_s for the forward-Euler ESO (spec §6).
ESO_RECOMMENDED = 0.35
#: Stability limit of the forward-Euler ESO alone, all poles at −ω_o: ω_o τ_s < 2 (spec §6).
ESO_STABILITY = 2.0
#: Measured limit of the closed loop (ESO updated one sample late, spec §3 step 7, inside the ADR
#: loop): the paper run (ω_o = 35, ω_c = 7) is stable up to ω_o τ_s ≈ 0.9 and diverges from ≈ 0.95
#: (τ_s = 0.03 s, ω_o τ_s = 1.05, diverges at t ≈ 6.6 s); over ω_o = 20-60 and ω_c = 3.5-7 the limit
#: is 0.85-1.0 (``tests/integration/test_eso_step_limit.py``).
ESO_CLOSED_LOOP = 0.9


def vec(name: str, value: Any, n: int, unit: str) -> FloatArray:
    """A finite float64 vector of shape exactly (n,), contiguous; fast path for the per-step checks.

    (The fast path tests finiteness on a list of floats, cheaper than ``np.isfinite(value).all()``
    for a handful of entries; measured in `benchmarks/bench_fast_paths.py`.)
    """
    if (
        type(value) is np.ndarray
        and value.dtype == _F64
        and value.shape == (n,)
        and all(map(math.isfinite, value.tolist()))
    ):
        return value if value.flags.c_contiguous else np.ascontiguousarray(value)
    try:
        shape = np.shape(value)
    except (TypeError, ValueError):  # ragged nesting: finite_array reports it
        shape = None
    if shape is not None and shape != (n,):
        raise ValidationError(f"{name} must have shape ({n},), got {shape}")
    arr = finite_array(name, value, unit=unit)
    if arr.shape != (n,):
        raise ValidationError(f"{name} must have shape ({n},), got {arr.shape}")
    return np.ascontiguousarray(arr)


def eta_vec(name: str, value: Any) -> FloatArray:
    """A configuration η (6,) as `vec`, with |θ| = |η[4]| < THETA_GUARD (else `SingularityError`).

    The ESO, η_ν and τ use J(η) and J⁻¹(η), whose 1/cθ entries blow up near θ = ±π/2 (paper
    Remark 1), so a measured θ at the guard is refused instead of producing a huge ẑ.
    """
    e = vec(name, value, 6, "m, rad")
    _check_theta(float(e[4]), name)
    return e


def time_value(name: str, t: Any) -> float:
    """`t` as a finite float (s); a `ValidationError` for anything else (None, strings, nan)."""
    if isinstance(t, bool | np.bool_):
        raise ValidationError(f"{name} = {t!r} is not a number (s)")
    return finite_scalar(name, t, unit="s")


def check_time(name: str, t: Any, t_last: float, *, allow_equal: bool) -> float:
    """`t` as a finite float that increases strictly past `t_last` (or equals it when `allow_equal`)."""
    tf = time_value(name, t)
    if tf < t_last or (tf == t_last and not allow_equal):
        raise ValidationError(
            f"{name} = {tf!r} must be > the previous sample time {t_last!r} (s): time must increase"
        )
    return tf


def ro(a: FloatArray) -> FloatArray:
    """A read-only copy of `a` (the arrays of the result records)."""
    b = a.copy()
    b.setflags(write=False)
    return b


def warn_theta_large(who: str, theta_max: float, t: float, *, stacklevel: int = 4) -> None:
    """The once-per-reset `UserWarning` for |θ| > θ_max (spec §4.6); the caller keeps the flag."""
    warnings.warn(
        f"{who}: |theta| exceeds theta_max = {theta_max} rad at t = {t} s (spec §4.6; the Euler "
        "kinematics is singular at +-pi/2)",
        UserWarning,
        stacklevel=stacklevel,
    )


def check_eso_dt(omega_o: float, dt: float, *, where: str) -> None:
    """Raise when ω_o dt ≥ 2 (forward-Euler ESO unstable), warn when ω_o dt > 0.35 (spec §6).

    The blocks call it with the nominal period at construction (error and warning) and, per sample,
    with the measured interval only when ω_o dt ≥ 2 (the error): a jittered interval that exceeds the
    recommended 0.35 now and then is not warned about.
    """
    omega_o, dt = float(omega_o), float(dt)
    x = omega_o * dt
    if x >= ESO_STABILITY:
        raise ValidationError(
            f"{where}: omega_o * dt = {omega_o!r} * {dt!r} = {x:.4g} must be < {ESO_STABILITY} "
            "(the forward-Euler ESO is unstable; recommended <= 0.35, spec §6)"
        )
    if x > ESO_RECOMMENDED * (1.0 + 1e-9):
        beyond = (
            "this step is at or beyond that limit"
            if x >= ESO_CLOSED_LOOP
            else "its discretisation error grows on the way"
        )
        warnings.warn(
            f"{where}: omega_o * dt = {x:.4g} exceeds the recommended 0.35 (spec §6); the "
            "forward-Euler ESO alone is stable below 2, but the closed loop is not: the paper run "
            f"diverges from omega_o * dt ~ 0.95 (measured limit ~ {ESO_CLOSED_LOOP}, 0.85-1.0 for "
            f"omega_o = 20-60 rad/s, omega_c = 3.5-7 rad/s); {beyond}",
            UserWarning,
            stacklevel=3,
        )
