r"""What a slow zone does to a closed-loop run: the ramp of u_s into the zone and the tracking after it.

A slow zone is a `Scenario.limit_schedule` entry that lowers the surge limit ν_1m at t_in (and, when a
later entry raises it again, is left at t_out); `velscale.sim.paper.paper_slow_zone` is the airship's
(issue 8 item 8). From an output above the new box the scaler ramps down toward it at the braking limit
a_decel (`velscale.scaling.VelocityScaler.set_limits`). `slow_zone_summary` measures, from the logs:

* the ramp: u_s at the last sample before the zone, the first sample from which u_s lies in the new box
  (the ramp's end), the slope Δu_s/τ_s while it ramps, its largest |Δu_s| against a_decel τ_s;
* the rules of issue 8 items 3 and 6 at every active sample, with the limits in force there
  (`velscale.sim.simulate.schedule_samples`): a step from p to n within τ_s is admissible iff
  p·n ≥ 0, |n| ≥ |p|: |n − p| ≤ a τ_s; p·n ≥ 0, |n| < |p|: |p − n| ≤ d τ_s; p·n < 0:
  |p|/d + |n|/a ≤ τ_s (a = a_max, d = a_decel), counted per axis; the amplitude box from the ramp's
  end on; sign changes of u_s from t_in on;
* the tracking: ‖e_p‖ (eq. 28) at t_in, its peak from t_in on, at t_out, and the time from which it
  stays below a bound to the end of the run ("tracking resumes").
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError

__all__ = [
    "RESUME_BOUND",
    "SlowZoneSummary",
    "admissible_steps",
    "limits_per_sample",
    "slow_zone_summary",
]

#: Default bound on ‖e_p‖ for "tracking resumes", m (10× the motion-capture noise σ of the airship).
RESUME_BOUND = 0.01
_TOL = 1e-9  # relative tolerance of the limit checks (float round-off reaches 1e-11)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SlowZoneSummary:
    """The measured features of one run through a slow zone (times in s, speeds in m/s).

    Attributes
    ----------
    t_in, t_out : float
        Zone entry (the first sample of the lowered limits) and exit (NaN: the zone lasts to the end).
    nu_out, nu_in : float
        ν_1m before and inside the zone, m/s.
    a_max, a_decel : float
        a_1m and the braking limit a_decel,1 inside the zone, m/s².
    u_s_entry : float
        u_s at the last sample before the zone, m/s.
    entry_step : float
        u_s(t_in) − u_s at the sample before, m/s (−a_decel τ_s on a ramp; a jump for saturation).
    ramp_end : float
        Time of the first zone sample from which u_s ≤ ν_1m,in (t_in when no ramp was needed; NaN
        when u_s never got there).
    ramp_duration : float
        ramp_end − t_in, s.
    ramp_slope : float
        Median of Δu_s/τ_s over the ramp's samples, m/s² (NaN without a ramp).
    ramp_max_rate_ratio : float
        max |Δu_s| / (a_decel τ_s) over the ramp (≤ 1: no jump; NaN without a ramp).
    rate_violations : dict of str to int
        Per axis u, p, q, r: active samples whose step breaks the admissible-step rule.
    amplitude_violations_in_zone : int
        Zone samples from ramp_end on with u_s outside [ν_1m,min, ν_1m,in].
    sign_changes : int
        Sign changes of u_s from t_in to the end of the run.
    time_at_zone_limit : float
        Time inside the zone with u_s = ν_1m,in (to 1e-9), s.
    e_entry, e_peak, e_exit : float
        ‖e_p‖ at t_in, its maximum from t_in on and at t_out, m.
    t_peak : float
        Time of e_peak, s.
    bound : float
        The bound of "tracking resumes", m.
    t_resume : float
        The first sample after the zone (after t_in when it lasts to the end) from which ‖e_p‖ < bound
        to the end of the run (NaN: it never does).
    resume_after_exit : float
        t_resume − t_out, s.
    """

    t_in: float
    t_out: float
    nu_out: float
    nu_in: float
    a_max: float
    a_decel: float
    u_s_entry: float
    entry_step: float
    ramp_end: float
    ramp_duration: float
    ramp_slope: float
    ramp_max_rate_ratio: float
    rate_violations: dict[str, int]
    amplitude_violations_in_zone: int
    sign_changes: int
    time_at_zone_limit: float
    e_entry: float
    e_peak: float
    t_peak: float
    e_exit: float
    bound: float
    t_resume: float
    resume_after_exit: float

    def to_dict(self) -> dict[str, Any]:
        """Plain data (NaN stays NaN; ``velscale experiment --slow-zone`` writes it as null)."""
        return asdict(self)


def admissible_steps(
    prev: FloatArray, new: FloatArray, a_max: FloatArray, a_decel: FloatArray, dt: FloatArray
) -> np.ndarray:
    """Per sample and axis: is the step prev → new within dt admissible (issue 8 item 3)?

    Parameters
    ----------
    prev, new : numpy.ndarray, shape (N, n)
        Outputs at consecutive samples [m/s, rad/s].
    a_max, a_decel : numpy.ndarray, shape (N, n)
        Rate limits while the magnitude grows / shrinks [m/s², rad/s²].
    dt : numpy.ndarray, shape (N,)
        Sampling intervals τ_s, s.

    Returns
    -------
    numpy.ndarray of bool, shape (N, n)
        True where the step keeps the rule to a relative 1e-9.
    """
    tau = dt[:, None]
    grow = np.abs(new) >= np.abs(prev)
    step = np.abs(new - prev)
    same = prev * new >= 0.0
    bound = np.where(grow, a_max, a_decel) * tau
    ok_same = step <= bound + _TOL * np.maximum(1.0, bound)
    # through zero: brake to 0 at a_decel, then accelerate at a_max (time, s)
    need = np.abs(prev) / a_decel + np.abs(new) / a_max
    ok_cross = need <= tau * (1.0 + _TOL) + _TOL
    return np.where(same, ok_same, ok_cross)


def _zone(sc: Any, t: FloatArray) -> tuple[int, int]:
    """Sample indices (k_in, k_out) of the first schedule entry that lowers ν_1m and of the next entry
    (k_out = N when there is none)."""
    from velscale.sim.simulate import schedule_samples

    prev = float(sc.limits.nu_max[0])
    entries = sorted((k, lim) for k, lims in schedule_samples(sc, t).items() for lim in lims[-1:])
    for j, (k, lim) in enumerate(entries):
        if float(lim.nu_max[0]) < prev:
            k_out = entries[j + 1][0] if j + 1 < len(entries) else t.size
            return k, k_out
        prev = float(lim.nu_max[0])
    raise ValidationError(
        f"scenario {sc.name!r} has no slow zone: no limit_schedule entry lowers nu_max[0] "
        f"(u, m/s) below the limits before it"
    )


def limits_per_sample(
    sc: Any, t: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(nu_max, nu_min, a_max, a_decel), each (N, 4): the limits in force at every sample."""
    from velscale.sim.simulate import schedule_samples

    n = t.size
    rows = np.empty((4, n, 4))
    cur = sc.limits
    changes = schedule_samples(sc, t)
    bounds = sorted({0, *changes, n})
    for k0, k1 in itertools.pairwise(bounds):
        for lim in changes.get(k0, ()):
            cur = lim
        for i, field in enumerate((cur.nu_max, cur.nu_min, cur.a_max, cur.a_decel)):
            rows[i, k0:k1] = field
    return rows[0], rows[1], rows[2], rows[3]


def slow_zone_summary(result: Any, *, bound: float = RESUME_BOUND) -> SlowZoneSummary:
    """Measure the ramp into the slow zone, the limits at every sample and the tracking (module doc).

    Parameters
    ----------
    result : velscale.sim.SimResult
        A run of a scenario whose limit schedule lowers ν_1m (e.g. `paper_slow_zone`).
    bound : float
        ‖e_p‖ bound of "tracking resumes", m, > 0.

    Returns
    -------
    SlowZoneSummary

    Raises
    ------
    velscale.errors.ValidationError
        No schedule entry lowers ν_1m, the zone starts before T_start, or a bad `bound`.
    """
    if not (isinstance(bound, int | float) and math.isfinite(bound) and bound > 0):
        raise ValidationError(f"bound = {bound!r} must be finite and > 0 (m)")
    sc = result.scenario
    t, u_all = result.t, result.nubar_s
    n = t.size
    k_in, k_out = _zone(sc, t)
    active = np.flatnonzero(t >= sc.t_start)
    if active.size == 0 or k_in <= active[0]:
        raise ValidationError(
            f"the slow zone starts at t = {float(t[min(k_in, n - 1)])} s, not after "
            f"T_start = {sc.t_start} s: nothing to ramp from"
        )
    nu_max, nu_min, a_max, a_decel = limits_per_sample(sc, t)
    u = u_all[:, 0]
    nu_in = float(nu_max[k_in, 0])
    dt = result.dt
    # the rules at every active sample after the first (whose memory is the start's, spec §3)
    k = np.arange(active[0] + 1, n)
    ok = admissible_steps(u_all[k - 1], u_all[k], a_max[k], a_decel[k], dt[k])
    viol = {name: int((~ok[:, i]).sum()) for i, name in enumerate(("u", "p", "q", "r"))}
    zone = np.arange(k_in, k_out)
    tol = _TOL * max(1.0, nu_in)
    inside = (u[zone] <= nu_in + tol) & (u[zone] >= nu_min[zone, 0] - tol)
    outside = np.flatnonzero(~inside)
    # the ramp ends at the first sample after the last one outside the box
    k_end = int(zone[outside[-1]] + 1) if outside.size else k_in
    if k_end >= k_out:
        ramp_end = float("nan")
        amp_viol = 0
    else:
        ramp_end = float(t[k_end])
        amp_viol = int((~inside[k_end - k_in :]).sum())
    d_zone = float(a_decel[k_in, 0])
    slope = ratio = float("nan")
    if k_end > k_in and k_end < k_out:
        r = np.arange(k_in, k_end + 1)
        du = u[r] - u[r - 1]
        slope = float(np.median(du[:-1] / dt[r[:-1]]))  # the last step may end short of the box
        ratio = float(np.max(np.abs(du) / (d_zone * dt[r])))
    after = u[k_in:]
    signs = np.sign(after[after != 0.0])
    flips = int(np.count_nonzero(np.diff(signs))) if signs.size > 1 else 0
    at_limit = np.abs(u[zone] - nu_in) <= tol
    e = np.linalg.norm(result.errors()[0], axis=1)
    tail = e[k_in:]
    j_peak = int(np.argmax(tail)) + k_in
    k_from = k_out if k_out < n else k_in
    above = np.flatnonzero(e[k_from:] >= bound)
    if above.size == 0:
        k_res = k_from
    elif above[-1] + k_from + 1 < n:
        k_res = int(above[-1] + k_from + 1)
    else:
        k_res = -1
    t_out = float(t[k_out]) if k_out < n else float("nan")
    t_res = float(t[k_res]) if k_res >= 0 else float("nan")
    return SlowZoneSummary(
        t_in=float(t[k_in]),
        t_out=t_out,
        nu_out=float(nu_max[k_in - 1, 0]),
        nu_in=nu_in,
        a_max=float(a_max[k_in, 0]),
        a_decel=d_zone,
        u_s_entry=float(u[k_in - 1]),
        entry_step=float(u[k_in] - u[k_in - 1]),
        ramp_end=ramp_end,
        ramp_duration=ramp_end - float(t[k_in]),
        ramp_slope=slope,
        ramp_max_rate_ratio=ratio,
        rate_violations=viol,
        amplitude_violations_in_zone=amp_viol,
        sign_changes=flips,
        time_at_zone_limit=float(np.sum(dt[zone][at_limit])),
        e_entry=float(e[k_in]),
        e_peak=float(e[j_peak]),
        t_peak=float(t[j_peak]),
        e_exit=float(e[k_out]) if k_out < n else float("nan"),
        bound=float(bound),
        t_resume=t_res,
        resume_after_exit=t_res - t_out,
    )
