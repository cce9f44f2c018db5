"""Analysis of closed-loop runs: the numbers behind the paper's Fig. 6 discussion (§5).

The paper describes the airship experiment in words: at the start u_s ramps at the acceleration limit
a_1m up to the speed limit ν_1m, cruises there while the position error is large, then converges; the
rate limits (10) bound the noise that the high-gain observer amplifies. `experiment_summary` turns those
statements into measured numbers on any run (simulated or logged):

- ``ramp_slope``: least-squares slope of u_s while it rises from 10 % to 90 % of ν_1m, m/s²;
- ``time_at_limit``: time with |u_s| within 0.5 % of ν_1m, s;
- ``max_rate``: max_k |ν_is,k − ν_is,k−1| / τ_s,k per axis over the samples at or after T_start
  (compare with a_im, eq. 12-13). The step into the first active sample is measured from
  ``start_memory``, the scaler's previous output there: 0 for a zero start (and for saturation, which
  has no memory: the last applied command was 0), clip(ν̂, D_ν) for a bumpless start (spec §3);
- ``start_rate``: that first step's |ν_is − memory_i| / τ_s per axis (saturation's jump at T_start,
  spec §8.1);
- ``rate_violations``: samples where that ratio exceeds a_im (by more than 1e-9 relative);
- ``hf_rms_nu_s`` / ``hf_rms_tau``: RMS of the high-frequency part (signal minus its centred moving
  average over ``hf_window`` seconds) of ν̄_s and τ per axis — the noise level;
- ``max_abs_tau_u``: max |τ_u| after T_start, N.

These are pure functions of arrays; they never read files or clocks.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from velscale._validate import finite_array, finite_scalar, positive_vector
from velscale.errors import ValidationError

FloatArray = NDArray[np.float64]

AXES4 = ("u", "p", "q", "r")
AXES6 = ("u", "v", "w", "p", "q", "r")


@dataclass(frozen=True, slots=True, kw_only=True)
class ExperimentSummary:
    """Measured features of a run (see the module docstring for definitions and units)."""

    ramp_slope: float
    ramp_start: float
    ramp_end: float
    time_at_limit: float
    max_rate: tuple[float, ...]  # (4,): u, p, q, r
    start_rate: tuple[float, ...]  # (4,)
    rate_limit: tuple[float, ...]  # (4,)
    rate_violations: tuple[int, ...]  # (4,)
    hf_rms_nu_s: tuple[float, ...]  # (4,)
    hf_rms_tau: tuple[float, ...]  # (6,): the six force/torque components
    max_abs_tau_u: float

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict; per-axis tuples become dicts keyed by axis name."""
        out: dict[str, Any] = {}
        for key, value in asdict(self).items():
            if isinstance(value, tuple):
                names = AXES4 if len(value) == 4 else AXES6
                out[key] = dict(zip(names, value, strict=True))
            else:
                out[key] = value
        return out


def moving_average(x: ArrayLike, n: int) -> FloatArray:
    """Centred moving average of `x` (N, ...) along axis 0 over `n` samples (edges use fewer samples).

    Parameters
    ----------
    x : array_like, shape (N, ...)
        Signal, time-major.
    n : int
        Window length in samples (>= 1).
    """
    a = np.asarray(x, dtype=np.float64)
    if n <= 1 or a.shape[0] == 0:
        return a.copy()
    c = np.cumsum(np.concatenate([np.zeros((1, *a.shape[1:])), a]), axis=0)
    idx = np.arange(a.shape[0])
    lo = np.clip(idx - n // 2, 0, a.shape[0])
    hi = np.clip(idx + (n - n // 2), 0, a.shape[0])
    counts = (hi - lo).reshape((-1,) + (1,) * (a.ndim - 1))
    return (c[hi] - c[lo]) / counts


def ramp_slope(t: FloatArray, u: FloatArray, limit: float) -> tuple[float, float, float]:
    """Slope of the first rise of `u` from 10 % to 90 % of `limit`; (slope, t_start, t_end).

    Returns NaNs when `u` never reaches 90 % of the limit.
    """
    above10 = np.flatnonzero(u >= 0.1 * limit)
    if above10.size == 0:
        return float("nan"), float("nan"), float("nan")
    i0 = int(above10[0])
    above90 = np.flatnonzero(u[i0:] >= 0.9 * limit)
    if above90.size == 0:
        return float("nan"), float("nan"), float("nan")
    i1 = i0 + int(above90[0])
    if i1 - i0 < 2:
        return float("nan"), float(t[i0]), float(t[i1])
    slope = float(np.polyfit(t[i0 : i1 + 1], u[i0 : i1 + 1], 1)[0])
    return slope, float(t[i0]), float(t[i1])


def experiment_summary(
    t: ArrayLike,
    nubar_s: ArrayLike,
    tau: ArrayLike,
    *,
    nu_max: ArrayLike,
    a_max: ArrayLike,
    t_start: float,
    start_memory: ArrayLike | None = None,
    hf_window: float = 0.5,
) -> ExperimentSummary:
    """Measure the Fig. 6 features of a run.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, strictly increasing, s.
    nubar_s : array_like, shape (N, 4)
        Scaled commanded velocities [u, p, q, r], m/s and rad/s.
    tau : array_like, shape (N, 6)
        Commanded generalised forces, N and N·m.
    nu_max, a_max : array_like, shape (4,) or scalar
        Amplitude limits ν_im (eq. 9) and rate limits a_im (eq. 10).
    t_start : float
        End of the dormant phase T_start, s; only samples at or after it are analysed.
    start_memory : array_like, shape (4,), optional
        The scaler's previous output at the first active sample (default zeros), m/s and rad/s.
    hf_window : float
        Width of the moving average whose residual is the high-frequency part, s.

    Returns
    -------
    ExperimentSummary
    """
    tt = finite_array("t", t, shape=(None,), unit="s")
    s = finite_array("nubar_s", nubar_s, shape=(tt.shape[0], 4))
    f = finite_array("tau", tau, shape=(tt.shape[0], 6))
    vm = positive_vector("nu_max", nu_max, size=4)
    am = positive_vector("a_max", a_max, size=4)
    t0 = finite_scalar("t_start", t_start, unit="s", nonnegative=True)
    win = finite_scalar("hf_window", hf_window, unit="s", positive=True)
    if tt.shape[0] < 3:
        raise ValidationError(f"t must hold at least 3 samples, got {tt.shape[0]}")
    dts = np.diff(tt)
    if np.any(dts <= 0.0):
        k = int(np.flatnonzero(dts <= 0.0)[0]) + 1
        raise ValidationError(
            f"t[{k}] = {float(tt[k])!r} must be greater than t[{k - 1}] = {float(tt[k - 1])!r} (s)"
        )
    active = tt >= t0 - 1e-12
    k0 = int(np.argmax(active)) if active.any() else tt.shape[0]
    ta, sa, fa = tt[k0:], s[k0:], f[k0:]
    if ta.shape[0] < 3:
        raise ValidationError(f"fewer than 3 samples after t_start = {t0} s")

    slope, r0, r1 = ramp_slope(ta, sa[:, 0], float(vm[0]))
    at_limit = np.abs(sa[:, 0]) >= 0.995 * vm[0]
    dt_a = np.diff(ta)
    time_at_limit = float(np.sum(dt_a[at_limit[1:]]))

    # rates over the measured intervals (eq. 12-13); the first one from the scaler's memory at T_start
    mem = (
        np.zeros(4)
        if start_memory is None
        else finite_array("start_memory", start_memory, shape=(4,))
    )
    dt0 = float(tt[k0] - tt[k0 - 1]) if k0 > 0 else float(np.median(dt_a))
    start_rate = np.abs(sa[0] - mem) / dt0
    rates = np.vstack([start_rate, np.abs(np.diff(sa, axis=0)) / dt_a[:, None]])
    max_rate = rates.max(axis=0)
    violations = (rates > am * (1.0 + 1e-9) + 1e-12).sum(axis=0)

    n_win = max(round(win / float(np.median(dt_a))), 1)
    hf_s = sa - moving_average(sa, n_win)
    hf_f = fa - moving_average(fa, n_win)
    rms_s = np.sqrt(np.mean(hf_s**2, axis=0))
    rms_f = np.sqrt(np.mean(hf_f**2, axis=0))
    return ExperimentSummary(
        ramp_slope=slope,
        ramp_start=r0,
        ramp_end=r1,
        time_at_limit=time_at_limit,
        max_rate=tuple(float(v) for v in max_rate),
        start_rate=tuple(float(v) for v in start_rate),
        rate_limit=tuple(float(v) for v in am),
        rate_violations=tuple(int(v) for v in violations),
        hf_rms_nu_s=tuple(float(v) for v in rms_s),
        hf_rms_tau=tuple(float(v) for v in rms_f),
        max_abs_tau_u=float(np.max(np.abs(fa[:, 0]))),
    )
