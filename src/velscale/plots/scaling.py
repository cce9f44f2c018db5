"""Figures of the scaling block: the paper's Fig. 3, the 2-D geometry of methods I and II.

Only this package imports matplotlib. The geometry is computed with the real laws
(`velscale.scaling.scale_method_one` / `scale_method_two`) on 4-vectors [u, p, 0, 0], so the figure
shows what the code does, not a drawing of it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, Rectangle

from velscale.plots._style import METHOD_COLORS, finish, style
from velscale.scaling import ScalingLimits, scale_method_one, scale_method_two

__all__ = ["figure3", "save_figure3"]

#: Defaults of Fig. 3: a command far outside D_ν, a previous output inside it, a rate box that binds.
FIG3_DEFAULTS: dict[str, Any] = {
    "nubar_c": (1.5, 0.9),
    "nubar_s_prev": (-0.2, 0.1),
    "nu_max": (1.0, 0.8),
    "a_max": (3.0, 3.0),
    "dt": 0.1,
}


def _pair(name: str, value: Sequence[float]) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (2,):
        from velscale.errors import ValidationError

        raise ValidationError(f"{name} must be two numbers (u, p), got shape {arr.shape}")
    return arr


def _box(corner: np.ndarray, size: np.ndarray, **kwargs: Any) -> Rectangle:
    return Rectangle((float(corner[0]), float(corner[1])), float(size[0]), float(size[1]), **kwargs)


def figure3(
    nubar_c: Sequence[float] = FIG3_DEFAULTS["nubar_c"],
    nubar_s_prev: Sequence[float] = FIG3_DEFAULTS["nubar_s_prev"],
    nu_max: Sequence[float] = FIG3_DEFAULTS["nu_max"],
    a_max: Sequence[float] = FIG3_DEFAULTS["a_max"],
    dt: float = FIG3_DEFAULTS["dt"],
) -> Figure:
    """Draw Fig. 3 of the paper for the 2-D case ν_3c = ν_4c = 0 (axes u and p).

    Parameters
    ----------
    nubar_c : (float, float)
        Command (u_c, p_c), [m/s, rad/s].
    nubar_s_prev : (float, float)
        Previous output ν̄_s(t − τ_s) inside D_ν, [m/s, rad/s].
    nu_max : (float, float)
        Amplitude limits (ν_1m, ν_2m) of eq. (9), [m/s, rad/s].
    a_max : (float, float)
        Rate limits (a_1m, a_2m) of eq. (10), [m/s², rad/s²].
    dt : float
        Interval τ_s, s; the rate box has half-widths ν̃_i = a_im τ_s (eq. 13).

    Returns
    -------
    matplotlib.figure.Figure
        One axes: the box D_ν, the rate box ν̄_s(t − τ_s) + D_a, ν̄_c, ν̄*_c = s_v ν̄_c (eq. 15), the
        change Δ* (eq. 16) and the outputs of method I (eq. 19) and method II (eq. 20-22 corrected).
    """
    c2 = _pair("nubar_c", nubar_c)
    p2 = _pair("nubar_s_prev", nubar_s_prev)
    m2 = _pair("nu_max", nu_max)
    a2 = _pair("a_max", a_max)
    lim = ScalingLimits(np.r_[m2, 1.0, 1.0], np.r_[a2, 1.0, 1.0])
    c4 = np.r_[c2, 0.0, 0.0]
    p4 = np.r_[p2, 0.0, 0.0]
    one = scale_method_one(c4, p4, lim, dt)
    two = scale_method_two(c4, p4, lim, dt)
    star = one.s_v * c2
    x1 = one.nu_s[:2]
    x2 = two.nu_s[:2]
    half = a2 * dt

    with style():
        fig = Figure(figsize=(6.4, 4.9), layout="constrained")
        ax = fig.add_subplot()
        ax.set_aspect("equal")
        ax.grid(False)
        # D_ν and the rate box around the previous output
        ax.add_patch(_box(-m2, 2 * m2, facecolor="0.93", edgecolor="0.25", lw=1.0, zorder=0))
        lo = np.maximum(p2 - half, -m2)
        hi = np.minimum(p2 + half, m2)
        ax.add_patch(_box(lo, hi - lo, facecolor="#F0E442", alpha=0.35, lw=0, zorder=1))
        ax.add_patch(
            _box(p2 - half, 2 * half, fill=False, edgecolor="0.2", lw=0.9, ls="--", zorder=2)
        )
        ax.axhline(0.0, color="0.6", lw=0.5, zorder=0)
        ax.axvline(0.0, color="0.6", lw=0.5, zorder=0)
        # the prescale (15): along the ray from the origin
        ax.plot([0, c2[0]], [0, c2[1]], color="0.45", lw=0.8, ls=":", zorder=3)

        def arrow(a: np.ndarray, b: np.ndarray, color: str, lw: float, ls: str = "-") -> None:
            ax.add_patch(
                FancyArrowPatch(
                    tuple(a),
                    tuple(b),
                    arrowstyle="-|>",
                    mutation_scale=10,
                    color=color,
                    lw=lw,
                    ls=ls,
                    shrinkA=0,
                    shrinkB=2,
                    zorder=4,
                )
            )

        arrow(p2, star, "0.35", 0.8, "--")  # Δ* (16)
        arrow(p2, x1, METHOD_COLORS["I"], 1.6)
        arrow(p2, x2, METHOD_COLORS["II"], 1.6)
        ax.plot([star[0], x2[0]], [star[1], x2[1]], color=METHOD_COLORS["II"], lw=0.7, ls=":")

        pts = [
            (c2, "o", "white", "0.1", r"$\bar{\nu}_c$", (-4, 8)),
            (star, "o", "0.1", "0.1", r"$\bar{\nu}^*_c = s_v\bar{\nu}_c$", (7, -4)),
            (p2, "s", "0.1", "0.1", r"$\bar{\nu}_s(t-\tau_s)$", (-30, -17)),
            (x1, "D", METHOD_COLORS["I"], METHOD_COLORS["I"], "method I", (7, -11)),
            (x2, "D", METHOD_COLORS["II"], METHOD_COLORS["II"], "method II", (-58, 6)),
        ]
        for xy, marker, face, edge, text, off in pts:
            ax.plot(*xy, marker=marker, ms=6, mfc=face, mec=edge, mew=1.0, ls="none", zorder=5)
            ax.annotate(
                text, (xy[0], xy[1]), xytext=off, textcoords="offset points", fontsize=9, zorder=6
            )

        ax.text(-m2[0] + 0.03, m2[1] - 0.03, r"$\mathcal{D}_\nu$", va="top", fontsize=11)
        ax.text(
            p2[0] - half[0] + 0.015,
            p2[1] - half[1] + 0.015,
            r"$\bar{\nu}_s(t-\tau_s) + \mathcal{D}_a$",
            fontsize=7.5,
            va="bottom",
        )
        ax.annotate(
            r"$\Delta^*$",
            (p2 + star) / 2,
            xytext=(-14, 4),
            textcoords="offset points",
            fontsize=9,
            color="0.3",
        )
        ax.set_xlabel(r"$\nu_1 = u$  (m/s)")
        ax.set_ylabel(r"$\nu_2 = p$  (rad/s)")
        lo_v = np.minimum(np.minimum(c2, -m2), p2 - half)
        hi_v = np.maximum(np.maximum(c2, m2), p2 + half)
        pad = 0.08 * (hi_v - lo_v)
        ax.set_xlim(lo_v[0] - pad[0], hi_v[0] + 2.5 * pad[0])
        ax.set_ylim(lo_v[1] - 3.2 * pad[1], hi_v[1] + pad[1])
        ax.set_title(
            "Velocity scaling in 2-D (paper Fig. 3): "
            f"$s_v$ = {one.s_v:.3f}, method I $s_a$ = {one.s_a:.3f}",
        )
        note = (
            f"$\\nu_m$ = ({m2[0]:g}, {m2[1]:g}),  $\\tilde\\nu = a_m\\tau_s$ = "
            f"({half[0]:g}, {half[1]:g})\n"
            "I: one factor on the whole step (direction kept)\n"
            "II: nearest point of $\\mathcal{D}_\\nu \\cap (\\bar\\nu_s + \\mathcal{D}_a)$ "
            "(per-axis clip)"
        )
        ax.text(
            0.99,
            0.01,
            note,
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=7,
            bbox={"boxstyle": "round,pad=0.3", "fc": "white", "ec": "0.7", "lw": 0.5},
        )
    return fig


def save_figure3(path: str | os.PathLike[str], **kwargs: Any) -> None:
    """Draw `figure3` (keyword arguments as there) and write it atomically; format from the suffix."""
    finish(figure3(**kwargs), path)
