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

__all__ = [
    "AXES",
    "JERK_UNITS",
    "RATE_UNITS",
    "TINY",
    "VELOCITY_UNITS",
    "ScalingLimits",
    "dt_message",
    "limits_from_mapping",
]

#: Names of the reduced axes ν̄ = [u, p, q, r] (paper eq. 6-8), in kernel order.
AXES = ("u", "p", "q", "r")
#: Units of ν̄ and of its rate, per reduced axis.
VELOCITY_UNITS = ("m/s", "rad/s", "rad/s", "rad/s")
RATE_UNITS = ("m/s^2", "rad/s^2", "rad/s^2", "rad/s^2")
JERK_UNITS = ("m/s^3", "rad/s^3", "rad/s^3", "rad/s^3")


@dataclass(frozen=True, slots=True, eq=False, init=False)
class ScalingLimits:
    """Amplitude and rate limits of the reduced commanded velocity ν̄ = [u, p, q, r].

    Parameters
    ----------
    nu_max : float or array_like, shape (4,)
        Amplitude limits ν_im > 0 of eq. (9), [m/s, rad/s, rad/s, rad/s]. A scalar applies to all four.
    a_max : float or array_like, shape (4,)
        Rate limits a_im > 0 of eq. (10) (read "a_im > 0", spec misprint list),
        [m/s², rad/s², rad/s², rad/s²]. A scalar applies to all four. With `a_decel` given, the limit
        while the magnitude |ν_is| grows.
    nu_min : float or array_like, shape (4,), optional
        Lower amplitude limits, nu_min ≤ 0 < nu_max (e.g. climb 1 m/s, descend 2 m/s; 0 for an axis
        that may not go negative); default −nu_max.
    a_decel : float or array_like, shape (4,), optional
        Rate limits while |ν_is| shrinks (braking), > 0; default a_max. A step through zero first
        brakes to 0 at a_decel, then accelerates at a_max (`velscale.scaling._kernels.rate_interval`).
    deadband : float or array_like, shape (4,), optional
        |ν_ic| ≤ deadband_i is taken as 0 before the limits, 0 ≤ deadband_i < min(nu_max_i, −nu_min_i)
        (< nu_max_i where nu_min_i = 0);
        default 0.
    j_max : float or array_like, shape (4,), optional
        Jerk bounds j_im > 0 of the law "I-jerk", |a_is(t) − a_is(t − τ_s)| ≤ j_im τ_s
        (`velscale.scaling.jerk`; issue 11, not in the paper), [m/s³, rad/s³]. Required by "I-jerk",
        not read by the other laws; default None.

    Attributes
    ----------
    nu_max, a_max, nu_min, a_decel, deadband : numpy.ndarray, shape (4,)
        Read-only float64 copies.
    j_max : numpy.ndarray, shape (4,), or None
        Read-only float64 copy, or None when not given.
    jerk_packed : numpy.ndarray, shape (3, 4), or None
        [ν_m; a_m; j_m], read-only: the limits as the compiled "I-jerk" entries take them
        (`velscale.scaling._jerk`); None without `j_max`.
    kernel : KernelLimits
        The record compiled callers pass to the row kernels (`velscale.scaling._kernels.apply_law`).
    packed : numpy.ndarray, shape (8, 4)
        The fields of `kernel` as rows of one read-only array (`kernel` holds views of it): the
        cheapest form to pass from Python into a compiled call.

    Raises
    ------
    velscale.errors.ValidationError
        An entry that is not a real number or breaks its rule, naming field, index, value and unit,
        e.g. ``a_max[2] = -0.4 must be finite and > 0 (rad/s^2)``.

    Examples
    --------
    >>> lim = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=2.0)
    >>> lim.rate_bound(0.01)  # eq. (13): ν̃_i = a_im τ_s
    array([0.02, 0.02, 0.02, 0.02])
    """

    nu_max: FloatArray
    a_max: FloatArray
    nu_min: FloatArray
    a_decel: FloatArray
    deadband: FloatArray
    j_max: FloatArray | None
    kernel: KernelLimits = field(repr=False)
    packed: FloatArray = field(repr=False)
    jerk_packed: FloatArray | None = field(repr=False)

    def __init__(
        self,
        nu_max: ArrayLike,
        a_max: ArrayLike,
        *,
        nu_min: ArrayLike | None = None,
        a_decel: ArrayLike | None = None,
        deadband: ArrayLike | None = None,
        j_max: ArrayLike | None = None,
    ) -> None:
        nu = _limit_vector("nu_max", nu_max, VELOCITY_UNITS)
        a = _limit_vector("a_max", a_max, RATE_UNITS)
        lo = (
            -nu
            if nu_min is None
            else _vector("nu_min", nu_min, VELOCITY_UNITS, "must be finite and <= 0")
        )
        d = a if a_decel is None else _limit_vector("a_decel", a_decel, RATE_UNITS)
        db = np.zeros(4)
        if deadband is not None:
            db = _vector("deadband", deadband, VELOCITY_UNITS, "must be finite and >= 0")
        for i in range(4):
            u = VELOCITY_UNITS[i]
            if not lo[i] <= 0.0:
                raise ValidationError(f"nu_min[{i}] = {float(lo[i])!r} must be <= 0 ({u})")
            # below both walls of the box; a side closed at 0 (nu_min = 0) sets no bound
            wall = float(nu[i] if lo[i] == 0.0 else min(nu[i], -lo[i]))
            if not (0.0 <= db[i] < wall):
                bound = f"nu_max[{i}]" if lo[i] == 0.0 else f"min(nu_max[{i}], -nu_min[{i}])"
                raise ValidationError(
                    f"deadband[{i}] = {float(db[i])!r} must be >= 0 and < {bound} = {wall!r} ({u})"
                )
        general = nu_min is not None and not np.array_equal(lo, -nu)
        general |= a_decel is not None and not np.array_equal(d, a)
        general |= bool(db.any())
        floor = min(1.0, float(a.min()), float(d.min()))
        extra = [floor, 1.0 if general else 0.0, 0.0, 0.0]
        packed = np.ascontiguousarray(np.stack([nu, a, 1.0 / nu, 1.0 / a, lo, d, db, extra]))
        packed.setflags(write=False)  # rows: the array fields of KernelLimits, then extra
        rows = dict(zip(KernelLimits._fields[:7], packed[:7], strict=True))
        kernel = KernelLimits(**rows, a_floor=floor, general=general)
        for name in ("nu_max", "a_max", "nu_min", "a_decel", "deadband"):
            object.__setattr__(self, name, getattr(kernel, name))
        object.__setattr__(self, "kernel", kernel)
        object.__setattr__(self, "packed", packed)
        jerk = None
        if j_max is not None:
            jerk = np.ascontiguousarray(
                np.stack([nu, a, _limit_vector("j_max", j_max, JERK_UNITS)])
            )
            jerk.setflags(write=False)
        object.__setattr__(self, "j_max", None if jerk is None else jerk[2])
        object.__setattr__(self, "jerk_packed", jerk)

    @property
    def rate_floors(self) -> FloatArray:
        """min(a_max, a_decel) per axis: the rates the interval rule (`dt_message`) applies to."""
        return np.minimum(self.a_max, self.a_decel)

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
        d = check_dt(dt, self.rate_floors)
        return d[..., None] * self.a_max

    def contains(self, nubar: Any) -> bool:
        """True when every row of `nubar` (..., 4) lies in the amplitude box D_ν (eq. 9)."""
        x = np.asarray(nubar, dtype=np.float64)
        return bool(np.all((x <= self.nu_max) & (x >= self.nu_min)))

    def __repr__(self) -> str:
        text = f"ScalingLimits(nu_max={self.nu_max.tolist()}, a_max={self.a_max.tolist()}"
        if self.kernel.general:
            text += (
                f", nu_min={self.nu_min.tolist()}, a_decel={self.a_decel.tolist()}, "
                f"deadband={self.deadband.tolist()}"
            )
        if self.j_max is not None:
            text += f", j_max={self.j_max.tolist()}"
        return text + ")"


def _limit_vector(name: str, value: Any, units: tuple[str, ...]) -> FloatArray:
    """A real scalar (broadcast) or 4 entries, each finite and ≥ `TINY` (a subnormal limit would make
    1/limit overflow in the kernels); a read-only float64 array."""
    arr = _vector(name, value, units, "must be finite and > 0")
    for i, v in enumerate(arr.tolist()):
        if not v > 0.0:
            raise ValidationError(f"{name}[{i}] = {v!r} must be finite and > 0 ({units[i]})")
        if v < TINY:
            raise ValidationError(
                f"{name}[{i}] = {v!r} must be >= {TINY!r}, a normal float ({units[i]})"
            )
    return arr


def _vector(name: str, value: Any, units: tuple[str, ...], rule: str) -> FloatArray:
    """A real, finite scalar (broadcast) or 4 entries; a read-only float64 array. `rule` is the
    field's rule, quoted when an entry is not finite."""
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
        if not math.isfinite(v):
            raise ValidationError(f"{name}[{i}] = {v!r} {rule} ({units[i]})")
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


def dt_message(label: str, dt: float, a_max: FloatArray) -> str | None:  # a_max: with a_decel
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


#: Keys of a limits table (TOML or JSON; issue 9's limits file), in the order they are documented.
LIMIT_KEYS = (
    "axes", "units", "nu_max", "nu_min", "a_max", "a_decel", "deadband", "j_max", "groups",
)  # fmt: skip


def limits_from_mapping(data: Any, *, where: str = "limits") -> ScalingLimits:
    """`ScalingLimits` from a table such as ``{"nu_max": [1, 0.5, 0.5, 0.5], "a_max": 2}``.

    The one reader of a limits table for every caller (CLI flags, scenario TOML, a limits file). Keys:
    ``nu_max`` and ``a_max`` (required), ``nu_min``, ``a_decel``, ``deadband``, ``j_max`` (as in
    `ScalingLimits`), ``axes`` and ``units`` (optional; must name the reduced axes [u, p, q, r] and
    their units m/s, rad/s: other axis sets are not supported yet) and ``groups`` (norm groups: not
    supported yet, so it must be absent or empty).

    Parameters
    ----------
    data : mapping
        The table.
    where : str
        How messages name the table (e.g. ``"scenario.limits"`` or a file name).

    Raises
    ------
    velscale.errors.ValidationError
        An unknown or missing key, or a bad value, naming the key: ``limits.a_decel[2] = 0.0 must be
        finite and > 0 (rad/s^2)``.
    """
    if not hasattr(data, "keys"):
        raise ValidationError(f"{where} must be a table of limits, got {type(data).__name__}")
    unknown = [k for k in data if k not in LIMIT_KEYS]
    if unknown:
        raise ValidationError(
            f"{where}.{unknown[0]}: unknown key (allowed: {', '.join(LIMIT_KEYS)})"
        )
    for key in ("nu_max", "a_max"):
        if key not in data:
            raise ValidationError(f"{where}.{key} is missing (the table needs nu_max and a_max)")
    axes = data.get("axes")
    if axes is not None and list(axes) != list(AXES):
        raise ValidationError(
            f"{where}.axes = {axes!r}: only the reduced axes {list(AXES)!r} are supported"
        )
    units = data.get("units")
    if units is not None and list(units) != list(VELOCITY_UNITS):
        raise ValidationError(
            f"{where}.units = {units!r} must be {list(VELOCITY_UNITS)!r} (SI, per axis u, p, q, r)"
        )
    if data.get("groups"):
        raise ValidationError(f"{where}.groups: norm groups are not supported yet (leave it empty)")
    kwargs = {k: data[k] for k in ("nu_min", "a_decel", "deadband", "j_max") if k in data}
    try:
        return ScalingLimits(data["nu_max"], data["a_max"], **kwargs)
    except ValidationError as exc:
        raise ValidationError(f"{where}.{exc}") from None
