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
    "NormGroup",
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


#: Velocity units of the paper's axis names (a custom axis set without `units` uses them for these
#: names, "" (unnamed) for any other name).
_KNOWN_UNITS = {"u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s"}
#: The most axes a command may have (the masks are 64-bit integers, bit i = axis i).
MAX_AXES = 63


def derived_unit(unit: str, power: int) -> str:
    """The unit of the `power`-th time derivative's limit: "m/s" → "m/s^2" (power 2), "rad/s^3"
    (power 3); a unit not ending in "/s" gets "/s" (power 2) or "/s^2" (power 3) appended; "" stays."""
    if not unit:
        return ""
    if unit.endswith("/s"):
        return f"{unit}^{power}"
    return f"{unit}/s" if power == 2 else f"{unit}/s^{power - 1}"


@dataclass(frozen=True, slots=True, eq=False, init=False)
class NormGroup:
    """A Euclidean-norm limit on a set of axes (issue 8 item 4): ‖ν_g‖ ≤ nu_max, ‖Δν_g‖ ≤ a_max τ_s.

    The amplitude ball keeps a diagonal command from running √n over a per-axis limit (e.g. PX4's
    horizontal speed, a ball on the angular rates); the rate ball bounds the norm of the change per
    sample, ‖ν_g(t) − ν_g(t − τ_s)‖ ≤ a_max τ_s (the ball form of eq. 12-13). Not in the paper.

    Parameters
    ----------
    axes : sequence of str or int
        The axes of the group, by name (as in `ScalingLimits.axes`) or index; at least 2, distinct.
    nu_max : float
        Radius of the amplitude ball, > 0 (the units of the axes).
    a_max : float
        Radius of the rate ball per second, > 0 (their rate units).

    Attributes
    ----------
    index : tuple of int
        The axes' indices, resolved by the `ScalingLimits` the group is bound to (empty before).

    Raises
    ------
    velscale.errors.ValidationError
        Fewer than 2 axes, a repeated axis, an axis that is neither a str nor an int, or a radius
        that is not finite and > 0; `ScalingLimits` prefixes ``groups[k].`` and checks the names.
    """

    axes: tuple[str | int, ...]
    nu_max: float
    a_max: float
    index: tuple[int, ...]

    def __init__(self, axes: Any, nu_max: Any, a_max: Any, *, index: tuple[int, ...] = ()) -> None:
        if isinstance(axes, str | bytes) or not hasattr(axes, "__iter__"):
            raise ValidationError(
                f"axes = {axes!r} must be a sequence of axis names or indices (>= 2 axes)"
            )
        names = tuple(axes)
        for i, a in enumerate(names):
            ok = isinstance(a, str) or (
                isinstance(a, int | np.integer) and not isinstance(a, bool | np.bool_)
            )
            if not ok:
                raise ValidationError(
                    f"axes[{i}] = {a!r} must be an axis name (str) or index (int)"
                )
        names = tuple(a if isinstance(a, str) else int(a) for a in names)
        if len(names) < 2:
            raise ValidationError(
                f"axes = {list(names)!r} must name >= 2 axes (a single axis is its box limit)"
            )
        for i, a in enumerate(names):
            if a in names[:i]:
                raise ValidationError(f"axes[{i}] = {a!r} is repeated (axes = {list(names)!r})")
        for key, value in (("nu_max", nu_max), ("a_max", a_max)):
            v = real_array(key, value, "")
            if v.ndim != 0:
                raise ValidationError(f"{key} = {value!r} must be a scalar, got shape {v.shape}")
            f = float(v)
            if not (math.isfinite(f) and f > 0.0):
                raise ValidationError(f"{key} = {f!r} must be finite and > 0")
            if f < TINY:
                raise ValidationError(f"{key} = {f!r} must be >= {TINY!r}, a normal float")
            object.__setattr__(self, key, f)
        object.__setattr__(self, "axes", names)
        object.__setattr__(self, "index", tuple(int(i) for i in index))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, NormGroup):
            return NotImplemented
        return (self.axes, self.nu_max, self.a_max, self.index) == (
            other.axes,
            other.nu_max,
            other.a_max,
            other.index,
        )

    def __hash__(self) -> int:
        return hash((self.axes, self.nu_max, self.a_max, self.index))

    def __repr__(self) -> str:
        return f"NormGroup(axes={self.axes!r}, nu_max={self.nu_max!r}, a_max={self.a_max!r})"


def _group(k: int, value: Any, axes: tuple[str, ...], units: tuple[str, ...]) -> NormGroup:
    """`value` (a `NormGroup` or a mapping with axes, nu_max, a_max) bound to `axes`: its index
    resolved; messages prefixed ``groups[k].`` and naming the axes and units."""
    where = f"groups[{k}]"
    if isinstance(value, NormGroup):
        g = value
        if not g.index and not all(isinstance(a, str | int) for a in g.axes):
            raise ValidationError(f"{where}.axes = {g.axes!r} must be axis names or indices")
    elif hasattr(value, "keys"):
        unknown = [key for key in value if key not in ("axes", "nu_max", "a_max")]
        if unknown:
            raise ValidationError(
                f"{where}.{unknown[0]}: unknown key (allowed: axes, nu_max, a_max)"
            )
        for key in ("axes", "nu_max", "a_max"):
            if key not in value:
                raise ValidationError(
                    f"{where}.{key} is missing (a group needs axes, nu_max, a_max)"
                )
        try:
            g = NormGroup(value["axes"], value["nu_max"], value["a_max"])
        except ValidationError as exc:
            raise ValidationError(
                f"{where}.{exc}{_radius_units(exc, value, axes, units)}"
            ) from None
    else:
        raise ValidationError(
            f"{where} = {value!r} must be a NormGroup or a table with axes, nu_max, a_max"
        )
    index = []
    for i, a in enumerate(g.axes):
        if isinstance(a, str):
            if a not in axes:
                raise ValidationError(
                    f"{where}.axes[{i}] = {a!r} is not an axis of the limits "
                    f"(axes: {', '.join(axes)})"
                )
            j = axes.index(a)
        else:
            if not 0 <= a < len(axes):
                raise ValidationError(
                    f"{where}.axes[{i}] = {a!r} is not an axis index (0 <= index < {len(axes)}; "
                    f"axes: {', '.join(axes)})"
                )
            j = a
        if j in index:
            raise ValidationError(f"{where}.axes[{i}] = {a!r} repeats axis {axes[j]!r} (index {j})")
        index.append(j)
    return NormGroup(tuple(axes[j] for j in index), g.nu_max, g.a_max, index=tuple(index))


def _radius_units(exc: Exception, value: Any, axes: tuple[str, ...], units: tuple[str, ...]) -> str:
    """`` (vx, vy; m/s)``: the axes and units a bad group radius is in (a message's suffix)."""
    text = str(exc)
    power = 1 if text.startswith("nu_max") else 2 if text.startswith("a_max") else 0
    if not power:
        return ""
    idx = []
    for a in value["axes"]:
        if isinstance(a, str) and a in axes:
            idx.append(axes.index(a))
        elif isinstance(a, int) and not isinstance(a, bool) and 0 <= a < len(axes):
            idx.append(a)
    us = ", ".join(
        dict.fromkeys(derived_unit(units[j], power) if power > 1 else units[j] for j in idx)
    )
    names = ", ".join(axes[j] for j in idx)
    return f" ({names}; {us})" if us else f" ({names})" if names else ""


@dataclass(frozen=True, slots=True, eq=False, init=False)
class ScalingLimits:
    """Amplitude and rate limits of the commanded velocity: ν̄ = [u, p, q, r] or any named axes.

    Parameters
    ----------
    nu_max : float or array_like, shape (n,)
        Amplitude limits ν_im > 0 of eq. (9), [m/s, rad/s, rad/s, rad/s] for the paper's axes. A
        scalar applies to every axis.
    a_max : float or array_like, shape (n,)
        Rate limits a_im > 0 of eq. (10) (read "a_im > 0", spec misprint list),
        [m/s², rad/s², rad/s², rad/s²]. A scalar applies to every axis. With `a_decel` given, the
        limit while the magnitude |ν_is| grows.
    nu_min : float or array_like, shape (n,), optional
        Lower amplitude limits, nu_min ≤ 0 < nu_max (e.g. climb 1 m/s, descend 2 m/s; 0 for an axis
        that may not go negative); default −nu_max.
    a_decel : float or array_like, shape (n,), optional
        Rate limits while |ν_is| shrinks (braking), > 0; default a_max. A step through zero first
        brakes to 0 at a_decel, then accelerates at a_max (`velscale.scaling._kernels.rate_interval`).
    deadband : float or array_like, shape (n,), optional
        |ν_ic| ≤ deadband_i is taken as 0 before the limits, 0 ≤ deadband_i < min(nu_max_i, −nu_min_i)
        (< nu_max_i where nu_min_i = 0);
        default 0.
    j_max : float or array_like, shape (n,), optional
        Jerk bounds j_im > 0 of the law "I-jerk", |a_is(t) − a_is(t − τ_s)| ≤ j_im τ_s
        (`velscale.scaling.jerk`; issue 11, not in the paper), [m/s³, rad/s³]. Required by "I-jerk",
        not read by the other laws; default None.
    groups : sequence of NormGroup or mappings, optional
        Norm groups (issue 8 item 4; not in the paper): ‖ν_g‖ ≤ nu_max and ‖Δν_g‖ ≤ a_max τ_s on
        disjoint sets of ≥ 2 axes, each a `NormGroup` or ``{"axes": [...], "nu_max": x,
        "a_max": y}``. Default none.
    axes : sequence of str, optional
        Names of the n axes (1 ≤ n ≤ 63), e.g. ``("vx", "vy", "wz")``: a command then has exactly n
        entries, all scaled. None (default): the paper's reduced axes [u, p, q, r], with 6-vectors
        [u, v, w, p, q, r] accepted by the laws (v, w not commanded).
    units : sequence of str, optional
        Velocity unit of each axis (free text; rate and jerk units derived: "m/s" → "m/s^2",
        "m/s^3"). Default: m/s for u, v, w, rad/s for p, q, r, "" (unnamed) for any other name.

    Attributes
    ----------
    axes, units : tuple of str
        The axis names and velocity units (n each).
    n : int
        Number of axes.
    groups : tuple of NormGroup
        The groups, bound (``index`` resolved).
    nu_max, a_max, nu_min, a_decel, deadband : numpy.ndarray, shape (n,)
        Read-only float64 copies.
    j_max : numpy.ndarray, shape (n,), or None
        Read-only float64 copy, or None when not given.
    jerk_packed : numpy.ndarray, shape (3, n), or None
        [ν_m; a_m; j_m], read-only: the limits as the compiled "I-jerk" entries take them
        (`velscale.scaling._jerk`); None without `j_max`.
    kernel : KernelLimits
        The record compiled callers pass to the row kernels (`velscale.scaling._kernels.apply_law`).
    packed : numpy.ndarray, shape (PACKED_ROWS, n)
        The fields of `kernel` as rows of one read-only array (`kernel` holds views of it): the
        cheapest form to pass from Python into a compiled call (`velscale.scaling._kernels.PACKED_ROWS`
        lists the rows, including the groups').

    Raises
    ------
    velscale.errors.ValidationError
        An entry that is not a real number or breaks its rule, naming field, index, value and unit,
        e.g. ``a_max[2] = -0.4 must be finite and > 0 (rad/s^2)``; with named axes the axis too:
        ``a_max[2] = -1.0 must be finite and > 0 (vz, m/s^2)``; a bad group:
        ``groups[0].axes[1] = 'vq' is not an axis of the limits (axes: vx, vy, vz)``.

    Examples
    --------
    >>> lim = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=2.0)
    >>> lim.rate_bound(0.01)  # eq. (13): ν̃_i = a_im τ_s
    array([0.02, 0.02, 0.02, 0.02])
    >>> ground = ScalingLimits(
    ...     [1.0, 1.0, 2.0], 1.0, axes=("vx", "vy", "wz"), units=("m/s", "m/s", "rad/s"),
    ...     groups=[NormGroup(("vx", "vy"), nu_max=1.0, a_max=0.5)],
    ... )
    >>> ground.n, ground.groups[0].index
    (3, (0, 1))
    """

    nu_max: FloatArray
    a_max: FloatArray
    nu_min: FloatArray
    a_decel: FloatArray
    deadband: FloatArray
    j_max: FloatArray | None
    groups: tuple[NormGroup, ...]
    axes: tuple[str, ...]
    units: tuple[str, ...]
    custom: bool = field(repr=False)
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
        groups: Any = (),
        axes: Any = None,
        units: Any = None,
    ) -> None:
        names, vel, custom = _axes_units(axes, units)
        n = len(names)
        # the paper's axes: messages name the unit only (as before issue 8); named axes: axis, unit
        label = (
            vel
            if not custom
            else tuple(f"{a}, {u}" if u else a for a, u in zip(names, vel, strict=True))
        )
        rate = tuple(derived_unit(u, 2) for u in vel)
        jerk = tuple(derived_unit(u, 3) for u in vel)
        if custom:
            rate = tuple(f"{a}, {u}" if u else a for a, u in zip(names, rate, strict=True))
            jerk = tuple(f"{a}, {u}" if u else a for a, u in zip(names, jerk, strict=True))
        nu = _limit_vector("nu_max", nu_max, label, n)
        a = _limit_vector("a_max", a_max, rate, n)
        lo = (
            -nu
            if nu_min is None
            else _vector("nu_min", nu_min, label, "must be finite and <= 0", n)
        )
        d = a if a_decel is None else _limit_vector("a_decel", a_decel, rate, n)
        db = np.zeros(n)
        if deadband is not None:
            db = _vector("deadband", deadband, label, "must be finite and >= 0", n)
        for i in range(n):
            u = label[i]
            if not lo[i] <= 0.0:
                raise ValidationError(f"nu_min[{i}] = {float(lo[i])!r} must be <= 0 ({u})")
            # below both walls of the box; a side closed at 0 (nu_min = 0) sets no bound
            wall = float(nu[i] if lo[i] == 0.0 else min(nu[i], -lo[i]))
            if not (0.0 <= db[i] < wall):
                bound = f"nu_max[{i}]" if lo[i] == 0.0 else f"min(nu_max[{i}], -nu_min[{i}])"
                raise ValidationError(
                    f"deadband[{i}] = {float(db[i])!r} must be >= 0 and < {bound} = {wall!r} ({u})"
                )
        bound_groups = _groups(groups, names, vel)
        general = nu_min is not None and not np.array_equal(lo, -nu)
        general |= a_decel is not None and not np.array_equal(d, a)
        general |= bool(db.any()) or bool(bound_groups) or n != 4
        g_id, g_nu, g_a = np.full(n, -1.0), np.full(n, np.inf), np.full(n, np.inf)
        for k, g in enumerate(bound_groups):
            for j in g.index:
                g_id[j], g_nu[j], g_a[j] = float(k), g.nu_max, g.a_max
        floor = min(1.0, float(a.min()), float(d.min()), float(g_a.min()))
        extra = np.zeros(n)
        extra[0] = floor
        if n > 1:
            extra[1] = 1.0 if general else 0.0  # n = 1 is always general (`unpack_limits`)
        packed = np.ascontiguousarray(
            np.stack([nu, a, 1.0 / nu, 1.0 / a, lo, d, db, extra, g_id, g_nu, g_a])
        )
        packed.setflags(write=False)  # rows: `velscale.scaling._kernels.PACKED_ROWS`
        arrays = dict(zip(KernelLimits._fields[:7], packed[:7], strict=True))
        kernel = KernelLimits(
            **arrays,
            a_floor=floor,
            general=general,
            group=packed[8],
            g_nu_max=packed[9],
            g_a_max=packed[10],
        )
        for name in ("nu_max", "a_max", "nu_min", "a_decel", "deadband"):
            object.__setattr__(self, name, getattr(kernel, name))
        object.__setattr__(self, "groups", bound_groups)
        object.__setattr__(self, "axes", names)
        object.__setattr__(self, "units", vel)
        object.__setattr__(self, "custom", custom)
        object.__setattr__(self, "kernel", kernel)
        object.__setattr__(self, "packed", packed)
        jerk_rows = None
        if j_max is not None:
            jerk_rows = np.ascontiguousarray(
                np.stack([nu, a, _limit_vector("j_max", j_max, jerk, n)])
            )
            jerk_rows.setflags(write=False)
        object.__setattr__(self, "j_max", None if jerk_rows is None else jerk_rows[2])
        object.__setattr__(self, "jerk_packed", jerk_rows)

    @property
    def n(self) -> int:
        """Number of axes (4 for the paper's [u, p, q, r])."""
        return len(self.axes)

    @property
    def rate_units(self) -> tuple[str, ...]:
        """Units of the rate limits per axis ("m/s" → "m/s^2")."""
        return tuple(derived_unit(u, 2) for u in self.units)

    @property
    def rate_floors(self) -> FloatArray:
        """min(a_max, a_decel, its group's a_max) per axis: the rates the interval rule
        (`dt_message`) applies to."""
        return np.minimum(np.minimum(self.a_max, self.a_decel), self.packed[10])

    def rate_bound(self, dt: Any) -> FloatArray:
        """ν̃ = a_m dt, the largest admissible change over one interval (eq. 13).

        Parameters
        ----------
        dt : float or array_like, shape (...)
            Sampling interval τ_s, s; it must satisfy the rule of `dt_message`.

        Returns
        -------
        numpy.ndarray, shape (..., n)
            In the axes' units ([m/s, rad/s, rad/s, rad/s] for the paper's).
        """
        d = check_dt(dt, self.rate_floors, units=self.units)
        return d[..., None] * self.a_max

    def contains(self, nubar: Any) -> bool:
        """True when every row of `nubar` (..., n) lies in the amplitude box D_ν (eq. 9) and in
        every group's amplitude ball (to a relative 1e-12, the round-off of a norm)."""
        x = np.asarray(nubar, dtype=np.float64)
        ok = bool(np.all((x <= self.nu_max) & (x >= self.nu_min)))
        for g in self.groups:
            norm = np.sqrt(np.sum(x[..., list(g.index)] ** 2, axis=-1))
            ok &= bool(np.all(norm <= g.nu_max * (1.0 + BALL_RTOL)))
        return ok

    def __repr__(self) -> str:
        text = f"ScalingLimits(nu_max={self.nu_max.tolist()}, a_max={self.a_max.tolist()}"
        plain = (
            np.array_equal(self.nu_min, -self.nu_max)
            and np.array_equal(self.a_decel, self.a_max)
            and not self.deadband.any()
        )
        if not plain:
            text += (
                f", nu_min={self.nu_min.tolist()}, a_decel={self.a_decel.tolist()}, "
                f"deadband={self.deadband.tolist()}"
            )
        if self.j_max is not None:
            text += f", j_max={self.j_max.tolist()}"
        if self.groups:
            text += f", groups={list(self.groups)!r}"
        if self.custom:
            text += f", axes={self.axes!r}, units={self.units!r}"
        return text + ")"


#: Relative tolerance of an amplitude ball for a previous output or an initial state (a norm is
#: exact to a few ulp only, so an output on the ball may exceed the radius by round-off).
BALL_RTOL = 1e-12


def _axes_units(axes: Any, units: Any) -> tuple[tuple[str, ...], tuple[str, ...], bool]:
    """(names, velocity units, custom): the paper's [u, p, q, r] for ``axes=None``."""
    if axes is None:
        if units is not None and tuple(units) != VELOCITY_UNITS:
            raise ValidationError(
                f"units = {units!r} needs axes (the paper's axes u, p, q, r have the units "
                f"{list(VELOCITY_UNITS)!r})"
            )
        return AXES, VELOCITY_UNITS, False
    if isinstance(axes, str | bytes) or not hasattr(axes, "__iter__"):
        raise ValidationError(f"axes = {axes!r} must be a sequence of axis names (str)")
    names = tuple(axes)
    if not 1 <= len(names) <= MAX_AXES:
        raise ValidationError(f"axes has {len(names)} names; it must have 1 to {MAX_AXES}")
    for i, a in enumerate(names):
        if not isinstance(a, str) or not a.strip():
            raise ValidationError(f"axes[{i}] = {a!r} must be a non-empty str (the axis name)")
        if a in names[:i]:
            raise ValidationError(f"axes[{i}] = {a!r} is repeated (axis names must be distinct)")
    if units is None:
        vel = tuple(_KNOWN_UNITS.get(a, "") for a in names)
    else:
        if isinstance(units, str | bytes) or not hasattr(units, "__iter__"):
            raise ValidationError(f"units = {units!r} must be a sequence of str, one per axis")
        vel = tuple(units)
        if len(vel) != len(names):
            raise ValidationError(
                f"units has {len(vel)} entries but axes has {len(names)} "
                f"({', '.join(names)}): one unit per axis"
            )
        for i, u in enumerate(vel):
            if not isinstance(u, str):
                raise ValidationError(f"units[{i}] = {u!r} must be a str ({names[i]})")
    return names, vel, True


def _groups(groups: Any, names: tuple[str, ...], units: tuple[str, ...]) -> tuple[NormGroup, ...]:
    """The groups bound to `names`, checked disjoint; their radii's messages name the units."""
    if groups is None:
        return ()
    if isinstance(groups, NormGroup) or hasattr(groups, "keys"):
        groups = (groups,)
    if isinstance(groups, str | bytes) or not hasattr(groups, "__iter__"):
        raise ValidationError(f"groups = {groups!r} must be a sequence of NormGroup or tables")
    out: list[NormGroup] = []
    owner: dict[int, int] = {}
    for k, value in enumerate(groups):
        g = _group(k, value, names, units)
        for i, j in enumerate(g.index):
            if j in owner:
                raise ValidationError(
                    f"groups[{k}].axes[{i}] = {names[j]!r} is already in groups[{owner[j]}] "
                    "(groups must be disjoint)"
                )
            owner[j] = k
        out.append(g)
    return tuple(out)


def _limit_vector(name: str, value: Any, units: tuple[str, ...], n: int = 4) -> FloatArray:
    """A real scalar (broadcast) or n entries, each finite and ≥ `TINY` (a subnormal limit would make
    1/limit overflow in the kernels); a read-only float64 array."""
    arr = _vector(name, value, units, "must be finite and > 0", n)
    for i, v in enumerate(arr.tolist()):
        if not v > 0.0:
            raise ValidationError(f"{name}[{i}] = {v!r} must be finite and > 0 ({units[i]})")
        if v < TINY:
            raise ValidationError(
                f"{name}[{i}] = {v!r} must be >= {TINY!r}, a normal float ({units[i]})"
            )
    return arr


def _vector(name: str, value: Any, units: tuple[str, ...], rule: str, n: int = 4) -> FloatArray:
    """A real, finite scalar (broadcast) or n entries; a read-only float64 array. `rule` is the
    field's rule, quoted when an entry is not finite; `units` labels each entry's message."""
    if isinstance(value, list | tuple):
        for i, v in enumerate(value):
            if not isinstance(v, str):
                real_array(f"{name}[{i}]", v, units[min(i, len(units) - 1)])
    arr = real_array(name, value, ", ".join(dict.fromkeys(units)))
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValidationError(f"{name} must be a scalar or have length {n}, got shape {arr.shape}")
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


def dt_message(
    label: str, dt: float, a_max: FloatArray, units: tuple[str, ...] | None = None
) -> str | None:  # a_max: with a_decel; units: velocity units per axis (default the paper's)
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
                f"({(units or VELOCITY_UNITS)[i] or 'unnamed unit'}; a normal float, the rate "
                "bound of eq. 13)"
            )
    return None


def dt_error(
    label: str, dt: float, a_max: FloatArray, units: tuple[str, ...] | None = None
) -> ValidationError:
    """`dt_message` as an exception (for a `dt` known to break the rule)."""
    return ValidationError(dt_message(label, dt, a_max, units) or f"{label} = {dt!r} is not valid")


def check_dt(
    dt: Any, a_max: FloatArray, label: str = "dt", units: tuple[str, ...] | None = None
) -> FloatArray:
    """`dt` (scalar or array, s) as float64 after checking every entry against the interval rule."""
    d = real_array(label, dt, "s")
    for idx in np.ndindex(d.shape):
        if dt_message(label, float(d[idx]), a_max, units) is not None:
            raise dt_error(
                f"{label}[{', '.join(map(str, idx))}]" if idx else label,
                float(d[idx]),
                a_max,
                units,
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
    `ScalingLimits`), ``axes`` and ``units`` (optional: named axes and their velocity units) and
    ``groups`` (norm groups: a list of tables ``{axes = [..], nu_max = .., a_max = ..}``, in TOML
    ``[[limits.groups]]``).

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
    keys = ("nu_min", "a_decel", "deadband", "j_max", "groups", "axes", "units")
    kwargs = {k: data[k] for k in keys if k in data}
    try:
        return ScalingLimits(data["nu_max"], data["a_max"], **kwargs)
    except ValidationError as exc:
        raise ValidationError(f"{where}.{exc}") from None
