"""The slow-zone figure: u_c, u_s and the surge limit over time with the zone marked, and ‖e_p‖.

`plot_slow_zone` draws one run of a scenario whose limit schedule lowers ν_1m
(`velscale.sim.paper.paper_slow_zone`, issue 8 item 8) with the features measured by
`velscale.sim.slow_zone.slow_zone_summary`: the whole run's surge velocity (commanded dashed, scaled
solid, the limit in force dotted, the zone shaded); two zooms, on the ramp into the zone (with the line
of slope −a_decel from the last output before it) and on the exit; and the position error ‖e_p‖ with the
bound of "tracking resumes" and the time it does.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from velscale.plots._style import COMPONENT_COLORS, METHOD_LABELS, finish, mark_start, style

__all__ = ["plot_slow_zone"]

_ZONE: dict[str, Any] = {"color": "#E69F00", "alpha": 0.13, "linewidth": 0, "zorder": 0}


def plot_slow_zone(
    result: Any,
    path: str | os.PathLike[str],
    *,
    summary: Any = None,
    title: str | None = None,
) -> None:
    """Write the slow-zone figure of one run to `path` (PNG, PDF or SVG by suffix).

    Parameters
    ----------
    result : velscale.sim.SimResult
        A run through a slow zone.
    path : str or os.PathLike
        Output file (written atomically).
    summary : velscale.sim.slow_zone.SlowZoneSummary, optional
        The run's features; computed with the default bound when not given.
    title : str, optional
        Figure title.
    """
    if summary is None:
        from velscale.sim.slow_zone import slow_zone_summary

        summary = slow_zone_summary(result)
    with style():
        _plot(result, path, summary, title)


def _limit_line(result: Any) -> Any:
    """ν_1m in force at every sample (m/s)."""
    from velscale.sim.slow_zone import limits_per_sample

    return limits_per_sample(result.scenario, result.t)[0][:, 0]


def _zone(ax: Any, z: Any, t_end: float) -> None:
    ax.axvspan(z.t_in, z.t_out if math.isfinite(z.t_out) else t_end, **_ZONE)


def _surge(ax: Any, t: Any, u_c: Any, u_s: Any, limit: Any, *, markers: bool = False) -> None:
    col = COMPONENT_COLORS[0]
    ax.plot(t, u_c, color=col, linestyle="--", linewidth=0.8, alpha=0.6, label="$u_c$")
    ax.plot(t, u_s, color=col, label="$u_s$", marker="." if markers else None, markersize=2.0)
    ax.plot(t, limit, color="0.2", linestyle=":", linewidth=0.9, label=r"$\nu_{1m}$")


def _plot(result: Any, path: str | os.PathLike[str], z: Any, title: str | None) -> None:
    r = result
    sc = r.scenario
    t = r.t
    t_end = float(t[-1])
    u_c, u_s = r.nubar_c[:, 0], r.nubar_s[:, 0]
    limit = _limit_line(r)
    e = np.linalg.norm(r.errors()[0], axis=1)

    fig = Figure(figsize=(7.2, 7.4))
    gs = fig.add_gridspec(3, 2, height_ratios=(1.0, 0.9, 1.0))
    ax_u = fig.add_subplot(gs[0, :])
    ax_in = fig.add_subplot(gs[1, 0])
    ax_out = fig.add_subplot(gs[1, 1])
    ax_e = fig.add_subplot(gs[2, :], sharex=ax_u)

    # the whole run
    _surge(ax_u, t, u_c, u_s, limit)
    top = 1.4 * z.nu_out
    ax_u.set_ylim(-0.1 * z.nu_out, top)
    if float(np.nanmax(u_c)) > top:
        ax_u.text(
            0.01,
            0.03,
            f"u_c up to {float(np.nanmax(u_c)):.3g} m/s (off scale)",
            transform=ax_u.transAxes,
            fontsize=6.5,
            color="0.3",
        )
    ax_u.set_ylabel("surge velocity [m/s]")
    ax_u.legend(loc="upper right", ncol=3, frameon=False)
    ax_u.text(
        0.5 * (z.t_in + (z.t_out if math.isfinite(z.t_out) else t_end)),
        0.02 * z.nu_out,
        "slow zone:\n" + r"$\nu_{1m}$" + f" = {z.nu_in:g} m/s",
        ha="center",
        va="bottom",
        fontsize=7.5,
        color="#A05A00",
    )

    # zoom on the ramp into the zone
    t_ramp = z.ramp_end if math.isfinite(z.ramp_end) else z.t_in
    lo, hi = z.t_in - 0.4, max(t_ramp, z.t_in) + 0.8
    w = (t >= lo) & (t <= hi)
    _surge(ax_in, t[w], u_c[w], u_s[w], limit[w], markers=True)
    if math.isfinite(z.ramp_slope):
        tt = np.array([z.t_in, t_ramp])
        ax_in.plot(
            tt,
            z.u_s_entry - z.a_decel * (tt - tt[0]),
            color="#D55E00",
            linewidth=0.9,
            linestyle=(0, (3, 3)),
            zorder=5,
            label=r"slope $-a_{decel}$",
        )
        ax_in.text(
            0.98,
            0.97,
            f"ramp {z.ramp_duration:.2f} s at {z.ramp_slope:.4f} m/s²\n"
            f"max |Δu_s| / (a_decel τ_s) = {z.ramp_max_rate_ratio:.6f}",
            transform=ax_in.transAxes,
            ha="right",
            va="top",
            fontsize=6.5,
        )
    else:
        ax_in.text(
            0.98,
            0.97,
            f"no ramp: u_s steps by {z.entry_step:+.3g} m/s",
            transform=ax_in.transAxes,
            ha="right",
            va="top",
            fontsize=6.5,
        )
    ax_in.axvspan(z.t_in, hi, **_ZONE)
    ax_in.set_xlim(lo, hi)
    band = max(z.u_s_entry - z.nu_in, 0.01)
    ax_in.set_ylim(z.nu_in - 1.0 * band, z.u_s_entry + 1.0 * band)
    ax_in.set_ylabel("u [m/s]")
    ax_in.set_xlabel("t [s] (zone entry)")
    ax_in.legend(loc="lower left", frameon=False, fontsize=6.5)

    # zoom on the exit
    if math.isfinite(z.t_out):
        lo2, hi2 = z.t_out - 0.6, z.t_out + 2.4
        w2 = (t >= lo2) & (t <= hi2)
        _surge(ax_out, t[w2], u_c[w2], u_s[w2], limit[w2], markers=True)
        ax_out.axvspan(lo2, z.t_out, **_ZONE)
        ax_out.set_xlim(lo2, hi2)
        ax_out.set_xlabel("t [s] (zone exit)")
        rated = sc.method not in ("saturation", "none")
        words = f"speeds up at a_max = {z.a_max:g} m/s²" if rated else "no rate limit"
        ax_out.text(0.02, 0.97, words, transform=ax_out.transAxes, va="top", fontsize=6.5)
    else:
        ax_out.set_visible(False)

    # tracking
    ax_e.semilogy(t, np.maximum(e, 1e-5), color=COMPONENT_COLORS[1], label=r"$\|e_p\|$")
    ax_e.axhline(z.bound, color="0.2", linestyle=":", linewidth=0.9, label=f"bound {z.bound:g} m")
    if math.isfinite(z.t_resume):
        ax_e.axvline(z.t_resume, color="0.3", linewidth=0.8, linestyle="--")
        after = (
            "" if not math.isfinite(z.t_out) else f",\n{z.resume_after_exit:.1f} s after the exit"
        )
        ax_e.text(
            z.t_resume + 0.4,
            3.0 * z.bound,
            f"tracking resumes\nat {z.t_resume:.1f} s{after}",
            fontsize=7,
            va="bottom",
        )
    ax_e.plot(
        [z.t_peak],
        [z.e_peak],
        marker="v",
        color="0.3",
        markersize=4,
        linestyle="none",
        label=f"peak {z.e_peak:.3f} m",
    )
    ax_e.set_ylim(1e-4, 5.0 * max(float(np.nanmax(e)), z.bound))
    ax_e.set_ylabel("position error [m]")
    ax_e.set_xlabel("t [s]")
    ax_e.legend(loc="upper right", ncol=3, frameon=False)

    for a in (ax_u, ax_e):
        _zone(a, z, t_end)
        mark_start(a, sc.t_start)
    ax_u.set_xlim(float(t[0]), t_end)
    fig.suptitle(
        title
        or f"{sc.name}, {METHOD_LABELS.get(sc.method, sc.method)} (dashed: commanded, "
        f"solid: scaled, dotted: limit in force, shaded: the zone)",
        fontsize=9,
    )
    fig.subplots_adjust(left=0.09, right=0.985, bottom=0.065, top=0.94, wspace=0.25, hspace=0.42)
    finish(fig, path)
