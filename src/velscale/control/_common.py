"""Helpers shared by the control blocks: cheap per-step input checks, time and ESO-step checks."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from velscale._validate import FloatArray, finite_array
from velscale.errors import ValidationError

_F64 = np.dtype(np.float64)

#: Recommended bound on ω_o τ_s for the forward-Euler ESO (spec §6).
ESO_RECOMMENDED = 0.35
#: Stability limit of the forward-Euler ESO with all poles at −ω_o: ω_o τ_s < 2 (spec §6).
ESO_STABILITY = 2.0


def vec(name: str, value: Any, n: int, unit: str) -> FloatArray:
    """A finite float64 vector of length `n`, contiguous; fast path for the per-step checks."""
    if (
        type(value) is np.ndarray
        and value.dtype == _F64
        and value.shape == (n,)
        and np.isfinite(value).all()
    ):
        return value if value.flags.c_contiguous else np.ascontiguousarray(value)
    arr = finite_array(name, value, shape=(n,), unit=unit)
    if arr.shape != (n,):
        raise ValidationError(f"{name} must have shape ({n},), got {arr.shape}")
    return np.ascontiguousarray(arr)


def check_time(name: str, t: Any, t_last: float, *, allow_equal: bool) -> float:
    """`t` as a finite float that increases strictly past `t_last` (or equals it when `allow_equal`)."""
    try:
        tf = float(t)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} = {t!r} is not a number (s)") from exc
    if not math.isfinite(tf):
        raise ValidationError(f"{name} = {tf!r} must be finite (s)")
    if tf < t_last or (tf == t_last and not allow_equal):
        raise ValidationError(
            f"{name} = {tf!r} must be > the previous sample time {t_last!r} (s): time must increase"
        )
    return tf


def check_eso_dt(omega_o: float, dt: float, *, where: str) -> None:
    """Raise when ω_o dt ≥ 2 (forward-Euler ESO unstable), warn when ω_o dt > 0.35 (spec §6)."""
    omega_o, dt = float(omega_o), float(dt)
    x = omega_o * dt
    if x >= ESO_STABILITY:
        raise ValidationError(
            f"{where}: omega_o * dt = {omega_o!r} * {dt!r} = {x:.4g} must be < {ESO_STABILITY} "
            "(the forward-Euler ESO is unstable; recommended <= 0.35, spec §6)"
        )
    if x > ESO_RECOMMENDED * (1.0 + 1e-9):
        warnings.warn(
            f"{where}: omega_o * dt = {x:.4g} exceeds the recommended 0.35 (spec §6); the forward-Euler "
            "ESO is stable below 2 but its discretisation error grows",
            UserWarning,
            stacklevel=3,
        )
