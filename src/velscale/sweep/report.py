"""Reports of a sweep store: quantiles per method, the paper's relations per setup, figures.

The paper's Table 1 (§4) makes five claims about one setup; over a sweep each becomes the share of
setups in which it holds. A setup counts when all of I, II and saturation ran ``ok`` on it (same
`setup_id`). With the first spec window [T1, T2] (the paper's [5, 50]) and the last ([30, 50]):

- ``J_p: Sat < II < I`` and ``J_o: Sat < II < I`` over the first window (the saturation converges
  fastest, method II is marginally better than I); also each pair alone;
- ``J_p steady state equal`` and ``J_o steady state equal`` over the last window: the spread
  max − min across the three methods is ≤ `ss_atol`, or max/min − 1 ≤ `ss_rtol`;
- ``J_tau: Sat > I, II`` (first window) and ``tau_peak: Sat > I, II``: saturation costs more.

Quantiles (5, 25, 50, 75, 95 %, linear interpolation as `numpy.quantile`) are over the ``ok`` runs of
each method; NaN values (e.g. a convergence time never reached) are left out and counted. How large
the effects are, per setup (`ratio_quantiles`): J_p, J_o Sat/I and II/I, J_τ Sat/I and the peak force
Sat/I, with the same quantiles over the setups compared.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from velscale.io import atomic_write_text
from velscale.sweep.run import metric_columns, window_label
from velscale.sweep.store import Store

__all__ = [
    "QUANTILES",
    "closest_to_table1",
    "load_columns",
    "quantile_table",
    "ratio_quantiles",
    "relations",
    "write_report",
]

#: Quantile levels of the tables.
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
_PAPER_METHODS = ("I", "II", "saturation")


def load_columns(store: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Every column of the store as a NumPy array (strings as object arrays), and the manifest."""
    st = Store(store)
    manifest = st.manifest()
    table = st.read()
    cols = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    return cols, manifest


def metric_names(manifest: dict[str, Any]) -> list[str]:
    """The metric columns of a store, in order."""
    return metric_columns(manifest["spec"]["windows"])


def quantile_table(
    cols: dict[str, np.ndarray], metrics: list[str], qs: tuple[float, ...] = QUANTILES
) -> dict[str, dict[str, dict[str, float]]]:
    """``{method: {metric: {"n": ok runs with a value, "nan": without, "q0.05": …}}}``."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    ok = cols["status"] == "ok"
    order = {m: i for i, m in enumerate((*_PAPER_METHODS, "none"))}
    for method in sorted(set(cols["method"].tolist()), key=lambda m: (order.get(m, 99), m)):
        sel = ok & (cols["method"] == method)
        out[method] = {}
        for m in metrics:
            x = cols[m][sel].astype(np.float64)
            good = x[np.isfinite(x)]
            row: dict[str, float] = {"n": int(good.size), "nan": int(x.size - good.size)}
            for q in qs:
                row[f"q{q:g}"] = float(np.quantile(good, q)) if good.size else math.nan
            out[method][m] = row
    return out


def _by_setup(cols: dict[str, np.ndarray], names: list[str]) -> dict[str, np.ndarray]:
    """For setups where I, II and saturation are all ok: {name: array (n_setups, 3)} in that order."""
    ok = cols["status"] == "ok"
    index: dict[str, dict[str, int]] = {}
    for i in np.flatnonzero(ok):
        m = cols["method"][i]
        if m in _PAPER_METHODS:
            index.setdefault(cols["setup_id"][i], {})[m] = int(i)
    setups = sorted(s for s, d in index.items() if len(d) == len(_PAPER_METHODS))
    rows = np.array([[index[s][m] for m in _PAPER_METHODS] for s in setups], dtype=np.int64)
    rows = rows.reshape(len(setups), len(_PAPER_METHODS))
    return {n: cols[n].astype(np.float64)[rows] for n in names}


def relations(
    cols: dict[str, np.ndarray],
    windows: list[list[float]],
    *,
    ss_rtol: float = 0.25,
    ss_atol: float = 1e-3,
) -> dict[str, dict[str, float]]:
    """``{relation: {"holds": setups, "n": setups compared, "share": holds / n}}`` (module docstring)."""
    first, last = window_label(windows[0]), window_label(windows[-1])
    names = [
        f"J_p_{first}",
        f"J_o_{first}",
        f"J_tau_{first}",
        f"J_p_{last}",
        f"J_o_{last}",
        "tau_peak",
    ]
    v = _by_setup(cols, names)
    i1, i2, sat = 0, 1, 2
    n = next(iter(v.values())).shape[0]
    checks: dict[str, np.ndarray] = {}
    for key, label in ((f"J_p_{first}", "J_p"), (f"J_o_{first}", "J_o")):
        x = v[key]
        checks[f"{label}: Sat < II < I"] = (x[:, sat] < x[:, i2]) & (x[:, i2] < x[:, i1])
        checks[f"{label}: Sat < I"] = x[:, sat] < x[:, i1]
        checks[f"{label}: II < I"] = x[:, i2] < x[:, i1]
    for key, label in ((f"J_p_{last}", "J_p"), (f"J_o_{last}", "J_o")):
        x = v[key]
        hi, lo = x.max(axis=1), x.min(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(lo > 0, hi / lo - 1.0, np.inf)
        checks[f"{label} steady state equal"] = ((hi - lo) <= ss_atol) | (rel <= ss_rtol)
    for key, label in ((f"J_tau_{first}", "J_tau"), ("tau_peak", "tau_peak")):
        x = v[key]
        checks[f"{label}: Sat > I, II"] = x[:, sat] > np.maximum(x[:, i1], x[:, i2])
    return {
        name: {"holds": int(c.sum()), "n": int(n), "share": float(c.mean()) if n else math.nan}
        for name, c in checks.items()
    }


def ratio_quantiles(
    cols: dict[str, np.ndarray], windows: list[list[float]], qs: tuple[float, ...] = QUANTILES
) -> dict[str, dict[str, float]]:
    """Quantiles over the setups of the per-setup ratios of the paper's relations (module docstring).

    Returns
    -------
    dict
        ``{"J_p Sat/I": {"n": setups, "q0.05": …}, …}`` over the first window (and ``tau_peak``);
        setups where a ratio is not finite (e.g. a zero denominator) are left out of that ratio.
    """
    first = window_label(windows[0])
    pairs = {
        "J_p Sat/I": (f"J_p_{first}", 2),
        "J_p II/I": (f"J_p_{first}", 1),
        "J_o Sat/I": (f"J_o_{first}", 2),
        "J_o II/I": (f"J_o_{first}", 1),
        "J_tau Sat/I": (f"J_tau_{first}", 2),
        "tau_peak Sat/I": ("tau_peak", 2),
    }
    v = _by_setup(cols, sorted({c for c, _ in pairs.values()}))
    out: dict[str, dict[str, float]] = {}
    for name, (col, j) in pairs.items():
        x = v[col]
        with np.errstate(divide="ignore", invalid="ignore"):
            r = x[:, j] / x[:, 0]
        r = r[np.isfinite(r)]
        row: dict[str, float] = {"n": int(r.size)}
        for q in qs:
            row[f"q{q:g}"] = float(np.quantile(r, q)) if r.size else math.nan
        out[name] = row
    return out


#: The columns compared with the paper's Table 1 by `closest_to_table1` (its five values per method).
_TABLE1_KEYS = ("J_p_5_50", "J_o_5_50", "J_p_30_50", "J_o_30_50", "J_tau_5_50")


def closest_to_table1(
    cols: dict[str, np.ndarray], k: int = 10, params: tuple[str, ...] = ()
) -> list[dict[str, Any]]:
    """The `k` setups whose absolute J's come closest to the paper's Table 1 (a search's ranking).

    Distance of a setup: the root mean square, over I, II and saturation and the five entries of
    Table 1 (J_p, J_o over [5, 50] and [30, 50], J_τ over [5, 50]), of ln(J / J_paper). Needs a store
    with the windows [5, 50] and [30, 50] and the three methods.

    Returns
    -------
    list of dict
        ``setup_id``, ``distance``, ``varied`` (the values of `params`) and, per method, the five
        values; best first.
    """
    from velscale.cli.simulation_cmds import PAPER_TABLE1  # adapter point: the paper's Table 1

    missing = [c for c in _TABLE1_KEYS if c not in cols]
    if missing:
        raise ValueError(
            f"closest to Table 1 needs the windows [5, 50] and [30, 50]; the store lacks {missing}"
        )
    names = list(_TABLE1_KEYS)
    ok = cols["status"] == "ok"
    index: dict[str, dict[str, int]] = {}
    for i in np.flatnonzero(ok):
        if cols["method"][i] in _PAPER_METHODS:
            index.setdefault(cols["setup_id"][i], {})[cols["method"][i]] = int(i)
    scored = []
    for sid, d in index.items():
        if len(d) != len(_PAPER_METHODS):
            continue
        logs = [
            math.log(float(cols[key][d[m]]) / PAPER_TABLE1[m][key])
            for m in _PAPER_METHODS
            for key in _TABLE1_KEYS
            if float(cols[key][d[m]]) > 0
        ]
        if len(logs) != len(_PAPER_METHODS) * len(names):
            continue
        dist = math.sqrt(sum(x * x for x in logs) / len(logs))
        entry: dict[str, Any] = {"setup_id": sid, "distance": dist}
        entry["varied"] = {p: _plain(cols[p][d["I"]]) for p in params if p in cols}
        for m in _PAPER_METHODS:
            entry[m] = {key: float(cols[key][d[m]]) for key in _TABLE1_KEYS}
        scored.append(entry)
    scored.sort(key=lambda e: e["distance"])
    return scored[:k]


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "nan"
    return f"{x:.4g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.3g}"


def _section(title: str, head: str, cols: list[str]) -> list[str]:
    """A blank line, `title`, a blank line and a markdown table's header: ``| head | n | cols |``
    (`head` left-aligned, the rest right-aligned)."""
    return ["", title, "", f"| {head} | " + " | ".join(cols) + " |", "|---|" + "---:|" * len(cols)]


def _markdown(
    name: str,
    quant: dict[str, Any],
    rel: dict[str, Any],
    status: dict[str, dict[str, int]],
    windows: list[list[float]],
    ratios: dict[str, Any] | None = None,
) -> str:
    keys = sorted({s for d in status.values() for s in d})
    lines = [f"# Sweep report: {name}", "", "| method | " + " | ".join(keys) + " |"]
    lines += ["|---|" + "---:|" * len(keys)]
    for m, d in status.items():
        lines.append(f"| {m} | " + " | ".join(str(d.get(k, 0)) for k in keys) + " |")
    (w0, w1), (s0, s1) = windows[0], windows[-1]
    title = (
        f"Relations of Table 1 (first window [{w0:g}, {w1:g}] s, steady state [{s0:g}, {s1:g}] s):"
    )
    lines += _section(title, "relation", ["holds", "setups", "share"])
    for r, d in rel.items():
        lines.append(f"| {r} | {d['holds']} | {d['n']} | {_fmt(100 * d['share'])} % |")
    qn = [f"q{q:g}" for q in QUANTILES]
    if ratios:
        title = "Ratios per setup (first window; quantiles over the setups):"
        lines += _section(title, "ratio", ["setups", *qn])
        for r, row in ratios.items():
            lines.append(f"| {r} | {row['n']} | " + " | ".join(_fmt(row[q]) for q in qn) + " |")
    for m, table in quant.items():
        lines += _section(f"Quantiles, method {m} (ok runs):", "metric", ["n", *qn])
        for metric, row in table.items():
            lines.append(
                f"| {metric} | {row['n']} | " + " | ".join(_fmt(row[q]) for q in qn) + " |"
            )
    return "\n".join(lines) + "\n"


def write_report(
    store: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    ss_rtol: float = 0.25,
    ss_atol: float = 1e-3,
    plots: bool = True,
    closest: int = 0,
) -> dict[str, Any]:
    """Write report.md, report.json, quantiles.csv and (with `plots`) figures to `out`.

    With `closest` > 0 the report also ranks the `closest` setups nearest to the paper's Table 1
    (`closest_to_table1`).

    Returns
    -------
    dict
        ``quantiles``, ``relations``, ``status`` (counts per method), ``markdown``, ``files``.
    """
    cols, manifest = load_columns(store)
    spec = manifest["spec"]
    windows = spec["windows"]
    metrics = metric_names(manifest)
    quant = quantile_table(cols, metrics)
    has_all = set(_PAPER_METHODS) <= set(cols["method"].tolist())
    rel = relations(cols, windows, ss_rtol=ss_rtol, ss_atol=ss_atol) if has_all else {}
    ratios = ratio_quantiles(cols, windows) if has_all else {}
    status: dict[str, dict[str, int]] = {}
    for m, s in zip(cols["method"].tolist(), cols["status"].tolist(), strict=True):
        status.setdefault(m, {})
        status[m][s] = status[m].get(s, 0) + 1
    order = {m: i for i, m in enumerate((*_PAPER_METHODS, "none"))}
    status = dict(sorted(status.items(), key=lambda kv: (order.get(kv[0], 99), kv[0])))
    md = _markdown(spec["name"], quant, rel, status, windows, ratios)
    ranked: list[dict[str, Any]] = []
    if closest > 0:
        params = tuple(v["path"] for v in spec["vary"])
        ranked = closest_to_table1(cols, closest, params)
        md += "\nSetups closest to the paper's Table 1 (RMS of ln(J / J_paper) over 3 methods x 5 "
        md += "entries):\n\n| rank | distance | setup_id | " + " | ".join(params) + " |\n"
        md += "|---:|---:|---|" + "---:|" * len(params) + "\n"
        for i, e in enumerate(ranked, 1):
            vals = " | ".join(
                _fmt(v) if isinstance(v, float) else str(v) for v in e["varied"].values()
            )
            md += f"| {i} | {e['distance']:.4f} | {e['setup_id']} | {vals} |\n"
    dest = Path(out)
    dest.mkdir(parents=True, exist_ok=True)
    files = [dest / "report.md", dest / "report.json", dest / "quantiles.csv"]
    atomic_write_text(files[0], md)
    payload = {
        "name": spec["name"],
        "spec_hash": manifest["spec_hash"],
        "n_rows": len(cols["run_id"]),
        "windows": windows,
        "status": status,
        "relations": rel,
        "ratios": ratios,
        "quantiles": quant,
        "ss_rtol": ss_rtol,
        "ss_atol": ss_atol,
        **({"closest_to_table1": ranked} if closest > 0 else {}),
    }
    atomic_write_text(files[1], json.dumps(payload, indent=1, allow_nan=True) + "\n")
    qn = [f"q{q:g}" for q in QUANTILES]
    csv = ["method,metric,n,nan," + ",".join(qn)]
    for m, table in quant.items():
        for metric, row in table.items():
            csv.append(
                f"{m},{metric},{row['n']},{row['nan']}," + ",".join(repr(row[q]) for q in qn)
            )
    atomic_write_text(files[2], "\n".join(csv) + "\n")
    if plots:
        from velscale.plots.sweep import plot_distributions, plot_metric_vs

        first = window_label(windows[0])
        shown = [f"J_p_{first}", f"J_o_{first}", f"J_tau_{first}", "tau_peak"]
        files.append(dest / "distributions.png")
        plot_distributions(cols, shown, files[-1])
        varied = [v["path"] for v in spec["vary"] if _numeric(cols.get(v["path"]))]
        for path in varied:
            safe = "".join(c if c.isalnum() or c in "._-" else "_" for c in path)
            files.append(dest / f"J_p_vs_{safe}.png")
            plot_metric_vs(cols, f"J_p_{first}", path, files[-1])
    return {**payload, "markdown": md, "files": [str(f) for f in files]}


def _plain(x: Any) -> Any:
    return x.item() if hasattr(x, "item") else x


def _numeric(col: np.ndarray | None) -> bool:
    return col is not None and col.dtype.kind in "fiu"
