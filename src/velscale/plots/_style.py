"""Shared figure helpers: one look for every velscale figure (paper-like, print-friendly)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import matplotlib as mpl
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

#: Line colours of the three axes / components (x, y, z or u/p, q, r), colour-blind safe.
COMPONENT_COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7")
#: Colours of the scaling methods.
METHOD_COLORS = {"I": "#0072B2", "II": "#D55E00", "saturation": "#009E73", "none": "#7F7F7F"}
METHOD_LABELS = {"I": "method I", "II": "method II", "saturation": "saturation", "none": "none"}

RC: dict[RcKeyType, Any] = {
    "font.size": 8.5,
    "axes.titlesize": 9,
    "axes.labelsize": 8.5,
    "legend.fontsize": 7.5,
    "xtick.labelsize": 7.5,
    "ytick.labelsize": 7.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.0,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "savefig.dpi": 150,
    "figure.dpi": 100,
}


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Apply `RC` while a figure is built (no global state changes, no pyplot, no GUI backend)."""
    with mpl.rc_context(RC):
        yield


def figure(nrows: int, ncols: int, *, width: float = 7.2, height: float = 7.5) -> Any:
    """A `matplotlib.figure.Figure` with a grid of axes sharing x; returns (fig, axes (nrows, ncols))."""
    fig = Figure(figsize=(width, height))
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    return fig, axes


def mark_start(ax: Any, t_start: float) -> None:
    """A thin vertical line at T_start (the dynamic controller wakes up)."""
    ax.axvline(t_start, color="0.45", linewidth=0.7, linestyle=":", zorder=0)


def finish(fig: Any, path: Any) -> None:
    """Save `fig` to `path` atomically; the format follows the suffix (default PNG)."""
    from pathlib import Path

    from velscale.io import atomic_path

    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    fig.align_ylabels()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt)
