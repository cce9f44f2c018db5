"""Figures of the simulation study: a Fig. 4-like run overview and the Table 1 method comparison.

`plot_run` draws, for one `velscale.sim.SimResult`, what the paper's Fig. 4 shows for method I:
position and orientation errors (eq. 28), commanded vs scaled velocities (ν̄_c dashed, ν̄_s solid, the
limits ±ν_im dotted) and the forces and torques τ. `plot_comparison` overlays several runs (methods
I, II, saturation): ‖e_p‖, ‖e_o‖, u_s and ‖τ‖, with a zoom on the start-up peak at T_start.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from velscale.plots._style import (
    COMPONENT_COLORS,
    METHOD_COLORS,
    METHOD_LABELS,
    figure,
    finish,
    style,
)
from velscale.plots._style import mark_start as _mark

__all__ = ["plot_comparison", "plot_run"]


def _lines(ax: Any, t: Any, y: Any, labels: tuple[str, ...], **kw: Any) -> None:
    for i, lab in enumerate(labels):
        ax.plot(t, y[:, i], color=COMPONENT_COLORS[i], label=lab, **kw)


def _off_scale(ax: Any, y: Any, lim: float, unit: str) -> None:
    big = float(np.nanmax(np.abs(y))) if np.size(y) else 0.0
    if big > lim:
        ax.text(
            0.01,
            0.02,
            f"commanded up to {big:.3g} {unit} (off scale)",
            transform=ax.transAxes,
            fontsize=6.5,
            color="0.3",
        )


def plot_run(result: Any, path: str | os.PathLike[str], *, title: str | None = None) -> None:
    """Write a Fig. 4-like overview of one run to `path` (PNG, PDF or SVG by suffix).

    Panels: e_p = [e_x, e_y, e_z] (m); e_o = [e_φ, e_θ, e_ψ] (rad, wrapped); u_c vs u_s (m/s);
    p, q, r commanded vs scaled (rad/s); forces τ_u, τ_v, τ_w (N); torques τ_p, τ_q, τ_r (N m).
    """
    with style():
        _plot_run(result, path, title)


def _plot_run(result: Any, path: str | os.PathLike[str], title: str | None) -> None:
    r = result
    sc = r.scenario
    t = r.t
    e_p, e_o = r.errors()
    fig, ax = figure(3, 2, height=6.6)
    a = ax[0, 0]
    _lines(a, t, e_p, ("$e_x$", "$e_y$", "$e_z$"))
    a.set_ylabel("position error [m]")
    a = ax[0, 1]
    _lines(a, t, e_o, (r"$e_\phi$", r"$e_\theta$", r"$e_\psi$"))
    a.set_ylabel("orientation error [rad]")
    # velocities: commanded dashed (clipped view), scaled solid, limits dotted
    nu_max = sc.limits.nu_max
    a = ax[1, 0]
    a.plot(
        t,
        r.nubar_c[:, 0],
        color=COMPONENT_COLORS[0],
        linestyle="--",
        linewidth=0.8,
        alpha=0.6,
        label="$u_c$",
    )
    a.plot(t, r.nubar_s[:, 0], color=COMPONENT_COLORS[0], label="$u_s$")
    for s in (1, -1):
        a.axhline(s * nu_max[0], color="0.3", linestyle=":", linewidth=0.7)
    a.set_ylim(-1.6 * nu_max[0], 1.6 * nu_max[0])
    _off_scale(a, r.nubar_c[:, 0], 1.6 * nu_max[0], "m/s")
    a.set_ylabel("surge velocity [m/s]")
    a = ax[1, 1]
    names = ("p", "q", "r")
    for i in range(3):
        col = COMPONENT_COLORS[i + 1]
        a.plot(
            t,
            r.nubar_c[:, i + 1],
            color=col,
            linestyle="--",
            linewidth=0.8,
            alpha=0.6,
            label=f"${names[i]}_c$",
        )
        a.plot(t, r.nubar_s[:, i + 1], color=col, label=f"${names[i]}_s$")
    m = float(nu_max[1:].max())
    for s in (1, -1):
        a.axhline(s * m, color="0.3", linestyle=":", linewidth=0.7)
    a.set_ylim(-1.6 * m, 1.6 * m)
    _off_scale(a, r.nubar_c[:, 1:], 1.6 * m, "rad/s")
    a.set_ylabel("angular velocities [rad/s]")
    a = ax[2, 0]
    _lines(a, t, r.tau[:, :3], (r"$\tau_u$", r"$\tau_v$", r"$\tau_w$"))
    a.set_ylabel("forces [N]")
    a = ax[2, 1]
    _lines(a, t, r.tau[:, 3:], (r"$\tau_p$", r"$\tau_q$", r"$\tau_r$"))
    a.set_ylabel("torques [N m]")
    for a in ax.flat:
        _mark(a, sc.t_start)
        a.legend(loc="upper right", ncol=3, frameon=False, handlelength=1.6, columnspacing=0.8)
        a.set_xlim(float(t[0]), float(t[-1]))
    for a in ax[-1]:
        a.set_xlabel("t [s]")
    fig.suptitle(
        title
        or f"{sc.name}: scaling {METHOD_LABELS.get(sc.method, sc.method)} "
        f"(dashed: commanded, solid: scaled; dotted: limits, T_start = {sc.t_start:g} s)",
        fontsize=9,
    )
    fig.subplots_adjust(left=0.085, right=0.985, bottom=0.075, top=0.93, wspace=0.28, hspace=0.12)
    finish(fig, path)


def plot_comparison(
    results: Mapping[str, Any], path: str | os.PathLike[str], *, title: str | None = None
) -> None:
    """Overlay runs of several methods (e.g. Table 1's I, II, saturation) and write to `path`.

    Panels: ‖e_p‖ (m, log scale), ‖e_o‖ (rad, log scale), u_s (m/s) and ‖τ‖ (N, log scale), plus a
    zoom on ‖τ‖ around T_start where saturation's start-up peak shows.
    """
    if not results:
        raise ValueError("results must not be empty")
    with style():
        _plot_comparison(results, path, title)


def _plot_comparison(
    results: Mapping[str, Any], path: str | os.PathLike[str], title: str | None
) -> None:
    first = next(iter(results.values()))
    t_start = first.scenario.t_start
    fig, ax = figure(2, 2, height=5.4)
    for name, r in results.items():
        col = METHOD_COLORS.get(name, None)
        lab = METHOD_LABELS.get(name, name)
        e_p, e_o = r.errors()
        ax[0, 0].semilogy(r.t, np.linalg.norm(e_p, axis=1), color=col, label=lab)
        ax[0, 1].semilogy(r.t, np.linalg.norm(e_o, axis=1), color=col, label=lab)
        ax[1, 0].plot(r.t, r.nubar_s[:, 0], color=col, label=lab)
        ax[1, 1].plot(r.t, r.tau_norm, color=col, label=f"{lab} (peak {r.tau_peak:.3g})")
    ax[0, 0].set_ylabel(r"$\|e_p\|$ [m]")
    ax[0, 1].set_ylabel(r"$\|e_o\|$ [rad]")
    ax[1, 0].set_ylabel(r"$u_s$ [m/s]")
    ax[1, 1].set_ylabel(r"$\|\tau\|$ [N, N m]")
    t_end = float(first.t[-1])
    for a in ax.flat:
        _mark(a, t_start)
        a.set_xlim(0.0, t_end)
    for a in (ax[0, 0], ax[0, 1], ax[1, 0]):
        a.legend(loc="best", frameon=False)
    ax[1, 1].legend(loc="lower right", frameon=False)
    for a in ax[-1]:
        a.set_xlabel("t [s]")
    # ||tau||: a robust linear range (the 99th percentile), the start-up peaks in a zoom
    robust = max(float(np.percentile(r.tau_norm, 99.0)) for r in results.values())
    top = max(robust, 1e-9) * 1.5
    ax[1, 1].set_ylim(0.0, top)
    ins = ax[1, 1].inset_axes((0.50, 0.50, 0.47, 0.47))
    peak = 0.0
    for name, r in results.items():
        sel = (r.t >= t_start - 0.3) & (r.t <= t_start + 2.5)
        ins.plot(r.t[sel], r.tau_norm[sel], color=METHOD_COLORS.get(name, None), linewidth=0.8)
        peak = max(peak, r.tau_peak)
    ins.set_title(r"start-up, full range of $\|\tau\|$", fontsize=6.5, pad=2)
    ins.tick_params(labelsize=6)
    ins.grid(alpha=0.3, linewidth=0.4)
    if peak > top:
        ax[1, 1].annotate(
            f"peak {peak:.3g} (see zoom)",
            xy=(t_start, top),
            xytext=(t_start + 1.5, 0.9 * top),
            fontsize=6.5,
            arrowprops={"arrowstyle": "->", "linewidth": 0.6},
        )
    fig.suptitle(title or "Scaling methods compared (paper Table 1)", fontsize=9)
    fig.subplots_adjust(left=0.085, right=0.985, bottom=0.075, top=0.93, wspace=0.28, hspace=0.12)
    finish(fig, path)
