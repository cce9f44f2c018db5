"""The limits of the scaling block: amplitude ν_im (eq. 9) and rate a_im (eq. 10) per reduced axis.

Also the rule every sampling interval must satisfy (`dt_message`, `check_dt`) and the check that
rejects bools and complex numbers before a float conversion would accept them silently (`real_array`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from velscale._validate import FloatArray, positive_vector
from velscale.errors import ValidationError

#: The smallest normal float: limits, dt and every rate bound ν̃_i = a_im dt must reach it.
TINY = float(np.finfo(np.float64).tiny)
_TINY = TINY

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

    Raises
    ------
    velscale.errors.ValidationError
        When an entry is not finite and > 0, e.g. ``a_max[2] = -0.4 must be finite and > 0 (rad/s^2)``.

    Examples
    --------
    >>> lim = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=2.0)
    >>> lim.rate_bound(0.01)  # eq. (13): ν̃_i = a_im τ_s
    array([0.02, 0.02, 0.02, 0.02])
    """

    nu_max: FloatArray
    a_max: FloatArray
    _lim: FloatArray = field(init=False, repr=False)

    def __init__(self, nu_max: ArrayLike, a_max: ArrayLike) -> None:
        _reject_bool_complex("nu_max", nu_max, VELOCITY_UNITS)
        _reject_bool_complex("a_max", a_max, RATE_UNITS)
        nu = positive_vector("nu_max", nu_max, size=4, unit=VELOCITY_UNITS)
        a = positive_vector("a_max", a_max, size=4, unit=RATE_UNITS)
        for name, arr, units in (("nu_max", nu, VELOCITY_UNITS), ("a_max", a, RATE_UNITS)):
            for i, v in enumerate(arr):
                if v < _TINY:  # a subnormal limit would make 1/limit overflow in the kernels
                    raise ValidationError(
                        f"{name}[{i}] = {float(v)!r} must be >= {_TINY!r}, a normal float "
                        f"({units[i]})"
                    )
        lim = np.ascontiguousarray(np.stack([nu, a]))  # (2, 4) for the compiled step
        lim.setflags(write=False)
        object.__setattr__(self, "nu_max", lim[0])
        object.__setattr__(self, "a_max", lim[1])
        object.__setattr__(self, "_lim", lim)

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


_BOOL_OR_COMPLEX = (bool, np.bool_, complex, np.complexfloating)


def _not_real(value: Any) -> str:
    return "a bool" if isinstance(value, bool | np.bool_) else "complex"


def _reject_bool_complex(name: str, value: Any, units: tuple[str, ...]) -> None:
    """A bool or complex limit is an error (a float conversion takes True as 1, drops imaginary parts)."""
    if isinstance(value, list | tuple):
        for i, v in enumerate(value):
            if isinstance(v, _BOOL_OR_COMPLEX):
                unit = units[i] if i < len(units) else units[-1]
                raise ValidationError(
                    f"{name}[{i}] = {v!r} must be a real number, not {_not_real(v)} ({unit})"
                )
    elif isinstance(value, _BOOL_OR_COMPLEX):
        raise ValidationError(
            f"{name} = {value!r} must be a real number, not {_not_real(value)} "
            f"({', '.join(dict.fromkeys(units))})"
        )
    if isinstance(value, np.ndarray) and value.dtype.kind in ("b", "c"):
        real_array(name, value, ", ".join(dict.fromkeys(units)))  # raises, naming the first entry


def real_array(name: str, value: Any, unit: str = "m/s, rad/s") -> FloatArray:
    """`value` as a float64 array; bools, complex numbers and non-numeric input are a ValidationError.

    ``np.asarray(value, dtype=float64)`` would turn True into 1.0 and drop an imaginary part with only
    a warning; a command or an interval like that is a bug in the caller, so it is rejected.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} = {value!r} is not numeric ({unit})") from exc
    if raw.dtype == np.float64:
        return raw
    kind = raw.dtype.kind
    if kind in ("b", "c"):
        what = "a bool" if kind == "b" else "complex"
        flat = raw.reshape(-1)
        k = int(np.argmax(flat.imag != 0)) if kind == "c" and flat.size else 0
        idx = tuple(int(i) for i in np.unravel_index(k, raw.shape)) if raw.ndim else ()
        label = f"{name}[{', '.join(map(str, idx))}]" if idx else name
        v = raw[idx].item() if raw.size else value
        raise ValidationError(f"{label} = {v!r} must be a real number, not {what} ({unit})")
    try:
        return np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} = {value!r} is not numeric ({unit})") from exc


def dt_message(label: str, dt: float, a_max: FloatArray) -> str | None:
    """The rule a sampling interval `dt` breaks, as a message naming it `label`; None when it is valid.

    The rule (the same as `velscale.scaling._kernels.dt_ok`): dt finite and > 0, dt itself and every
    rate bound ν̃_i = a_im dt (eq. 13) normal floats (≥ `TINY`), so that 1/dt and 1/ν̃_i are finite.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        return f"{label} = {dt!r} must be finite and > 0 (s)"
    if not dt >= TINY:
        return f"{label} = {dt!r} must be >= {TINY!r} (s; a normal float)"
    for i, a in enumerate(a_max.tolist()):
        bound = a * dt
        if not bound >= TINY:
            return (
                f"{label} = {dt!r} s: a_max[{i}]*dt = {bound!r} must be >= {TINY!r} "
                f"({VELOCITY_UNITS[i]}; a normal float, the rate bound of eq. 13)"
            )
    return None


def dt_error(label: str, dt: float, a_max: FloatArray) -> ValidationError:
    """`dt_message` as an exception (for a `dt` known to break the rule)."""
    return ValidationError(
        dt_message(label, dt, a_max) or f"{label} = {dt!r} is not a valid interval"
    )


def check_dt(dt: Any, a_max: FloatArray, label: str = "dt") -> FloatArray:
    """`dt` (scalar or array, s) as float64 after checking every entry against `dt_message`'s rule."""
    d = real_array(label, dt, "s")
    with np.errstate(over="ignore", invalid="ignore"):
        ok = np.isfinite(d) & (d >= TINY) & np.all(d[..., None] * a_max >= TINY, axis=-1)
    if not ok.all():
        idx = tuple(int(i) for i in np.argwhere(~ok)[0]) if d.ndim else ()
        where = f"{label}[{', '.join(map(str, idx))}]" if idx else label
        raise dt_error(where, float(d[idx]), a_max)
    return d
