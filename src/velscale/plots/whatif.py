"""The what-if figure of a flight log: per axis the logged command, the scaled output, the limits.

One row per commanded axis: the command the block saw (grey), the scaled output (colour), the box
[nu_min, nu_max] (dotted; −ν_m and ν_m unless asymmetric), shaded where a limit acted, and a mark at
every restart after a gap. A right column shows |Δν/τ_s| before and after against a_m (dotted) and
a_decel (dashed, where it differs). Long logs are thinned to at most `MAX_POINTS` per line for
drawing only (the report's numbers use every sample).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from velscale.plots._style import COMPONENT_COLORS, figure, finish, style

__all__ = ["save_whatif_figure"]

MAX_POINTS = 20000


def save_whatif_figure(path: str | os.PathLike[str], spec: Any, w: Any, title: str = "") -> None:
    """Draw the what-if figure of `w` (a `velscale.logs.whatif.WhatIf`) for `spec` and save it."""
    k = len(spec.axes)
    n = w.t.shape[0]
    stride = max(1, n // MAX_POINTS)
    sl = slice(None, None, stride)
    t = w.t[sl]
    prev_c = np.vstack([w.initial[None, :], w.command[:-1]])
    prev_s = np.vstack([w.initial[None, :], w.nu_s[:-1]])
    with np.errstate(invalid="ignore", divide="ignore"):
        rate_c = np.abs(w.command - prev_c) / w.dt[:, None]
        rate_s = np.abs(w.nu_s - prev_s) / w.dt[:, None]
    with style():
        fig, axes = figure(k, 2, width=8.0, height=1.7 * k + 0.8)
        for i in range(k):
            ax, axr = axes[i, 0], axes[i, 1]
            color = COMPONENT_COLORS[i % len(COMPONENT_COLORS)]
            lim, alim = float(spec.nu_max[i]), float(spec.a_max[i])
            low, dlim = float(spec.lower[i]), float(spec.decel[i])
            ax.plot(t, w.command[sl, i], color="0.6", linewidth=0.8, label="logged")
            ax.plot(t, w.nu_s[sl, i], color=color, label="scaled")
            for s in (low, lim):
                ax.axhline(s, color="0.3", linestyle=":", linewidth=0.7)
            limited = ((w.amp_mask[sl] >> i) & 1) | ((w.rate_mask[sl] >> i) & 1)
            if limited.any():
                ax.fill_between(
                    t,
                    0,
                    1,
                    where=limited.astype(bool),
                    transform=ax.get_xaxis_transform(),
                    color=color,
                    alpha=0.12,
                    linewidth=0,
                    step="pre",
                )
            for r in w.restarts:
                ax.axvline(r["t_after"], color="k", linewidth=0.6, linestyle="--")
            ax.set_ylabel(f"{spec.axes[i]} [{spec.units[i]}]")
            axr.plot(t, rate_c[sl, i], color="0.6", linewidth=0.8, label="logged")
            axr.plot(t, rate_s[sl, i], color=color, label="scaled")
            axr.axhline(alim, color="0.3", linestyle=":", linewidth=0.7)
            if dlim != alim:
                axr.axhline(dlim, color="0.3", linestyle="--", linewidth=0.7)
            axr.set_yscale("symlog", linthresh=max(min(alim, dlim), 1e-12))
            axr.set_ylabel(f"|Δ/τ| [{spec.units[i]}/s]")
            if i == 0:
                ax.legend(loc="upper right", ncol=2)
                ax.set_title(title or "logged vs scaled (shaded: a limit acted)")
                axr.set_title("rate |Δν/τ_s| (dotted: a_max, dashed: a_decel)")
        axes[-1, 0].set_xlabel("t [s]")
        axes[-1, 1].set_xlabel("t [s]")
        fig.tight_layout()
        finish(fig, path)
