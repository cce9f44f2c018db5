"""The limits of the scaling block: amplitude ν_im (eq. 9) and rate a_im (eq. 10) per axis.

`ScalingLimits` is the validated, frozen record every law and block reads; `limits_from_mapping` the
one reader of a limits table (CLI, scenario TOML, limits file). Re-exported here: the axis names and
units (`_names`), the checks of numbers and of the sampling interval (`_checks`: `real_array`,
`dt_message`) and the norm groups (`_groups.NormGroup`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.scaling._checks import (
    TINY,
    check_dt,
    dt_error,
    dt_message,
    limit_vector,
    real_array,
    vector,
)
from velscale.scaling._groups import NormGroup, bind_groups, check_keys
from velscale.scaling._kernels import BALL_RTOL, KernelLimits
from velscale.scaling._names import (
    AXES,
    JERK_UNITS,
    MAX_AXES,
    RATE_UNITS,
    VELOCITY_UNITS,
    axes_units,
    derived_unit,
)

__all__ = [
    "AXES",
    "BALL_RTOL",
    "JERK_UNITS",
    "LIMIT_KEYS",
    "MAX_AXES",
    "RATE_UNITS",
    "TINY",
    "VELOCITY_UNITS",
    "NormGroup",
    "ScalingLimits",
    "check_dt",
    "derived_unit",
    "dt_error",
    "dt_message",
    "limits_from_mapping",
    "real_array",
]


@dataclass(frozen=True, slots=True, eq=False, init=False)
class ScalingLimits:
    """Amplitude and rate limits of the commanded velocity: ν̄ = [u, p, q, r] or any named axes.

    Parameters
    ----------
    nu_max : float or array_like, shape (n,)
        Amplitude limits ν_im > 0 of eq. (9), [m/s, rad/s, rad/s, rad/s] for the paper's axes; a
        scalar applies to every axis.
    a_max : float or array_like, shape (n,)
        Rate limits a_im > 0 of eq. (10) (read "a_im > 0", spec misprint list), [m/s², rad/s²]; with
        `a_decel`, the limit while |ν_is| grows.
    nu_min : float or array_like, shape (n,), optional
        Lower amplitude limits, nu_min ≤ 0 < nu_max (e.g. climb 1 m/s, descend 2 m/s); default
        −nu_max.
    a_decel : float or array_like, shape (n,), optional
        Rate limits while |ν_is| shrinks (braking), > 0; default a_max. A step through zero brakes to
        0 at a_decel, then accelerates at a_max (`velscale.scaling._general.rate_interval`).
    deadband : float or array_like, shape (n,), optional
        |ν_ic| ≤ deadband_i is taken as 0 before the limits; 0 ≤ deadband_i < min(nu_max_i,
        −nu_min_i) (< nu_max_i where nu_min_i = 0). Default 0.
    j_max : float or array_like, shape (n,), optional
        Jerk bounds j_im > 0 of "I-jerk", |a_is(t) − a_is(t − τ_s)| ≤ j_im τ_s (issue 11, not in the
        paper), [m/s³, rad/s³]; not read by the other laws. Default None.
    groups : sequence of NormGroup or mappings, optional
        Norm groups (issue 8; not in the paper): ‖ν_g‖ ≤ nu_max and ‖Δν_g‖ ≤ a_max τ_s on disjoint
        sets of ≥ 2 axes, each a `NormGroup` or ``{"axes": [...], "nu_max": x, "a_max": y}``.
    axes : sequence of str, optional
        Names of the n axes (1 ≤ n ≤ 63): a command then has exactly n entries. None (default): the
        paper's [u, p, q, r], with 6-vectors [u, v, w, p, q, r] accepted (v, w not commanded).
    units : sequence of str, optional
        Velocity unit per axis (rate and jerk units derived: "m/s" → "m/s^2", "m/s^3"). Default: m/s
        for u, v, w, rad/s for p, q, r, "" for any other name.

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
        [ν_m; a_m; j_m], read-only, as the "I-jerk" entries take them; None without `j_max`.
    kernel : KernelLimits
        The record compiled callers pass to the row kernels (`velscale.scaling._kernels.apply_law`).
    packed : numpy.ndarray, shape (PACKED_ROWS, n)
        The fields of `kernel` as rows of one read-only array (`kernel` holds views of it), the form
        passed from Python into a compiled call (rows: `velscale.scaling._kernels.PACKED_ROWS`).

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
        names, vel, custom = axes_units(axes, units)
        n = len(names)

        def tag(power: int) -> tuple[str, ...]:  # what messages name: the unit, or "axis, unit"
            us = vel if power == 1 else tuple(derived_unit(u, power) for u in vel)
            tagged = (f"{a}, {u}" if u else a for a, u in zip(names, us, strict=True))
            return tuple(tagged) if custom else us

        label, rate, jerk = tag(1), tag(2), tag(3)
        nu = limit_vector("nu_max", nu_max, label, n)
        a = limit_vector("a_max", a_max, rate, n)
        lo = (
            -nu if nu_min is None else vector("nu_min", nu_min, label, "must be finite and <= 0", n)
        )
        d = a if a_decel is None else limit_vector("a_decel", a_decel, rate, n)
        db = np.zeros(n)
        if deadband is not None:
            db = vector("deadband", deadband, label, "must be finite and >= 0", n)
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
        bound_groups = bind_groups(groups, names, vel)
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
        r = packed  # the record's arrays are views of its rows (row 7: floor, general)
        kernel = KernelLimits(
            r[0], r[1], r[2], r[3], r[4], r[5], r[6], floor, general, r[8], r[9], r[10]
        )
        fields = {name: getattr(kernel, name) for name in ("nu_max", "a_max", "nu_min", "a_decel")}
        fields.update(deadband=kernel.deadband, groups=bound_groups, axes=names, units=vel)
        fields.update(custom=custom, kernel=kernel, packed=packed)
        jerk_rows = None
        if j_max is not None:
            jerk_rows = np.ascontiguousarray(
                np.stack([nu, a, limit_vector("j_max", j_max, jerk, n)])
            )
            jerk_rows.setflags(write=False)
        fields.update(j_max=None if jerk_rows is None else jerk_rows[2], jerk_packed=jerk_rows)
        for name, value in fields.items():
            object.__setattr__(self, name, value)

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
        return np.minimum(np.minimum(self.a_max, self.a_decel), self.kernel.g_a_max)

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


#: Keys of a limits table (TOML or JSON; issue 9's limits file), in the order they are documented.
LIMIT_KEYS = (
    "axes",
    "units",
    "nu_max",
    "nu_min",
    "a_max",
    "a_decel",
    "deadband",
    "j_max",
    "groups",
)


def limits_from_mapping(data: Any, *, where: str = "limits") -> ScalingLimits:
    """`ScalingLimits` from a table such as ``{"nu_max": [1, 0.5, 0.5, 0.5], "a_max": 2}``.

    The one reader of a limits table (CLI flags, scenario TOML, a limits file). Keys: `LIMIT_KEYS`,
    as the arguments of `ScalingLimits` (``nu_max``, ``a_max`` required); ``groups`` a list of tables
    ``{axes = [..], nu_max = .., a_max = ..}`` (TOML ``[[limits.groups]]``).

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
    check_keys(where, data, LIMIT_KEYS, ("nu_max", "a_max"), "the table needs nu_max and a_max")
    try:
        return ScalingLimits(**{k: data[k] for k in LIMIT_KEYS if k in data})
    except ValidationError as exc:
        raise ValidationError(f"{where}.{exc}") from None
