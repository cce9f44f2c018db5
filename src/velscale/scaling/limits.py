"""The limits of the scaling block: amplitude ν_im (eq. 9) and rate a_im (eq. 10) per reduced axis.

Also the wording of the one rule every sampling interval must satisfy (`dt_message`; the compiled rule
is `velscale.scaling._kernels.dt_ok`) and `real_array`, which rejects bools, complex numbers and
strings before a float conversion would accept them silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.scaling._kernels import TINY, KernelLimits

__all__ = ["AXES", "RATE_UNITS", "TINY", "VELOCITY_UNITS", "ScalingLimits", "dt_message"]

#: Names of the reduced axes ν̄ = [u, p, q, r] (paper eq. 6-8), in kernel order.
AXES = ("u", "p", "q", "r")
#: Units of ν̄ and of its rate, per reduced axis.
VELOCITY_UNITS = ("m/s", "rad/s", "rad/s", "rad/s")
RATE_UNITS = ("m/s^2", "rad/s^2", "rad/s^2", "rad/s^2")


@dataclass(frozen=True, slots=True, eq=False, init=False)
class ScalingLimits:
    """Amplitude and rate limits of the reduced commanded velocity ν̄ = [u, p, q, r].

    Parameters
    ----------
    nu_max : float or array_like, shape (4,)
        Amplitude limits ν_im > 0 of eq. (9), [m/s, rad/s, rad/s, rad/s]. A scalar applies to all four.
    a_max : float or array_like, shape (4,)
        Rate limits a_im > 0 of eq. (10) (read "a_im > 0", spec misprint list),
        [m/s², rad/s², rad/s², rad/s²]. A scalar applies to all four.

    Attributes
    ----------
    nu_max, a_max : numpy.ndarray, shape (4,)
        Read-only float64 copies.
    kernel : KernelLimits
        The record compiled callers pass to the row kernels (`velscale.scaling._kernels.apply_law`).
    packed : numpy.ndarray, shape (len(KernelLimits._fields), 4)
        The fields of `kernel` as rows of one read-only array (`kernel` holds views of it): the
        cheapest form to pass from Python into a compiled call.

    Raises
    ------
    velscale.errors.ValidationError
        When an entry is not a real number, or not finite and ≥ the smallest normal float, e.g.
        ``a_max[2] = -0.4 must be finite and > 0 (rad/s^2)``.

    Examples
    --------
    >>> lim = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=2.0)
    >>> lim.rate_bound(0.01)  # eq. (13): ν̃_i = a_im τ_s
    array([0.02, 0.02, 0.02, 0.02])
    """

    nu_max: FloatArray
    a_max: FloatArray
    kernel: KernelLimits = field(repr=False)
    packed: FloatArray = field(repr=False)

    def __init__(self, nu_max: ArrayLike, a_max: ArrayLike) -> None:
        nu = _limit_vector("nu_max", nu_max, VELOCITY_UNITS)
        a = _limit_vector("a_max", a_max, RATE_UNITS)
        packed = np.ascontiguousarray(np.stack([nu, a, 1.0 / nu, 1.0 / a]))  # KernelLimits order
        packed.setflags(write=False)
        kernel = KernelLimits(packed[0], packed[1], packed[2], packed[3], min(1.0, float(a.min())))
        object.__setattr__(self, "nu_max", kernel.nu_max)
        object.__setattr__(self, "a_max", kernel.a_max)
        object.__setattr__(self, "kernel", kernel)
        object.__setattr__(self, "packed", packed)

    def rate_bound(self, dt: Any) -> FloatArray:
        """ν̃ = a_m dt, the largest admissible change over one interval (eq. 13).

        Parameters
        ----------
        dt : float or array_like, shape (...)
            Sampling interval τ_s, s; it must satisfy the rule of `dt_message`.

        Returns
        -------
        numpy.ndarray, shape (..., 4)
            [m/s, rad/s, rad/s, rad/s].
        """
        d = check_dt(dt, self.a_max)
        return d[..., None] * self.a_max

    def contains(self, nubar: Any) -> bool:
        """True when every row of `nubar` (..., 4) lies in the amplitude box D_ν (eq. 9)."""
        x = np.asarray(nubar, dtype=np.float64)
        return bool(np.all(np.abs(x) <= self.nu_max))

    def __repr__(self) -> str:
        return f"ScalingLimits(nu_max={self.nu_max.tolist()}, a_max={self.a_max.tolist()})"


def _limit_vector(name: str, value: Any, units: tuple[str, ...]) -> FloatArray:
    """A real scalar (broadcast) or 4 entries, each finite and ≥ `TINY` (a subnormal limit would make
    1/limit overflow in the kernels); a read-only float64 array."""
    if isinstance(value, list | tuple):
        for i, v in enumerate(value):
            if not isinstance(v, str):
                real_array(f"{name}[{i}]", v, units[min(i, len(units) - 1)])
    arr = real_array(name, value, ", ".join(dict.fromkeys(units)))
    if arr.ndim == 0:
        arr = np.full(4, float(arr))
    if arr.shape != (4,):
        raise ValidationError(f"{name} must be a scalar or have length 4, got shape {arr.shape}")
    for i, v in enumerate(arr.tolist()):
        if not (math.isfinite(v) and v > 0.0):
            raise ValidationError(f"{name}[{i}] = {v!r} must be finite and > 0 ({units[i]})")
        if v < TINY:
            raise ValidationError(
                f"{name}[{i}] = {v!r} must be >= {TINY!r}, a normal float ({units[i]})"
            )
    out = np.array(arr, dtype=np.float64)
    out.setflags(write=False)
    return out


def real_array(name: str, value: Any, unit: str = "m/s, rad/s") -> FloatArray:
    """`value` as a float64 array; bools, complex numbers, strings and other objects are an error.

    ``np.asarray(value, dtype=float64)`` would turn True into 1.0, '0.5' into 0.5 and drop an
    imaginary part with only a warning; an input like that is a bug in the caller, so it is rejected.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} = {value!r} is not numeric ({unit})") from exc
    kind = raw.dtype.kind
    if kind == "f" or kind in "iu":
        return raw if raw.dtype == np.float64 else raw.astype(np.float64)
    if kind not in "bc":
        what = "a str" if kind in "US" else f"of type {raw.dtype}"
        raise ValidationError(f"{name} = {value!r} is not numeric ({unit}): {what}, not a number")
    what = "a bool" if kind == "b" else "complex"
    flat = raw.reshape(-1)
    k = int(np.argmax(flat.imag != 0)) if kind == "c" and flat.size else 0
    idx = tuple(int(i) for i in np.unravel_index(k, raw.shape)) if raw.ndim else ()
    label = f"{name}[{', '.join(map(str, idx))}]" if idx else name
    v = raw[idx].item() if raw.size else value
    raise ValidationError(f"{label} = {v!r} must be a real number, not {what} ({unit})")


def dt_message(label: str, dt: float, a_max: FloatArray) -> str | None:
    """The part of the interval rule `dt` breaks, as a message naming it `label`; None when valid.

    The rule (compiled: `velscale.scaling._kernels.dt_ok`): dt finite and > 0, dt itself and every
    rate bound ν̃_i = a_im dt (eq. 13) normal floats (≥ `TINY`), so that 1/dt and 1/ν̃_i are finite.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        return f"{label} = {dt!r} must be finite and > 0 (s)"
    if not dt >= TINY:
        return f"{label} = {dt!r} must be >= {TINY!r} (s; a normal float)"
    for i, a in enumerate(a_max.tolist()):
        if not a * dt >= TINY:
            return (
                f"{label} = {dt!r} s: a_max[{i}]*dt = {a * dt!r} must be >= {TINY!r} "
                f"({VELOCITY_UNITS[i]}; a normal float, the rate bound of eq. 13)"
            )
    return None


def dt_error(label: str, dt: float, a_max: FloatArray) -> ValidationError:
    """`dt_message` as an exception (for a `dt` known to break the rule)."""
    return ValidationError(dt_message(label, dt, a_max) or f"{label} = {dt!r} is not valid")


def check_dt(dt: Any, a_max: FloatArray, label: str = "dt") -> FloatArray:
    """`dt` (scalar or array, s) as float64 after checking every entry against the interval rule."""
    d = real_array(label, dt, "s")
    for idx in np.ndindex(d.shape):
        if dt_message(label, float(d[idx]), a_max) is not None:
            raise dt_error(
                f"{label}[{', '.join(map(str, idx))}]" if idx else label, float(d[idx]), a_max
            )
    return d
