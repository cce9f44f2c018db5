"""Hypothesis: the what-if engine on random irregular logs (jitter, repeated stamps, gaps, NaN)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from velscale.logs.block import spec_from_options
from velscale.logs.whatif import axis_report, run_whatif


@st.composite
def logs(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, str, float]:
    n = draw(st.integers(3, 60))
    k = draw(st.integers(1, 4))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    dt = rng.choice([0.0, 1e-4, 0.01, 0.02, 0.05, 0.8], size=n, p=[0.1, 0.1, 0.4, 0.2, 0.1, 0.1])
    dt[1] = 0.02  # the first interval is a real one
    t = 100.0 + np.cumsum(dt)
    cmd = rng.normal(scale=draw(st.sampled_from([0.1, 1.0, 10.0])), size=(n, k))
    cmd[rng.random((n, k)) < 0.1] = np.nan
    return (
        t,
        cmd,
        draw(st.sampled_from(["I", "II", "saturation"])),
        draw(st.sampled_from([0.5, 1.0])),
    )


@settings(max_examples=150, deadline=None, derandomize=True)
@given(logs())
def test_limits_hold_on_every_stepped_row_and_repeats_hold(case: tuple) -> None:  # type: ignore[type-arg]
    t, cmd, method, max_gap = case
    k = cmd.shape[1]
    nu_max = np.linspace(0.5, 2.0, k)
    a_max = np.linspace(1.0, 4.0, k)
    spec = spec_from_options(tuple("abcd")[:k], nu_max.tolist(), a_max.tolist(), method)
    w = run_whatif(spec, t, cmd, where=str, max_gap=max_gap)
    assert np.all(np.abs(w.nu_s) <= nu_max * (1 + 1e-12))
    assert np.all(np.isfinite(w.nu_s))
    stepped = np.isfinite(w.dt)
    prev = np.vstack([w.initial[None, :], w.nu_s[:-1]])
    if method != "saturation":
        rate = np.abs(w.nu_s - prev)[stepped] / w.dt[stepped, None]
        assert np.all(rate <= a_max * (1 + 1e-9) + 1e-12)
    steps = np.diff(t)
    rep = np.flatnonzero(steps == 0) + 1
    np.testing.assert_array_equal(w.repeated, rep)
    np.testing.assert_array_equal(w.nu_s[rep], w.nu_s[rep - 1])
    assert [r["row"] for r in w.restarts] == (np.flatnonzero(steps > max_gap) + 1).tolist()
    assert w.missing.tolist() == np.isnan(cmd).sum(axis=0).tolist()
    for i, ax in enumerate(axis_report(spec, w)):
        assert ax["over_nu_max_after"] == 0
        assert 0.0 <= ax["time_amplitude_limited"] <= 1.0
        assert 0.0 <= ax["longest_limited_s"] <= float(np.nansum(w.dt)) + 1e-12
        assert ax["max_abs_after"] <= nu_max[i] * (1 + 1e-12)


def _need(p: np.ndarray, n: np.ndarray, a: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Issue 8 item 3's rule, elementwise, written out per case (not `whatif.rate_use`)."""
    out = np.empty_like(n)
    for idx in np.ndindex(n.shape):
        pi, ni, ai, di = p[idx], n[idx], a[idx[-1]], d[idx[-1]]
        if pi * ni < 0:
            out[idx] = abs(pi) / di + abs(ni) / ai
        elif abs(ni) >= abs(pi):
            out[idx] = abs(ni - pi) / ai
        else:
            out[idx] = abs(pi - ni) / di
    return out


@settings(max_examples=100, deadline=None, derandomize=True)
@given(logs(), st.booleans())
def test_asymmetric_box_and_a_decel_hold_and_the_report_counts_them(  # type: ignore[type-arg]
    case: tuple, deadband: bool
) -> None:
    t, cmd, method, max_gap = case
    k = cmd.shape[1]
    nu_max = np.linspace(0.5, 2.0, k)
    nu_min = -np.linspace(1.5, 0.3, k)
    a_max = np.linspace(1.0, 4.0, k)
    a_decel = np.linspace(5.0, 2.0, k)
    db = 0.2 * np.minimum(nu_max, -nu_min) if deadband else None
    spec = spec_from_options(
        tuple("abcd")[:k],
        nu_max.tolist(),
        a_max.tolist(),
        method,
        nu_min=nu_min.tolist(),
        a_decel=a_decel.tolist(),
        deadband=None if db is None else db.tolist(),
    )
    w = run_whatif(spec, t, cmd, where=str, max_gap=max_gap)
    assert np.all(w.nu_s <= nu_max * (1 + 1e-12))
    assert np.all(w.nu_s >= nu_min * (1 + 1e-12))
    stepped = np.isfinite(w.dt)
    prev = np.vstack([w.initial[None, :], w.nu_s[:-1]])
    if method != "saturation":
        use = _need(prev, w.nu_s, a_max, a_decel)[stepped] / w.dt[stepped, None]
        assert np.all(use <= 1 + 1e-9)
    rows = axis_report(spec, w)
    for i, ax in enumerate(rows):
        c = w.command[:, i]
        assert ax["over_nu_max_before"] == int(np.count_nonzero(c > nu_max[i]))
        assert ax["under_nu_min_before"] == int(np.count_nonzero(c < nu_min[i]))
        assert ax["under_nu_min_after"] == ax["over_nu_max_after"] == 0
        pc = np.r_[w.initial[i], c[:-1]]
        need = _need(pc[:, None], c[:, None], a_max[i : i + 1], a_decel[i : i + 1])[:, 0]
        with np.errstate(invalid="ignore"):
            over = need / w.dt > 1.0
        assert ax["over_a_max_before"] == int(np.count_nonzero(over[stepped]))
        if method != "saturation":
            assert ax["over_a_max_after"] == 0
