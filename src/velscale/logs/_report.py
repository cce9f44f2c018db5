"""The compiled kernels of the what-if report (`velscale.logs.whatif.axis_report`): one pass per axis
for the counts and maxima, one for the longest limited stretch. Each does the same floating-point
operations, in the same order, as its numpy formulation (`velscale.logs.whatif.rate_use`, a cumulative
sum), so the report's numbers are the same bit for bit; ``tests/unit/test_logs_fast_paths.py`` pins
them together.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from velscale._jit import njit
from velscale._validate import FloatArray

__all__ = ["RTOL", "warm_report"]

#: Relative tolerance of the "over the limit" counts after scaling (float round-off reaches 1e-11).
RTOL = 1e-9


@njit
def _longest_run_kernel(flags: Any, weights: Any) -> Any:  # pragma: no cover (compiled)
    """`_longest_run` in one pass: the running sum of the flagged weights is the cumulative sum
    of ``where(flags, weights, 0)``, and a run's weight is its difference between the run's ends
    (the same additions in the same order as numpy's cumsum, so the same number)."""
    best = -np.inf
    best_start = -1
    total = 0.0
    start = -1
    at_start = 0.0
    for k in range(flags.shape[0]):
        if flags[k]:
            if start < 0:
                start = k
                at_start = total
            total += weights[k]
        elif start >= 0:
            length = total - at_start
            if length > best:
                best, best_start = length, start
            start = -1
    if start >= 0:
        length = total - at_start
        if length > best:
            best, best_start = length, start
    return (best, best_start) if best_start >= 0 else (0.0, -1)


def _longest_run(flags: Any, weights: FloatArray) -> tuple[float, int]:
    """Largest sum of `weights` over a run of consecutive True `flags`, and the run's first row
    (0.0 and -1 when no flag is set)."""
    length, start = _longest_run_kernel(flags, weights)
    return float(length), int(start)


class _AxisCounts(NamedTuple):
    """What `_axis_counts` finds on one axis of one stream (before or after scaling)."""

    over_nu_max: int  #: samples above nu_max (+ slack)
    under_nu_min: int  #: samples below nu_min (- slack)
    over_a_max: int  #: stepped rows whose step breaks the rate rule of `rate_use`
    over_a_decel: int  #: those of them that brake or cross zero
    max_abs: float  #: largest |v| over all rows
    max_rate: float  #: largest |v_k - v_(k-1)| / τ_k over the stepped rows (0 when none)


@njit
def _axis_counts(  # pragma: no cover (compiled)
    v: Any, x0: Any, dt: Any, vmax: Any, vmin: Any, a: Any, d: Any, slack: Any, rtol: Any
) -> Any:
    """One pass over one axis: the counts and maxima of `_AxisCounts` (`axis_report`).

    Row k steps from p = v_(k-1) (v_(-1) = x0) to v_k over τ_k = dt[k] (NaN: no step, left out of
    the rate figures). The step needs |p| / d + |v_k| / a through zero, |p - v_k| / d while the
    magnitude shrinks, |v_k - p| / a otherwise (`rate_use`, issue 8 item 3); it breaks the rule when
    need / τ_k > 1 + rtol. Same operations as `rate_use` and `_rates`, so the same numbers.
    """
    over_max = 0
    under_min = 0
    over_a = 0
    over_d = 0
    max_abs = 0.0
    max_rate = 0.0
    hi = vmax + slack
    lo = vmin - slack
    limit = 1.0 + rtol
    p = x0
    for k in range(v.shape[0]):
        x = v[k]
        if x > hi:
            over_max += 1
        if x < lo:
            under_min += 1
        m = abs(x)
        if m > max_abs:
            max_abs = m
        tau = dt[k]
        if tau == tau:  # a stepped row
            rate = abs(x - p) / tau
            if rate > max_rate:
                max_rate = rate
            if p * x < 0.0:  # through zero: brake to 0, then accelerate
                use = (abs(p) / d + m / a) / tau
                braking = True
            elif m < abs(p):  # the magnitude shrinks
                use = (abs(p - x) / d) / tau
                braking = True
            else:
                use = (abs(x - p) / a) / tau
                braking = False
            if use > limit:
                over_a += 1
                if braking:
                    over_d += 1
        p = x
    return over_max, under_min, over_a, over_d, max_abs, max_rate


def _counts(
    v: FloatArray, x0: float, dt: FloatArray, lim: tuple[float, float, float, float], tol: float
) -> _AxisCounts:
    vmax, vmin, a, d = lim
    slack = tol * RTOL * max(vmax, -vmin)
    res = _axis_counts(v, x0, dt, vmax, vmin, a, d, slack, tol * RTOL)
    return _AxisCounts(*res)


def warm_report() -> None:
    """Load the report's compiled kernels (two rows; `velscale.logs._preload`): a column of a
    C-ordered (commands: strided) and of an F-ordered (outputs: contiguous) array."""
    dt = np.full(2, 0.01)
    for column in (np.zeros((2, 2))[:, 0], np.zeros((2, 2), order="F")[:, 0]):
        _counts(column, 0.0, dt, (1.0, -1.0, 1.0, 1.0), 1.0)
    _longest_run(np.ones(1, bool), dt)
