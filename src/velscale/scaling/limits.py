"""The limits of the scaling block: amplitude ν_im (eq. 9) and rate a_im (eq. 10) per reduced axis."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from velscale._validate import FloatArray, finite_scalar, positive_vector
from velscale.errors import ValidationError

_TINY = float(np.finfo(np.float64).tiny)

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
            Sampling interval τ_s > 0, s.

        Returns
        -------
        numpy.ndarray, shape (..., 4)
            [m/s, rad/s, rad/s, rad/s].
        """
        if np.ndim(dt) == 0:
            return self.a_max * finite_scalar("dt", dt, unit="s", positive=True)
        d = np.asarray(dt, dtype=np.float64)
        if not (np.isfinite(d).all() and (d > 0).all()):
            from velscale.scaling.laws import _dt_error

            raise _dt_error(d)
        return d[..., None] * self.a_max

    def contains(self, nubar: Any) -> bool:
        """True when every row of `nubar` (..., 4) lies in the amplitude box D_ν (eq. 9)."""
        x = np.asarray(nubar, dtype=np.float64)
        return bool(np.all(np.abs(x) <= self.nu_max))

    def __repr__(self) -> str:
        return f"ScalingLimits(nu_max={self.nu_max.tolist()}, a_max={self.a_max.tolist()})"
