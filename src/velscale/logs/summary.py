"""What ``velscale scale`` reports: the JSON summary (``report.json``, ``--json``) and its console
lines, from a `velscale.logs.whatif.WhatIf` and its per-axis and per-group report rows."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from velscale.logs.block import BlockSpec
from velscale.logs.files import LogStream
from velscale.logs.whatif import WhatIf, limits_hold

__all__ = ["irregularities_text", "scale_summary"]


def scale_summary(
    stream: LogStream,
    output: Path,
    spec: BlockSpec,
    w: WhatIf,
    axes: list[dict[str, Any]],
    groups: list[dict[str, Any]],
    max_gap: float | None,
) -> dict[str, Any]:
    """The JSON summary of ``velscale scale`` (``report.json``, ``--json``): the input and its
    irregularities, the limits, the rows limited, and the `axis_report` / `group_report` rows."""
    finite_dt = w.dt[np.isfinite(w.dt)]
    names = list(spec.axes)
    return {
        "input": str(stream.path),
        "format": stream.format,
        "source": stream.source,
        "fields": list(stream.fields),
        "output": str(output),
        "method": spec.method,
        "rows": stream.n,
        "t_start": float(w.t[0]),
        "t_end": float(w.t[-1]),
        "dt_min": float(finite_dt.min()) if finite_dt.size else None,
        "dt_median": float(np.median(finite_dt)) if finite_dt.size else None,
        "dt_max": float(finite_dt.max()) if finite_dt.size else None,
        **spec.limit_table(),
        "units": list(spec.units),
        "max_gap": max_gap,
        "missing_values_held": dict(zip(names, w.missing.astype(int).tolist(), strict=True)),
        "repeated_timestamps": int(w.repeated.size),
        "repeated_rows": [int(r) for r in w.repeated[:20]],
        "restarts": w.restarts,
        "amplitude_limited_rows": int(np.count_nonzero(w.amp_mask)),
        "rate_limited_rows": int(np.count_nonzero(w.rate_mask)),
        "max_abs_nu_s": {a["axis"]: a["max_abs_after"] for a in axes},
        "max_rate": {a["axis"]: a["max_rate_after"] for a in axes},
        "limits_hold": limits_hold(axes, groups),
        "axes": axes,
        "groups": groups,
    }


def irregularities_text(summary: dict[str, Any]) -> str:
    """Console lines of a `scale_summary`: the rows and intervals, missing values held, repeated
    timestamps and the restarts after gaps (the first 10)."""
    missing = {k: v for k, v in summary["missing_values_held"].items() if v}
    parts = [
        f"{summary['rows']} rows over {summary['t_end'] - summary['t_start']:.6g} s "
        f"({summary['source']}); dt median {summary['dt_median']:.4g} s, max {summary['dt_max']:.4g} s",
        "missing values held: " + (", ".join(f"{k} {v}" for k, v in missing.items()) or "none"),
        f"repeated timestamps: {summary['repeated_timestamps']}",
        f"restarts after gaps > {summary['max_gap']} s: {len(summary['restarts'])}"
        + "".join(
            f"\n  row {r['row']}: t {r['t_before']:.6g} -> {r['t_after']:.6g} s "
            f"(gap {r['gap']:.3g} s)"
            for r in summary["restarts"][:10]
        ),
    ]
    return "\n".join(parts)
