"""Running the runs of a sweep: one row of metrics per run.

`run_batch(scenarios, windows=..., converge_tol=...)` is the single entry point that turns scenarios
into rows; a task (`run_task`, what an executor ships to a worker) rebuilds its scenarios from their
documents, calls `run_batch` and adds the identity columns. `run_batch` runs the scenarios of a task in
one compiled call that computes the metrics inside the loop and keeps no logs
(`velscale.sim._batch`); a scenario that call does not take (a limit schedule, a window outside its
samples, or ``keep_traces``) runs through `velscale.sim.simulate` and its logs are reduced
(`_logged_row`). The two give the same numbers to rounding (``tests/unit/test_sim_batch.py``).

A row holds (units SI):

- ``status``: ``"ok"``, ``"diverged"`` (``t_diverged`` and ``message`` say when and why; the metric
  columns are NaN except ``tau_peak`` and the ratios, taken over the partial log) or ``"error"`` (the
  scenario could not be built or run; ``message``);
- ``J_p_<T1>_<T2>``, ``J_o_<T1>_<T2>``, ``J_tau_<T1>_<T2>`` for every window (eq. 29-31, as
  `velscale.sim.SimResult.metrics` computes them), and ``J_o_aim_<T1>_<T2>``: J_o read against the
  VFO's aim direction (``orientation="aim"``, an inferred reading, `velscale.sim.metrics`);
- ``tau_peak``: max_k ‖τ_k‖ (N, N m mixed as in the paper);
- ``amp_ratio``: max over active samples (t_k ≥ T_start) and axes of |ν_is,k| / ν_im (≤ 1 when
  eq. 9 holds);
- ``rate_ratio``: max over active samples and axes of |ν_is,k − ν_is,k−1| / (a_im τ_s,k) (≤ 1 when
  eq. 12 holds); with a zero start the first active step is measured from 0 (the dormant output,
  spec §3), with a bumpless start it is skipped (its memory is clip(ν̂, D_ν), not logged);
- ``e_p_final``, ``e_o_final``: ‖e_p‖ (m) and ‖e_o‖ (rad) at the last sample (eq. 28);
- ``t_converge``: the first sample time from which ‖e_p‖ ≤ ``converge_tol`` until the end (NaN if the
  last sample is above it), s;
- ``message`` of an ok run: the warnings it raised (``"warning: …"``), collected instead of printed;
- ``wall_s``, ``cpu_s``: wall-clock and CPU time (of the worker's thread) of the run (simulation
  and metrics; a batched run's share of the compiled call is in proportion to its samples), s; on
  a shared machine their ratio shows how much of a core the run got.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from velscale.errors import DivergenceError
from velscale.sweep import _adapter as ad

__all__ = ["METRIC_COLUMNS", "metric_columns", "run_batch", "run_task", "window_label"]

#: Inputs held at once by the runs of one compiled call, bytes (≈ 1 MB per 50-s run at τ_s = 10 ms,
#: so ≈ 128 such runs per call; a task of longer or finer runs makes several calls).
BATCH_BYTES = 128 * 2**20

#: Metric columns besides the per-window J's, in store order.
METRIC_COLUMNS = ("tau_peak", "amp_ratio", "rate_ratio", "e_p_final", "e_o_final", "t_converge")


def window_label(window: Sequence[float]) -> str:
    """``"5_50"`` for the window (5, 50): the suffix of its J columns."""
    return f"{float(window[0]):g}_{float(window[1]):g}"


def metric_columns(windows: Sequence[Sequence[float]]) -> list[str]:
    """Every float metric column of a row, in store order."""
    cols = []
    for w in windows:
        lab = window_label(w)
        cols += [f"J_p_{lab}", f"J_o_{lab}", f"J_tau_{lab}", f"J_o_aim_{lab}"]
    return [*cols, *METRIC_COLUMNS]


def _nan_row(windows: Sequence[Sequence[float]]) -> dict[str, float]:
    return dict.fromkeys(metric_columns(windows), math.nan)


def _reduce(res: Any, windows: Sequence[Sequence[float]], tol: float, ok: bool) -> dict[str, Any]:
    """The metric columns of one (possibly partial) `SimResult`."""
    sc = res.scenario
    row: dict[str, Any] = _nan_row(windows)
    if res.n == 0:
        return row
    if ok:
        for w in windows:
            m = res.metrics(float(w[0]), float(w[1]))
            lab = window_label(w)
            row[f"J_p_{lab}"], row[f"J_o_{lab}"], row[f"J_tau_{lab}"] = m.J_p, m.J_o, m.J_tau
            aim = res.metrics(float(w[0]), float(w[1]), orientation="aim")
            row[f"J_o_aim_{lab}"] = aim.J_o
    row["tau_peak"] = res.tau_peak
    act = np.flatnonzero(res.t >= sc.t_start)
    if act.size:
        nu_max, a_max = sc.limits.nu_max, sc.limits.a_max
        row["amp_ratio"] = float((np.abs(res.nubar_s[act]) / nu_max).max())
        steps = act[act >= 1]
        if sc.bumpless and steps.size:
            steps = steps[1:]
        if steps.size:
            d = np.abs(res.nubar_s[steps] - res.nubar_s[steps - 1])
            row["rate_ratio"] = float((d / (a_max * res.dt[steps, None])).max())
    e_p, e_o = res.errors()
    ep = np.linalg.norm(e_p, axis=1)
    row["e_p_final"] = float(ep[-1])
    row["e_o_final"] = float(np.linalg.norm(e_o[-1]))
    if ok:
        above = np.flatnonzero(~(ep <= tol))
        if above.size == 0:
            row["t_converge"] = float(res.t[0])
        elif above[-1] + 1 < res.n:
            row["t_converge"] = float(res.t[above[-1] + 1])
    return row


def _caught(caught: list[warnings.WarningMessage]) -> str:
    """The message of an ok run that raised warnings (e.g. a gain outside its recommended range)."""
    return "warning: " + "; ".join(sorted({str(w.message) for w in caught})) if caught else ""


def _logged_row(
    sc: Any, windows: Sequence[Sequence[float]], tol: float, keep_traces: float | None
) -> dict[str, Any]:
    """One row through `velscale.sim.simulate` and its logs (traces, limit schedules, windows
    outside the horizon)."""
    from velscale.sim import simulate

    t0, c0 = time.perf_counter(), time.thread_time()
    status, t_div, message = "ok", math.nan, ""
    res: Any = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = simulate(sc)
        except DivergenceError as exc:
            status, t_div, message, res = "diverged", float(exc.t), str(exc), exc.partial
        except (ArithmeticError, ValueError, MemoryError) as exc:
            status, message = "error", f"{type(exc).__name__}: {exc}"
    message = message or _caught(caught)
    if res is not None:
        try:
            metrics = _reduce(res, windows, tol, status == "ok")
        except ValueError as exc:  # e.g. a window outside a varied horizon
            status, message, metrics = "error", f"metrics: {exc}", _nan_row(windows)
    else:
        metrics = _nan_row(windows)
    row: dict[str, Any] = {"status": status, "t_diverged": t_div, "message": message}
    row.update(metrics)
    if keep_traces is not None and res is not None and res.n:
        step = max(1, round(keep_traces / sc.dt))
        row["trace"] = {
            name: np.array(getattr(res, name)[::step])
            for name in ("t", "eta", "eta_d", "nubar_s", "tau")
        }
    row["wall_s"] = time.perf_counter() - t0
    row["cpu_s"] = time.thread_time() - c0
    return row


def _batch_row(out: Any, windows: Sequence[Sequence[float]]) -> dict[str, Any]:
    """The metric columns of a `velscale.sim._batch.RunOutcome`."""
    m = out.metrics
    row: dict[str, Any] = {}
    for j, w in enumerate(windows):
        lab = window_label(w)
        row[f"J_p_{lab}"], row[f"J_o_{lab}"] = float(m.J_p[j]), float(m.J_o[j])
        row[f"J_tau_{lab}"], row[f"J_o_aim_{lab}"] = float(m.J_tau[j]), float(m.J_o_aim[j])
    for name in METRIC_COLUMNS:
        row[name] = float(getattr(m, name)[0])
    return row


def run_batch(
    scenarios: Sequence[Any],
    *,
    windows: Sequence[Sequence[float]],
    converge_tol: float = 0.05,
    keep_traces: float | None = None,
) -> list[dict[str, Any]]:
    """Run every scenario and return one row of metrics per scenario (see the module docstring).

    The runs go through one compiled call (`velscale.sim._batch`: the metrics computed in the loop,
    no logs kept; a new call whenever the runs' inputs reach `BATCH_BYTES`); a scenario with a limit schedule or a window outside its samples, and every
    scenario when `keep_traces` is given, goes through `velscale.sim.simulate` and its logs instead.
    Both give the same numbers (to rounding; ``tests/unit/test_sim_batch.py``).

    Parameters
    ----------
    scenarios : sequence of velscale.sim.Scenario
        What to run.
    windows : sequence of (T1, T2)
        Windows of J_p, J_o, J_τ (eq. 29-31), s.
    converge_tol : float
        ‖e_p‖ threshold of the convergence time, m.
    keep_traces : float, optional
        Also return decimated logs every `keep_traces` seconds in the row's ``"trace"`` entry
        (t, eta, eta_d, nubar_s, tau).

    Returns
    -------
    list of dict
        Per scenario: ``status``, ``t_diverged``, ``message``, the metric columns, ``wall_s`` and
        ``cpu_s`` (of a batched run: its own preparation plus its share of the compiled call, in
        proportion to its samples).
    """
    from velscale.sim import _batch

    rows: list[dict[str, Any] | None] = [None] * len(scenarios)
    batch: list[tuple[int, Any, Any, str, float, float]] = []
    held = 0  # bytes of the pre-generated inputs of the runs in `batch`

    def flush() -> None:  # run `batch` in one compiled call and write its rows
        nonlocal held
        t0, c0 = time.perf_counter(), time.thread_time()
        outcomes = _batch.run_metrics([(sc, run) for _, sc, run, _, _, _ in batch])
        wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
        total = sum(o.n_samples for o in outcomes) or 1
        for (i, _, _, warned, w0, c0_), out in zip(batch, outcomes, strict=True):
            share = out.n_samples / total
            rows[i] = {
                "status": out.status,
                "t_diverged": out.t_diverged,
                "message": out.message or warned,
                **_batch_row(out, windows),
                "wall_s": w0 + wall * share,
                "cpu_s": c0_ + cpu * share,
            }
        batch.clear()
        held = 0

    for i, sc in enumerate(scenarios):
        if keep_traces is not None or not _batch.eligible(sc):
            rows[i] = _logged_row(sc, windows, converge_tol, keep_traces)
            continue
        t0, c0 = time.perf_counter(), time.thread_time()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                run = _batch.prepare(sc, windows, converge_tol)
            except (ArithmeticError, ValueError, MemoryError) as exc:
                rows[i] = {
                    "status": "error",
                    "t_diverged": math.nan,
                    "message": f"{type(exc).__name__}: {exc}",
                    **_nan_row(windows),
                    "wall_s": time.perf_counter() - t0,
                    "cpu_s": time.thread_time() - c0,
                }
                continue
        if not _batch.windows_inside(run.inputs.t, windows):  # the logged path says what is wrong
            rows[i] = _logged_row(sc, windows, converge_tol, keep_traces)
            continue
        batch.append(
            (i, sc, run, _caught(caught), time.perf_counter() - t0, time.thread_time() - c0)
        )
        held += _batch.input_bytes(run)
        if held >= BATCH_BYTES:
            flush()
    if batch:
        flush()
    return [r for r in rows if r is not None]


def run_task(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one task (what executors ship to workers) and return its rows (and traces).

    Parameters
    ----------
    task : dict
        ``task_id``, ``runs`` (list of dicts with run_id, setup_id, method, varied, document),
        ``windows``, ``converge_tol`` and ``keep_traces`` (seconds or None).

    Returns
    -------
    dict
        ``task_id``, ``rows`` (list of dicts: the identity columns, the varied values and the metric
        columns) and ``traces`` (run_id → decimated arrays; empty without ``keep_traces``).
    """
    windows = task["windows"]
    built: list[tuple[Mapping[str, Any], Any, str]] = []
    for run in task["runs"]:
        try:
            built.append((run, ad.build_scenario(run["document"]), ""))
        except ValueError as exc:  # the varied values make an invalid scenario: an error row
            built.append((run, None, f"{type(exc).__name__}: {exc}"))
    results = iter(
        run_batch(
            [sc for _, sc, _ in built if sc is not None],
            windows=windows,
            converge_tol=task["converge_tol"],
            keep_traces=task.get("keep_traces"),
        )
    )
    rows: list[dict[str, Any]] = []
    traces: dict[str, dict[str, Any]] = {}
    for run, sc, error in built:
        row: dict[str, Any]
        if sc is None:
            row = {
                "status": "error",
                "t_diverged": math.nan,
                "message": error,
                **_nan_row(windows),
                "wall_s": 0.0,
                "cpu_s": 0.0,
            }
        else:
            row = next(results)
        trace = row.pop("trace", None)
        if trace is not None:
            traces[run["run_id"]] = trace
        ident = {"run_id": run["run_id"], "setup_id": run["setup_id"], "method": run["method"]}
        rows.append({**ident, "varied": run["varied"], **row})
    return {"task_id": task["task_id"], "rows": rows, "traces": traces}


def warm_up() -> None:
    """Load the compiled kernels of `run_batch` from Numba's on-disk cache in this process (one short
    run through the compiled batch)."""
    from velscale.sim import paper_simulation

    run_batch([paper_simulation("I", t_end=0.05, t_start=0.0)], windows=[(0.0, 0.05)])
