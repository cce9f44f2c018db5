"""The result of one closed-loop run: named, time-major logs at the control samples, plus helpers.

`SimResult` holds the true state, the measured configuration, the desired configuration (eq. 23-27),
the commanded and scaled velocities, the forces and the scaling diagnostics, together with the
`Scenario` that produced them. `metrics(T1, T2)` evaluates eq. 29-31; `save`/`load` write and read one
``.npz`` file (arrays, no pickle) whose ``meta`` entry is UTF-8 JSON (format version, scenario,
status), written atomically (`velscale.io.atomic_path`).
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from velscale import __version__
from velscale.errors import ValidationError
from velscale.io import atomic_path, warn_if_incomplete
from velscale.sim.metrics import (
    Metrics,
    aim_angles,
    orientation_reading,
    performance_indices,
    tracking_errors,
)
from velscale.sim.scenario import Scenario
from velscale.sim.trajectories import TRAJECTORY_KINDS

FloatArray = NDArray[np.float64]

__all__ = ["FORMAT_VERSION", "SimResult"]

#: Version of the NPZ layout written by `SimResult.save`.
FORMAT_VERSION = 1

#: Logged arrays, their trailing shape and unit (documentation and load-time checks).
ARRAYS: dict[str, tuple[tuple[int, ...], str]] = {
    "t": ((), "s"),
    "dt": ((), "s"),
    "eta": ((6,), "m, rad"),
    "nu": ((6,), "m/s, rad/s"),
    "eta_meas": ((6,), "m, rad"),
    "eta_d": ((6,), "m, rad"),
    "nubar_c": ((4,), "m/s, rad/s"),
    "nubar_s": ((4,), "m/s, rad/s"),
    "tau": ((6,), "N, N m"),
    "nu_hat": ((6,), "m/s, rad/s"),
    "s_v": ((), "1"),
    "s_a": ((), "1"),
    "amp_mask": ((), "bits"),
    "rate_mask": ((), "bits"),
}
_MASKS = ("amp_mask", "rate_mask")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SimResult:
    """Logs of a closed-loop run at the N control samples (time-major).

    Attributes
    ----------
    t : (N,) float
        Sample times t_k, s.
    dt : (N,) float
        Interval t_k − t_{k−1} seen by the controller at sample k (dt[0] = nominal τ_s), s.
    eta : (N, 6) float
        True configuration [x, y, z, φ, θ, ψ] at t_k, m and rad (ψ unwrapped).
    nu : (N, 6) float
        True body velocity [u, v, w, p, q, r], m/s and rad/s.
    eta_meas : (N, 6) float
        Measured configuration given to the controller (η plus noise), m and rad.
    eta_d : (N, 6) float
        Desired configuration [p_d, φ_d, θ_d, ψ_d] (eq. 23-27, spec §7), m and rad.
    nubar_c, nubar_s : (N, 4) float
        Commanded (VFO) and scaled reduced velocities [u, p, q, r], m/s and rad/s.
    tau : (N, 6) float
        Commanded generalised forces held over [t_k, t_{k+1}), N and N m.
    nu_hat : (N, 6) float
        The controller's velocity estimate ν̂ (spec §6), m/s and rad/s.
    s_v, s_a : (N,) float
        Scaling factors (eq. 14, 17; 1 where the law has none or the controller is dormant).
    amp_mask, rate_mask : (N,) int
        Bit i set when axis i of ν̄_c broke the amplitude limit / the rate limit bound axis i.
    scenario : Scenario
        What was run.
    status : str
        "ok", or "diverged" for a partial result (see `velscale.errors.DivergenceError`).
    message : str
        Details of a divergence ("" otherwise).
    """

    t: FloatArray
    dt: FloatArray
    eta: FloatArray
    nu: FloatArray
    eta_meas: FloatArray
    eta_d: FloatArray
    nubar_c: FloatArray
    nubar_s: FloatArray
    tau: FloatArray
    nu_hat: FloatArray
    s_v: FloatArray
    s_a: FloatArray
    amp_mask: NDArray[np.int64]
    rate_mask: NDArray[np.int64]
    scenario: Scenario
    status: str = "ok"
    message: str = ""

    # ------------------------------------------------------------------ derived signals
    @property
    def n(self) -> int:
        """Number of samples N."""
        return int(self.t.shape[0])

    @property
    def active(self) -> NDArray[np.bool_]:
        """(N,) mask of the samples with the dynamic controller active (t_k ≥ T_start)."""
        return np.asarray(self.t >= self.scenario.t_start)

    def errors(self, orientation: str = "tangent") -> tuple[FloatArray, FloatArray]:
        """e_p (N, 3), m, and e_o (N, 3), rad, of eq. 28 (angle differences wrapped, spec §7).

        `orientation` is the reading of e_o (`velscale.sim.metrics.ORIENTATION_READINGS`):
        ``"tangent"`` (eq. 25-27, the default) or ``"aim"`` (against `aim_angles`; inferred).
        """
        e_p, e_o = tracking_errors(self.eta, self.eta_d)
        if orientation_reading(orientation) == "aim":
            from velscale.sim.trajectories import wrap_angle

            e_o = wrap_angle(self.aim_angles() - self.eta[:, 3:])
        return e_p, e_o

    def aim_angles(self) -> FloatArray:
        """The VFO's aim orientation [0, θ_a, ψ_a] (N, 3), rad, recomputed from the logs.

        From the measured configuration, the reference (p_d logged in ``eta_d``, ṗ_d from the
        scenario's trajectory at ``t``), k_p, σ and the guards of the scenario (spec §4.1-4.2, §4.6;
        `velscale.sim.metrics.aim_angles`). It equals the VFO's own (θ_a, ψ_a) to rounding.
        """
        sc = self.scenario
        _, dp_d, _ = sc.trajectory.evaluate(np.asarray(self.t, dtype=np.float64))
        g = sc.vfo_gains
        return aim_angles(
            self.eta_meas,
            self.eta_d[:, :3],
            dp_d,
            k_p=g.k_p,
            sigma=sc.sigma,
            theta_max=g.theta_max,
            eps_h=g.eps_h,
        )

    @property
    def tau_norm(self) -> FloatArray:
        """‖τ_k‖ (N,), N and N m mixed as in the paper."""
        return np.asarray(np.linalg.norm(self.tau, axis=1))

    @property
    def tau_peak(self) -> float:
        """max_k ‖τ_k‖ (the paper's "maximal forces reached"), N."""
        return float(self.tau_norm.max()) if self.n else float("nan")

    def metrics(
        self, T1: float | None = None, T2: float | None = None, *, orientation: str = "tangent"
    ) -> Metrics:
        """J_p, J_o, J_τ of eq. 29-31 over [T1, T2] (defaults: T_start and the last sample), s.

        `orientation` is the reading of e_o in J_o: ``"tangent"`` (eq. 25-27, spec §7; the default)
        or ``"aim"`` (against the VFO's aim direction of h, `aim_angles`; an inferred reading).
        """
        lo = self.scenario.t_start if T1 is None else T1
        hi = float(self.t[-1]) if T2 is None else T2
        if orientation_reading(orientation) == "aim":
            return performance_indices(
                self.t, self.eta, self.eta_d, self.tau, lo, hi, eta_od=self.aim_angles()
            )
        return performance_indices(self.t, self.eta, self.eta_d, self.tau, lo, hi)

    def truncated(self, n: int, *, status: str, message: str) -> SimResult:
        """The first `n` samples as a new result with the given status."""
        arrays = {name: getattr(self, name)[:n] for name in ARRAYS}
        return SimResult(**arrays, scenario=self.scenario, status=status, message=message)

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the result to `path` (``.npz``; arrays plus JSON ``meta``), atomically; returns the path.

        A trajectory whose class is not a registered kind (`velscale.sim.register_trajectory`) is
        stored as its reference evaluated at the sample times (kind ``sampled``), so the file loads
        again in a process that does not have that class; the loaded scenario reproduces the same
        reference at those times.
        """
        dest = Path(path)
        scenario = self.scenario.to_dict()
        traj = self.scenario.trajectory
        if TRAJECTORY_KINDS.get(traj.kind) is not type(traj):
            from velscale.sim.spline_trajectories import SampledTrajectory

            scenario["trajectory"] = SampledTrajectory.of(traj, self.t).to_dict()
        meta = {
            "format": "velscale.SimResult",
            "format_version": FORMAT_VERSION,
            "velscale_version": __version__,
            "status": self.status,
            "message": self.message,
            "scenario": scenario,
            "units": {name: unit for name, (_, unit) in ARRAYS.items()},
        }
        # Any: numpy's stub checks the ** values against savez's allow_pickle flag (bool) as well
        payload: dict[str, Any] = {
            name: np.ascontiguousarray(getattr(self, name)) for name in ARRAYS
        }
        payload["meta"] = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
        with atomic_path(dest) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **payload)
        return dest

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimResult:
        """Read a result written by `save` (no pickle); the scenario is rebuilt and validated.

        Raises
        ------
        velscale.errors.ValidationError
            The file is not a readable velscale result (not an NPZ, pickled data, corrupt entries,
            missing or malformed ``meta`` fields, an array of the wrong shape or type); the message
            names the file and the entry.
        FileNotFoundError, IsADirectoryError, PermissionError
            The file cannot be opened.
        """
        where = os.fspath(path)
        with open(path, "rb") as fh:  # a missing or unreadable file is an OSError, as for open()
            magic = fh.read(4)
        warn_if_incomplete(path)  # a results folder whose run did not complete
        if magic not in (b"PK\x03\x04", b"PK\x05\x06"):
            raise ValidationError(f"{where}: not a velscale result (not an NPZ archive)")
        try:
            with np.load(path, allow_pickle=False) as data:
                if not isinstance(data, np.lib.npyio.NpzFile):
                    raise ValidationError(f"{where}: not a velscale result (a single .npy array)")
                if "meta" not in data.files:
                    raise ValidationError(f"{where}: not a velscale result (no 'meta' entry)")
                meta = _read_meta(data["meta"], where)
                missing = [name for name in ARRAYS if name not in data.files]
                if missing:
                    raise ValidationError(f"{where}: missing arrays {missing}")
                arrays = {name: _read_array(data, name, where) for name in ARRAYS}
        except (FileNotFoundError, IsADirectoryError, PermissionError):
            raise
        except ValidationError:
            raise
        except (zipfile.BadZipFile, ValueError, OSError, EOFError, KeyError, zlib.error) as exc:
            raise ValidationError(f"{where}: not a readable velscale result ({exc})") from exc
        n = arrays["t"].shape[0] if arrays["t"].ndim == 1 else -1
        for name, (tail, _) in ARRAYS.items():
            shape = arrays[name].shape
            if n < 0 or shape != (n, *tail):
                want = f"({', '.join(['N', *map(str, tail)])})" if tail else "(N,)"
                raise ValidationError(
                    f"{where}: {name} must have shape {want} with N = len(t) = {n}, got {shape}"
                )
        try:
            scenario = Scenario.from_dict(meta["scenario"])
        except ValidationError as exc:
            raise ValidationError(f"{where}: meta.scenario: {exc}") from exc
        return cls(**arrays, scenario=scenario, status=meta["status"], message=meta["message"])

    def summary(self) -> dict[str, Any]:
        """A JSON-friendly summary: scenario name, method, status, metrics over the usual windows, peaks."""
        sc = self.scenario
        out: dict[str, Any] = {
            "scenario": sc.name,
            "method": sc.method,
            "status": self.status,
            "n_samples": self.n,
            "t_end": float(self.t[-1]) if self.n else 0.0,
            "tau_peak": self.tau_peak,
        }
        if self.n >= 2 and self.t[-1] > sc.t_start:
            out["metrics"] = {
                f"{sc.t_start:g}_{float(self.t[-1]):g}": self.metrics().as_dict(),
            }
        act = self.active
        if act.any():
            nbs = self.nubar_s[act]
            out["max_abs_nubar_s"] = np.abs(nbs).max(axis=0).tolist()
            if act.sum() >= 2:
                rate = np.abs(np.diff(nbs, axis=0)) / self.dt[act][1:, None]
                out["max_abs_rate_nubar_s"] = rate.max(axis=0).tolist()
        return out


def _read_meta(raw: Any, where: str) -> dict[str, Any]:
    """The JSON ``meta`` entry as a dict with the keys `load` needs (ValidationError otherwise)."""
    try:
        meta = json.loads(bytes(np.asarray(raw, dtype=np.uint8)).decode("utf-8"))
    except (ValueError, TypeError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise ValidationError(f"{where}: meta is not UTF-8 JSON ({exc})") from exc
    if not isinstance(meta, dict) or meta.get("format") != "velscale.SimResult":
        raise ValidationError(f"{where}: not a velscale result")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ValidationError(
            f"{where}: format_version = {meta.get('format_version')!r} "
            f"is not supported (expected {FORMAT_VERSION})"
        )
    for key in ("status", "message"):
        if not isinstance(meta.get(key), str):
            got = "missing" if key not in meta else f"{meta[key]!r}"
            raise ValidationError(f"{where}: meta.{key} must be a string, got {got}")
    if not isinstance(meta.get("scenario"), dict):
        got = "missing" if "scenario" not in meta else type(meta["scenario"]).__name__
        raise ValidationError(f"{where}: meta.scenario must be a table, got {got}")
    return meta


def _read_array(data: Any, name: str, where: str) -> NDArray[Any]:
    """Entry `name` of the NPZ as a float64 (int64 for the masks) array."""
    arr = np.array(data[name])
    if name in _MASKS:
        if arr.dtype.kind not in "iu":
            raise ValidationError(f"{where}: {name} must hold integers, got dtype {arr.dtype}")
        return arr.astype(np.int64, copy=False)
    if arr.dtype.kind not in "fiu":
        raise ValidationError(f"{where}: {name} must hold numbers, got dtype {arr.dtype}")
    return arr.astype(np.float64, copy=False)
