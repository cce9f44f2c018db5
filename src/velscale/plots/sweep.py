"""Figures of a sweep store (`velscale sweep-report`): metric distributions per method, and a metric
against a varied parameter.

Both take the store's columns as NumPy arrays (`velscale.sweep.report.load_columns`) and use only
the ``ok`` runs.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from velscale.plots._style import METHOD_COLORS, METHOD_LABELS, finish, style

__all__ = ["plot_distributions", "plot_metric_vs"]


def _methods(cols: Mapping[str, Any]) -> list[str]:
    order = list(METHOD_COLORS)
    present = set(np.asarray(cols["method"]).tolist())
    return [m for m in order if m in present] + sorted(present - set(order))


def plot_distributions(
    cols: Mapping[str, Any], metrics: Sequence[str], path: str | os.PathLike[str]
) -> None:
    """Box plots (with the 5-95 % whiskers) of each metric, one box per method; log scale when the
    values span more than two decades."""
    from matplotlib.figure import Figure

    ok = np.asarray(cols["status"]) == "ok"
    methods = _methods(cols)
    with style():
        fig = Figure(figsize=(2.0 * len(metrics) + 1.0, 3.0))
        axes = fig.subplots(1, len(metrics), squeeze=False)[0]
        for ax, m in zip(axes, metrics, strict=True):
            data = []
            for meth in methods:
                x = np.asarray(cols[m], dtype=np.float64)[ok & (np.asarray(cols["method"]) == meth)]
                data.append(x[np.isfinite(x)])
            bp = ax.boxplot(data, whis=(5, 95), showfliers=False, patch_artist=True)
            for patch, meth in zip(bp["boxes"], methods, strict=True):
                patch.set_facecolor(METHOD_COLORS.get(meth, "0.6"))
                patch.set_alpha(0.6)
            ax.set_xticks(
                range(1, len(methods) + 1), [METHOD_LABELS.get(x, x) for x in methods], rotation=20
            )
            allv = (
                np.concatenate([d for d in data if d.size]) if any(d.size for d in data) else None
            )
            if allv is not None and allv.min() > 0 and allv.max() / allv.min() > 100:
                ax.set_yscale("log")
            ax.set_title(m)
        fig.tight_layout()
        finish(fig, path)


def plot_metric_vs(
    cols: Mapping[str, Any], metric: str, param: str, path: str | os.PathLike[str]
) -> None:
    """Scatter of `metric` against the varied `param`, one colour per method."""
    from matplotlib.figure import Figure

    ok = np.asarray(cols["status"]) == "ok"
    with style():
        fig = Figure(figsize=(4.5, 3.2))
        ax = fig.subplots()
        for meth in _methods(cols):
            sel = ok & (np.asarray(cols["method"]) == meth)
            ax.scatter(
                np.asarray(cols[param], dtype=np.float64)[sel],
                np.asarray(cols[metric], dtype=np.float64)[sel],
                s=6,
                alpha=0.6,
                color=METHOD_COLORS.get(meth, "0.5"),
                label=METHOD_LABELS.get(meth, meth),
            )
        ax.set_xlabel(param)
        ax.set_ylabel(metric)
        ax.legend(loc="best")
        fig.tight_layout()
        finish(fig, path)
