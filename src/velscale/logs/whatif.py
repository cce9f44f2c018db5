r"""What would these limits have done to my flight? The block run over a logged, irregular stream.

A real log is not the paper's uniform grid. Each row k is a sample at t_k; the block receives the
measured interval τ_s = t_k − t_(k−1) (eq. 13), so the rate bound a_m τ_s follows the log's own
timing. Three irregularities are handled, counted and reported, never dropped silently:

- **missing values** (NaN, an empty cell): the field holds its last logged value (before the first
  valid value, the block's initial output);
- **repeated timestamps** (τ_s = 0): no time passes, so the block cannot move; the row repeats the
  previous output (the rate is undefined there and such rows are left out of the rate statistics);
- **gaps** longer than ``max_gap``: the block restarts at the row after the gap from the logged value
  clipped into the amplitude box D_ν = [nu_min, nu_max] (eq. 9; 0 inside the deadband) and each
  norm group scaled onto its ball (issue 8 item 4; `velscale.logs.block.feasible`); the rate across
  the gap is not checked.

Timestamps that go backwards are an error naming the row. The report (`axis_report`) is computed
from the arrays alone: per axis the samples over each limit before and after, the largest |ν| and
|Δν/τ_s| before and after, the fraction of logged time each limit acted, the longest stretch limited.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.logs._report import RTOL, _counts, _longest_run, warm_report
from velscale.logs.block import BlockSpec, feasible, make_block, restart
from velscale.scaling._checks import rate_floor
from velscale.scaling._kernels import intervals_ok
from velscale.scaling.laws import mask_dtype
from velscale.scaling.limits import dt_message

__all__ = [
    "WhatIf",
    "axis_report",
    "group_report",
    "group_table",
    "limits_hold",
    "rate_use",
    "run_whatif",
    "summary_table",
    "warm_report",
]

#: Rows per compiled call (between two progress updates). Each call's results (≈ 60 bytes a row)
#: are copied into the output: 2^15 rows keep them in the cache (2^17: ≈ 10 % slower in a fresh
#: process, benchmarks/bench_logs.py).
CHUNK = 1 << 15


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class WhatIf:
    """The scaled stream and what happened on the way.

    Attributes
    ----------
    t : numpy.ndarray, shape (n,)
        Sample times, s (the block's; a ``--dt`` grid when one was given).
    command : numpy.ndarray, shape (n, k)
        The command the block saw (missing values held).
    nu_s : numpy.ndarray, shape (n, k)
        The scaled output.
    s_v, s_a : numpy.ndarray, shape (n,)
        Factors of eq. 14 and 17 (1 on held, repeated and restart rows).
    amp_mask, rate_mask : numpy.ndarray of uint8 (uint64 beyond 8 axes), shape (n,)
        Bit i set when the amplitude (9) or rate (12) limit, or a group's ball, acted on axis i.
    dt : numpy.ndarray, shape (n,)
        Interval the block used at each row, s; NaN on repeated and restart rows.
    t0 : float
        Time of the initial output (one interval before the first row), s.
    initial : numpy.ndarray, shape (k,)
        Output at t0.
    missing : numpy.ndarray of int, shape (k,)
        Missing values held, per field.
    repeated : numpy.ndarray of int
        Rows whose timestamp repeats the previous row's.
    restarts : list of dict
        One per gap: ``row``, ``t_before``, ``t_after``, ``gap`` (s).
    """

    t: FloatArray
    command: FloatArray
    nu_s: FloatArray
    s_v: FloatArray
    s_a: FloatArray
    amp_mask: Any
    rate_mask: Any
    dt: FloatArray
    t0: float
    initial: FloatArray
    missing: Any
    repeated: Any
    restarts: list[dict[str, float]] = field(default_factory=list)


def _hold_missing(command: FloatArray, initial: FloatArray) -> tuple[FloatArray, Any]:
    """Forward-fill NaN per column (the last logged value; `initial` before the first)."""
    bad = np.isnan(command)
    counts = bad.sum(axis=0)
    if not counts.any():
        return command, counts
    n = command.shape[0]
    filled = np.vstack([initial[None, :], command])
    ok = ~np.vstack([np.zeros((1, command.shape[1]), bool), bad])
    idx = np.where(ok, np.arange(n + 1)[:, None], 0)
    np.maximum.accumulate(idx, axis=0, out=idx)
    return np.take_along_axis(filled, idx, axis=0)[1:], counts


def _intervals(t: FloatArray) -> FloatArray:
    """t_k − t_(k−1) for k >= 1 (row 0 left to the caller), in one array: also the validation's."""
    out = np.empty(t.shape[0])
    with np.errstate(over="ignore", invalid="ignore"):
        np.subtract(t[1:], t[:-1], out=out[1:])
    return out


def run_whatif(
    spec: BlockSpec,
    t: FloatArray | None,
    command: FloatArray,
    *,
    where: Callable[[int], str],
    dt: float | None = None,
    initial: FloatArray | None = None,
    max_gap: float | None = 0.5,
    progress: Callable[[int], None] | None = None,
) -> WhatIf:
    """Run the block of `spec` over a logged stream, handling its irregularities (module docstring).

    Parameters
    ----------
    spec : BlockSpec
        Method and limits per field.
    t : numpy.ndarray, shape (n,), or None
        Sample times, s; None with `dt`.
    command : numpy.ndarray, shape (n, k)
        Commanded values (NaN = missing).
    where : callable
        Names row k in messages.
    dt : float, optional
        A constant interval, s: the block then runs on the grid dt, 2 dt, ... and `t` is ignored.
    initial : numpy.ndarray, shape (k,), optional
        Output before the first row (default zeros), inside the limits.
    max_gap : float or None
        Longest interval, s, that is still one step; longer ones restart the block. None: never.
    progress : callable, optional
        Called with the number of rows done.

    Raises
    ------
    velscale.errors.ValidationError
        Non-finite times or commands (other than NaN), timestamps going backwards, an interval that
        breaks the dt rule of eq. 13, an initial output outside D_ν.
    """
    n, k = command.shape
    x0 = np.zeros(k) if initial is None else np.asarray(initial, dtype=np.float64)
    block = make_block(spec, initial=x0)  # validates the initial output against D_ν
    finite = bool(np.isfinite(command).all())
    bad = np.isinf(command) if not finite else None
    if bad is not None and bad.any():
        r, c = (int(v) for v in np.argwhere(bad)[0])
        raise ValidationError(
            f"{where(r)}, column '{spec.axes[c]}' = {float(command[r, c])!r} must be finite "
            f"({spec.units[c]})"
        )
    cmd, missing = (command, np.zeros(k, np.int64)) if finite else _hold_missing(command, x0)
    if dt is not None:
        with np.errstate(over="ignore"):
            t_run = dt * np.arange(1, n + 1)
        if not np.isfinite(t_run[-1]):
            raise ValidationError(
                f"--dt = {dt!r} s is too large for {n} rows: the time grid {n} * dt overflows (s)"
            )
        t0 = 0.0
    else:
        if t is None:
            raise ValidationError("no time column; give --dt S")
        t_run = np.asarray(t, dtype=np.float64)
        t_ok = np.isfinite(t_run)
        if not t_ok.all():
            r = int(np.argmax(~t_ok))
            raise ValidationError(f"{where(r)}, t = {float(t_run[r])!r} must be finite (s)")
        intervals = _intervals(t_run)
        steps = intervals[1:]  # the logged intervals (row 0's is set below)
        if (steps < 0).any():
            r = int(np.argmax(steps < 0)) + 1
            raise ValidationError(
                f"{where(r)}, t = {float(t_run[r])!r} must not be earlier than the previous row's "
                f"t = {float(t_run[r - 1])!r} (s; timestamps go backwards)"
            )
        j = int(np.argmax(steps > 0)) if n > 1 else 0
        has_step = n > 1 and bool(steps[j] > 0)
        if not has_step:
            raise ValidationError(
                f"{where(0)}: one row only; give --dt S for its interval"
                if n == 1
                else f"{where(0)}: one timestamp only; give --dt S for its interval"
            )
        first = float(t_run[j + 1] - t_run[j])
        if max_gap is not None:
            first = min(first, max_gap)
        with np.errstate(over="ignore", invalid="ignore"):
            t0 = float(t_run[0] - first)
    if dt is not None:
        intervals = _intervals(t_run)
    with np.errstate(over="ignore", invalid="ignore"):
        intervals[0] = t_run[0] - t0
    repeated = intervals == 0.0
    gap = intervals > max_gap if (max_gap is not None and dt is None) else np.zeros(n, bool)
    gap[0] = False
    stepped = ~repeated & ~gap
    a4 = spec.limits.rate_floors  # min(a_max, a_decel): the interval rule's rates
    ok = intervals_ok(rate_floor(a4), np.ascontiguousarray(intervals)) | ~stepped  # eq. (13)
    if not ok.all():
        r = int(np.argmax(~ok))
        label = "the --dt grid interval" if dt is not None else "t - previous t"
        rule = dt_message(label, float(intervals[r]), a4) or f"{label} is not a valid interval"
        raise ValidationError(f"{where(max(r, 1) if dt is None else r)}: {rule}")

    c_run = np.ascontiguousarray(cmd, dtype=np.float64)
    out = np.empty((n, k), order="F")  # columns contiguous: written without copies
    s_v = np.ones(n)
    s_a = np.ones(n)
    amp: Any = np.zeros(n, mask_dtype(k))
    rate: Any = np.zeros(n, mask_dtype(k))
    restarts: list[dict[str, float]] = []
    starts = [0, *np.flatnonzero(gap).tolist(), n]
    done = 0
    for a, b in itertools.pairwise(starts):
        if a == 0:
            restart(block, t0, x0, label="initial")
            first_row = 0
        else:  # restart after a gap from the logged value moved into the amplitude set (eq. 9,
            x, moved = feasible(spec.limits, c_run[a])  # issue 8's asymmetric box and balls)
            restart(block, float(t_run[a]), x)
            out[a] = x
            amp[a] = moved
            restarts.append(
                {
                    "row": a,
                    "t_before": float(t_run[a - 1]),
                    "t_after": float(t_run[a]),
                    "gap": float(intervals[a]),
                }
            )
            first_row = a + 1
        count = int(np.count_nonzero(stepped[first_row:b]))
        contiguous = count == b - first_row
        rows = None if contiguous else np.flatnonzero(stepped[first_row:b]) + first_row
        for lo in range(0, count, CHUNK):
            hi = min(lo + CHUNK, count)
            sl: Any = slice(first_row + lo, first_row + hi) if rows is None else rows[lo:hi]
            res = block.run(t_run[sl], c_run[sl])
            out[sl] = res.nu_s
            s_v[sl] = res.s_v
            s_a[sl] = res.s_a
            amp[sl] = res.amp_mask
            rate[sl] = res.rate_mask
            done += hi - lo
            if progress is not None:
                progress(done)
    if repeated.any():  # a repeated timestamp repeats the previous output
        src = np.where(repeated, 0, np.arange(n))
        np.maximum.accumulate(src, out=src)
        out = out[src]
    intervals[~stepped] = np.nan  # no interval on repeated and restart rows
    dts = intervals
    return WhatIf(
        t=t_run,
        command=cmd,
        nu_s=out,
        s_v=s_v,
        s_a=s_a,
        amp_mask=amp,
        rate_mask=rate,
        dt=dts,
        t0=t0,
        initial=x0,
        missing=missing,
        repeated=np.flatnonzero(repeated),
        restarts=restarts,
    )


def rate_use(x: FloatArray, x0: float, dt: FloatArray, a: float, d: float) -> tuple[Any, Any]:
    """Time each step of one axis needs under the rate rule, over its interval; and which steps brake.

    The rule of issue 8 item 3 for a step from p = x_(k−1) to n = x_k (x_(−1) = x0): same sign and
    growing, |n − p| / a; same sign and shrinking, |p − n| / d; through zero, |p| / d + |n| / a
    (brake to 0, then accelerate). A value > 1 breaks the rate limits (with d = a: |Δ/τ| > a,
    eq. 12). NaN where τ is NaN.

    Returns
    -------
    use : numpy.ndarray, shape (n,)
        Needed time / τ_k.
    braking : numpy.ndarray of bool, shape (n,)
        Steps that shrink the magnitude or cross zero (the deceleration limit d acts).
    """
    p = np.concatenate([[x0], x[:-1]])
    n = x
    cross = p * n < 0.0
    shrink = ~cross & (np.abs(n) < np.abs(p))
    need = np.where(shrink, np.abs(p - n) / d, np.abs(n - p) / a)
    need = np.where(cross, np.abs(p) / d + np.abs(n) / a, need)
    with np.errstate(invalid="ignore", divide="ignore"):
        return need / dt, shrink | cross


def axis_report(spec: BlockSpec, w: WhatIf) -> list[dict[str, Any]]:
    """Per-axis statistics of a `WhatIf` (see the module docstring), as JSON-ready dicts.

    The amplitude box is [nu_min, nu_max] (eq. 9; issue 8's asymmetric box): ``over_nu_max`` counts
    samples above nu_max, ``under_nu_min`` samples below nu_min. The rate counts use the rule of
    `rate_use` (a_max while a magnitude grows, a_decel while it shrinks, both through zero):
    ``over_a_max`` counts every step that breaks it, ``over_a_decel`` those of them that brake or
    cross zero. Rates |ν_k − ν_(k−1)| / τ_s are over the rows the block stepped (row 0 against the
    initial output); repeated and restart rows carry no interval and are left out. The fractions of
    time weight each stepped row with its interval. "After" counts allow a relative round-off of
    `RTOL`.
    """
    stepped = np.isfinite(w.dt)
    weights = np.where(stepped, w.dt, 0.0)
    total = float(weights.sum())
    lower, decel = spec.lower, spec.decel
    dt = w.dt
    rows = []
    for i, (name, unit) in enumerate(zip(spec.axes, spec.units, strict=True)):
        vmax, amax = float(spec.nu_max[i]), float(spec.a_max[i])
        vmin, dmax = float(lower[i]), float(decel[i])
        x0 = float(w.initial[i])
        lim = (vmax, vmin, amax, dmax)
        before = _counts(w.command[:, i], x0, dt, lim, 0.0)
        after = _counts(w.nu_s[:, i], x0, dt, lim, 1.0)
        counts = {}
        for when, r in (("before", before), ("after", after)):
            counts[f"over_nu_max_{when}"] = r.over_nu_max
            counts[f"under_nu_min_{when}"] = r.under_nu_min
            counts[f"over_a_max_{when}"] = r.over_a_max
            counts[f"over_a_decel_{when}"] = r.over_a_decel
        max_v_b, max_v_a = before.max_abs, after.max_abs
        max_a_b, max_a_a = before.max_rate, after.max_rate
        amp_i = ((w.amp_mask >> i) & 1).astype(bool)
        rate_i = ((w.rate_mask >> i) & 1).astype(bool)
        t_amp = float(weights[amp_i].sum())
        t_rate = float(weights[rate_i].sum())
        amp_i |= rate_i
        amp_i &= stepped
        longest, start = _longest_run(amp_i, weights)
        rows.append(
            {
                "axis": name,
                "unit": unit,
                "nu_max": vmax,
                "nu_min": vmin,
                "a_max": amax,
                "a_decel": dmax,
                "deadband": float(spec.band[i]),
                **counts,
                "max_abs_before": max_v_b,
                "max_abs_after": max_v_a,
                "max_rate_before": max_a_b,
                "max_rate_after": max_a_a,
                "time_amplitude_limited": t_amp / total if total else 0.0,
                "time_rate_limited": t_rate / total if total else 0.0,
                "longest_limited_s": longest,
                "longest_limited_from_t": float(w.t[start]) if start >= 0 else None,
            }
        )
    return rows


def group_report(spec: BlockSpec, w: WhatIf) -> list[dict[str, Any]]:
    """Per norm group (issue 8 item 4) of `spec`: the samples whose norm ‖ν_g‖ is over the group's
    nu_max and the stepped rows whose ‖Δν_g‖ / τ_s is over its a_max, before and after scaling, and
    the largest of both (row 0 steps from the initial output; "after" counts allow `RTOL`)."""
    stepped = np.isfinite(w.dt)
    rows = []
    for g in spec.limits.groups:
        idx = list(g.index)
        row: dict[str, Any] = {
            "axes": [spec.axes[i] for i in idx],
            "nu_max": g.nu_max,
            "a_max": g.a_max,
        }
        for when, tol in (("before", 0.0), ("after", 1.0)):
            v = (w.command if when == "before" else w.nu_s)[:, idx]
            norm = np.sqrt(np.einsum("ij,ij->i", v, v))
            change = np.diff(v, axis=0, prepend=w.initial[idx][None, :])
            with np.errstate(invalid="ignore"):
                rate = np.sqrt(np.einsum("ij,ij->i", change, change)) / w.dt
            rate_s = rate[stepped]
            row[f"over_nu_max_{when}"] = int(np.count_nonzero(norm > g.nu_max * (1 + tol * RTOL)))
            row[f"over_a_max_{when}"] = int(np.count_nonzero(rate_s > g.a_max * (1 + tol * RTOL)))
            row[f"max_norm_{when}"] = float(norm.max())
            row[f"max_norm_rate_{when}"] = float(rate_s.max()) if rate_s.size else 0.0
        rows.append(row)
    return rows


def limits_hold(axes: list[dict[str, Any]], groups: list[dict[str, Any]] | None = None) -> bool:
    """True when no "after" count of `axis_report` (and `group_report`) rows is non-zero."""
    keys = ("over_nu_max_after", "under_nu_min_after", "over_a_max_after")
    gkeys = ("over_nu_max_after", "over_a_max_after")
    return all(r[k] == 0 for r in axes for k in keys) and all(
        r[k] == 0 for r in groups or () for k in gkeys
    )


def group_table(groups: list[dict[str, Any]]) -> str:
    """Console lines of `group_report` rows (empty without groups)."""
    return "\n".join(
        f"group ({', '.join(r['axes'])}): norm <= {r['nu_max']:g}, its rate <= {r['a_max']:g}/s; "
        f"over before {r['over_nu_max_before']}+{r['over_a_max_before']}, after "
        f"{r['over_nu_max_after']}+{r['over_a_max_after']}; max norm {r['max_norm_before']:.4g} -> "
        f"{r['max_norm_after']:.4g}, max norm rate {r['max_norm_rate_before']:.4g} -> "
        f"{r['max_norm_rate_after']:.4g}"
        for r in groups
    )


def summary_table(axes: list[dict[str, Any]]) -> str:
    """The console table of `axis_report` rows (one line per axis)."""
    head = (
        f"{'axis':<12} {'limit':>15} {'over before':>12} {'over after':>11} {'max |v| before':>15} "
        f"{'after':>9} {'max rate before':>16} {'after':>9} {'amp time':>9} {'rate time':>9} "
        f"{'longest':>9}"
    )
    lines = [head, "-" * len(head)]
    for r in axes:
        lim = _limit_text(r)
        over_b = f"{r['over_nu_max_before'] + r['under_nu_min_before']}+{r['over_a_max_before']}"
        over_a = f"{r['over_nu_max_after'] + r['under_nu_min_after']}+{r['over_a_max_after']}"
        lines.append(
            f"{r['axis']:<12} {lim:>15} {over_b:>12} {over_a:>11} {r['max_abs_before']:>15.4g} "
            f"{r['max_abs_after']:>9.4g} {r['max_rate_before']:>16.4g} {r['max_rate_after']:>9.4g} "
            f"{100 * r['time_amplitude_limited']:>8.1f}% {100 * r['time_rate_limited']:>8.1f}% "
            f"{r['longest_limited_s']:>8.3g}s"
        )
    lines.append(
        "limit = nu_max / a_max (nu_min..nu_max / a_max, a_decel where asymmetric); over = samples "
        "outside the box + steps over the rate limits (before/after scaling)"
    )
    return "\n".join(lines)


def _limit_text(r: dict[str, Any]) -> str:
    nu = f"{r['nu_max']:g}" if r["nu_min"] == -r["nu_max"] else f"{r['nu_min']:g}..{r['nu_max']:g}"
    a = f"{r['a_max']:g}" if r["a_decel"] == r["a_max"] else f"{r['a_max']:g},{r['a_decel']:g}"
    return f"{nu} / {a}"
