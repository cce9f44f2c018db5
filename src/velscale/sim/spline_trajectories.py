"""References given by data: timed waypoints, a CSV table, or stored samples (TOML kinds
``waypoints``, ``table``, ``sampled``).

`WaypointsTrajectory` passes a cubic spline through timed waypoints (scipy's `CubicSpline`, one per axis):
position, velocity and acceleration are continuous (C²), as the VFO needs p̈_d (spec §4.1). The default
end condition ``clamped`` starts and ends at rest; before the first and after the last waypoint the
reference holds the end point (ṗ_d = p̈_d = 0; with ``clamped`` the velocity is then continuous too,
the acceleration jumps to 0). `TableTrajectory` is the same spline through the rows of a CSV file with
columns t, x, y, z. `SampledTrajectory` is what a result stores when its trajectory is a class of the
user's that is not registered (`velscale.sim.register_trajectory`): the reference evaluated at the
run's sample times, so that the result loads without that class. Between samples it interpolates with
cubic Hermite polynomials on (p, ṗ) and linearly on p̈ — exact at the stored samples, which is all a
loaded result is evaluated at.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np

from velscale._validate import finite_array, readonly
from velscale.errors import ConfigError, ValidationError
from velscale.sim.trajectories import FloatArray, Trajectory, register_trajectory

__all__ = ["SampledTrajectory", "TableTrajectory", "WaypointsTrajectory", "read_waypoints_csv"]

_BC = ("clamped", "natural", "not-a-knot")

T = TypeVar("T")


def _times(name: str, t: Any) -> FloatArray:
    arr = finite_array(name, t, unit="s")
    if arr.ndim != 1 or arr.size < 2:
        raise ValidationError(f"{name} must be a list of at least 2 times, got shape {arr.shape}")
    bad = np.flatnonzero(np.diff(arr) <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValidationError(
            f"{name}[{i}] = {float(arr[i])!r} must be > {name}[{i - 1}] = {float(arr[i - 1])!r} "
            "(s, increasing)"
        )
    return readonly(arr)


def _points(name: str, p: Any, n: int, unit: str) -> FloatArray:
    arr = finite_array(name, p, unit=unit)
    if arr.shape != (n, 3):
        raise ValidationError(f"{name} must have shape ({n}, 3) [x, y, z], got {arr.shape}")
    return readonly(arr)


Samples = tuple[FloatArray, FloatArray, FloatArray]


def _held(t: FloatArray, ts: FloatArray, at: Callable[[FloatArray], Samples]) -> Samples:
    """(p, ṗ, p̈) = `at`(t clipped to [ts[0], ts[-1]]): outside the samples the reference holds its
    end point, ṗ = p̈ = 0 there."""
    outside = np.asarray((t < ts[0]) | (t > ts[-1]))
    p, dp, ddp = at(np.clip(t, float(ts[0]), float(ts[-1])))
    dp[outside] = 0.0
    ddp[outside] = 0.0
    return p, dp, ddp


def _fields(traj: Trajectory, arrays: tuple[str, ...], **rest: Any) -> dict[str, Any]:
    """``{"kind": ..., <each of arrays>: nested lists, **rest}``: a data trajectory as JSON."""
    return {"kind": traj.kind, **{a: getattr(traj, a).tolist() for a in arrays}, **rest}


def _of_params(
    cls: type[T],
    params: dict[str, Any],
    required: tuple[str, ...],
    optional: tuple[str, ...],
    where: str,
) -> T:
    """``cls(**params)`` after checking the keys (`required` present, none but those and `optional`);
    errors name the key."""
    _check_keys(params, (*required, *optional), where)
    for key in required:
        if key not in params:
            raise ConfigError(f"{where}.{key} is missing")
    return _wrap(lambda: cls(**params), where)


@register_trajectory
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class WaypointsTrajectory(Trajectory):
    """A C² cubic spline through timed waypoints (TOML kind ``waypoints``).

    Parameters
    ----------
    t : array_like, shape (n,)
        Waypoint times, s, strictly increasing, n ≥ 2.
    points : array_like, shape (n, 3)
        Waypoints [x, y, z] in {G} (NED), m.
    bc : {"clamped", "natural", "not-a-knot"}
        End condition of the spline: zero velocity (default), zero acceleration, or scipy's
        not-a-knot.
    """

    kind: ClassVar[str] = "waypoints"
    t: Any
    points: Any
    bc: str = "clamped"
    _spline: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = _times("t", self.t)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "points", _points("points", self.points, t.size, "m"))
        if self.bc not in _BC:
            raise ValidationError(f"bc = {self.bc!r} must be one of {list(_BC)}")
        from scipy.interpolate import CubicSpline  # (imported on use: scipy is slow to import)

        object.__setattr__(self, "_spline", CubicSpline(t, self.points, axis=0, bc_type=self.bc))

    def evaluate(self, t: FloatArray) -> Samples:
        spline = self._spline
        p, dp, ddp = _held(t, self.t, lambda tc: (spline(tc), spline(tc, 1), spline(tc, 2)))
        p[t < self.t[0]] = self.points[0]
        p[t > self.t[-1]] = self.points[-1]
        return p, dp, ddp

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "waypoints", "t": [...], "points": [[x, y, z], ...], "bc": ...}``."""
        return _fields(self, ("t", "points"), bc=self.bc)

    @classmethod
    def from_config(cls, params: dict[str, Any], *, where: str) -> WaypointsTrajectory:
        """From TOML/JSON parameters; errors name the key."""
        return _of_params(cls, params, ("t", "points"), ("bc",), where)


@register_trajectory
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TableTrajectory(WaypointsTrajectory):
    """The spline of `WaypointsTrajectory` through the rows of a CSV file (TOML kind ``table``).

    In TOML give ``path`` (relative paths are taken from the working directory) and optionally
    ``bc``; `read_waypoints_csv` describes the file. The rows are kept in the saved scenario, so a
    result loads again without the file.
    """

    kind: ClassVar[str] = "table"
    path: str = ""

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str], bc: str = "clamped") -> TableTrajectory:
        """Read `path` (see `read_waypoints_csv`) into a trajectory."""
        t, points = read_waypoints_csv(path)
        return cls(t=t, points=points, bc=bc, path=os.fspath(path))

    def to_dict(self) -> dict[str, Any]:
        """The waypoints of `WaypointsTrajectory.to_dict` plus the ``path`` they were read from."""
        return {**WaypointsTrajectory.to_dict(self), "kind": self.kind, "path": self.path}

    @classmethod
    def from_config(cls, params: dict[str, Any], *, where: str) -> TableTrajectory:
        """From TOML (``path``, ``bc``) or a saved scenario (also ``t`` and ``points``)."""
        _check_keys(params, ("path", "bc", "t", "points"), where)
        path = params.get("path")
        if not isinstance(path, str) or not path:
            raise ConfigError(
                f"{where}.path = {path!r} must be the path of a CSV file (t, x, y, z)"
            )
        bc = params.get("bc", "clamped")
        if "t" in params or "points" in params:
            return _wrap(
                lambda: cls(t=params.get("t"), points=params.get("points"), bc=bc, path=path), where
            )
        try:
            return cls.from_csv(path, bc=bc)
        except OSError as exc:
            raise ConfigError(f"{where}.path = {path!r}: {exc.strerror or exc}") from exc
        except ValidationError as exc:
            raise ConfigError(f"{where}.path = {path!r}: {exc}") from exc


def read_waypoints_csv(path: str | os.PathLike[str]) -> tuple[FloatArray, FloatArray]:
    """Times (n,) and waypoints (n, 3) from a CSV file of columns t, x, y, z (s, m).

    A header row naming the columns t, x, y, z (any order, case-insensitive, other columns
    ignored) is optional; without one the first four columns are t, x, y, z. Blank lines and lines
    starting with ``#`` are skipped; a UTF-8 byte-order mark is accepted. Errors name the file, line
    and column.
    """
    where = os.fspath(path)
    text = Path(path).read_text(encoding="utf-8-sig")
    rows: list[tuple[int, list[str]]] = []
    for i, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if s and not s.startswith("#"):
            rows.append((i, [c.strip() for c in s.split(",")]))
    if not rows:
        raise ValidationError(f"{where}: no rows")
    cols = [0, 1, 2, 3]
    first = rows[0][1]
    try:
        [float(c) for c in first]
    except ValueError:
        names = [c.lower() for c in first]
        missing = [c for c in ("t", "x", "y", "z") if c not in names]
        if missing:
            raise ValidationError(f"{where}: header {first} lacks column(s) {missing}") from None
        cols = [names.index(c) for c in ("t", "x", "y", "z")]
        rows = rows[1:]
    data = np.empty((len(rows), 4))
    for r, (line_no, cells) in enumerate(rows):
        for j, c in enumerate(cols):
            try:
                data[r, j] = float(cells[c])
            except (IndexError, ValueError):
                cell = cells[c] if c < len(cells) else "<missing>"
                name = "txyz"[j]
                raise ValidationError(
                    f"{where}: line {line_no}, column {name} = {cell!r} must be a number"
                ) from None
    return _times(f"{where}: t", data[:, 0]), _points(
        f"{where}: x, y, z", data[:, 1:], len(rows), "m"
    )


@register_trajectory
@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SampledTrajectory(Trajectory):
    """A reference stored as samples (kind ``sampled``): exact at `t`, Hermite-interpolated between.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, strictly increasing.
    p, dp, ddp : array_like, shape (n, 3)
        p_d (m), ṗ_d (m/s), p̈_d (m/s²) at `t`.
    source : str
        What the samples came from (e.g. the class name of the user's trajectory).
    """

    kind: ClassVar[str] = "sampled"
    t: Any
    p: Any
    dp: Any
    ddp: Any
    source: str = ""
    _spline: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = _times("t", self.t)
        object.__setattr__(self, "t", t)
        for name, unit in (("p", "m"), ("dp", "m/s"), ("ddp", "m/s^2")):
            object.__setattr__(self, name, _points(name, getattr(self, name), t.size, unit))
        from scipy.interpolate import CubicHermiteSpline

        object.__setattr__(self, "_spline", CubicHermiteSpline(t, self.p, self.dp, axis=0))

    @classmethod
    def of(cls, traj: Trajectory, t: Any) -> SampledTrajectory:
        """`traj` evaluated at the times `t` (s)."""
        ref = traj(t)
        return cls(t=ref.t, p=ref.p, dp=ref.dp, ddp=ref.ddp, source=type(traj).__name__)

    def evaluate(self, t: FloatArray) -> Samples:
        return _held(t, self.t, self._at)

    def _at(self, tc: FloatArray) -> Samples:
        """(p, ṗ, p̈) at times `tc` inside the samples: the stored sample where `tc` is one."""
        ts = self.t
        idx = np.searchsorted(ts, tc)
        exact = (idx < ts.size) & (ts[np.minimum(idx, ts.size - 1)] == tc)
        p = self._spline(tc)
        dp = self._spline(tc, 1)
        ddp = np.stack([np.interp(tc, ts, self.ddp[:, i]) for i in range(3)], axis=1)
        j = idx[exact]
        p[exact], dp[exact], ddp[exact] = self.p[j], self.dp[j], self.ddp[j]
        return p, dp, ddp

    def to_dict(self) -> dict[str, Any]:
        """All samples as lists (JSON)."""
        return _fields(self, ("t", "p", "dp", "ddp"), source=self.source)

    @classmethod
    def from_config(cls, params: dict[str, Any], *, where: str) -> SampledTrajectory:
        """From a saved scenario; errors name the key."""
        return _of_params(cls, params, ("t", "p", "dp", "ddp"), ("source",), where)


def _check_keys(params: dict[str, Any], allowed: tuple[str, ...], where: str) -> None:
    from velscale.sim._config import check_keys

    check_keys(params, allowed, where=where)


def _wrap(fn: Callable[[], T], where: str) -> T:
    try:
        return fn()
    except ConfigError:
        raise
    except ValidationError as exc:
        raise ConfigError(f"{where}.{exc}") from exc
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc
