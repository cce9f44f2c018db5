"""The compiled batch (`velscale.sim._batch`, metrics inside the loop) against `simulate()` and its logs.

Runs are drawn from a sweep spec (varied initial pose, gains, limits, bumpless start, noise, jitter
and disturbance) and every column of the batch row is compared with the row reduced from the logs of
`simulate()` of the same scenario (`velscale.sweep.run._logged_row`), and the J's directly with
`SimResult.metrics` (both readings of e_o), to 1e-9 relative.
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

from velscale.scaling import ScalingLimits
from velscale.sim import _batch, paper_simulation, simulate
from velscale.sim.scenario import MeasurementNoise, SamplingJitter
from velscale.sweep import _adapter as ad
from velscale.sweep import parse_spec
from velscale.sweep.run import _logged_row, metric_columns, run_batch

#: Window edges on and between the samples (τ_s = 0.01 s).
WINDOWS = ((1.0, 4.0), (2.505, 3.9973))
TOL = 0.05


def drawn_scenarios(n: int = 6) -> list:
    """Scenarios of a sweep spec's runs (4-s horizons), every method."""
    spec = parse_spec({
        "scenario": {"base": "paper-simulation", "controller": {"t_start": 1.0},
                     "time": {"t_end": 4.0}},
        "methods": ["I", "II", "saturation"],
        "windows": [list(w) for w in WINDOWS],
        "samples": n,
        "seed": 11,
        "vary": [
            {"path": "eta0[0]", "dist": "uniform", "low": -8.0, "high": -2.0},
            {"path": "eta0[5]", "dist": "uniform", "low": -3.14, "high": 3.14},
            {"path": "adr_gains.omega_o", "dist": "log-uniform", "low": 15.0, "high": 35.0},
            {"path": "vfo_gains.k_p", "dist": "log-uniform", "low": 0.5, "high": 2.0},
            {"path": "limits.a_max", "op": "scale", "dist": "uniform", "low": 0.5, "high": 1.5},
            {"path": "bumpless", "dist": "choice", "values": [False, True]},
        ],
    })  # fmt: skip
    return [ad.build_scenario(r.document) for r in spec.runs()]


def noisy_jittered() -> list:
    base = paper_simulation("I", t_start=1.0, t_end=4.0)
    return [
        base.replace(
            method=m,
            seed=5,
            noise=MeasurementNoise(position_std=0.01, angle_std=0.005),
            jitter=SamplingJitter(kind="uniform", scale=0.003),
            dist_amplitude=np.array([0.5, 0.2, 0.0, 0.0, 0.0, 0.05]),
            dist_frequency=0.3,
        )
        for m in ("I", "II", "saturation")
    ]


def assert_rows_equal(batch: dict, logged: dict) -> None:
    assert batch["status"] == logged["status"]
    assert batch["message"] == logged["message"]
    for key in ("t_diverged", *metric_columns(WINDOWS)):
        a, b = batch[key], logged[key]
        if math.isnan(b):
            assert math.isnan(a), key
        else:
            assert a == pytest.approx(b, rel=1e-9, abs=1e-12), key


@pytest.mark.parametrize("make", [drawn_scenarios, noisy_jittered], ids=["drawn", "noisy"])
def test_batch_rows_equal_the_rows_of_simulate_logs(make):
    scenarios = make()
    rows = run_batch(scenarios, windows=WINDOWS, converge_tol=TOL)
    assert len(rows) == len(scenarios)
    for sc, row in zip(scenarios, rows, strict=True):
        assert_rows_equal(row, _logged_row(sc, WINDOWS, TOL, None))


def test_batch_metrics_equal_simresult_metrics_both_readings():
    scenarios = drawn_scenarios(2)[:4] + noisy_jittered()[:1]
    runs = [(sc, _batch.prepare(sc, WINDOWS, TOL)) for sc in scenarios]
    outcomes = _batch.run_metrics(runs)
    for sc, out in zip(scenarios, outcomes, strict=True):
        assert out.status == "ok"
        res = simulate(sc)
        for j, (lo, hi) in enumerate(WINDOWS):
            tan = res.metrics(lo, hi)
            aim = res.metrics(lo, hi, orientation="aim")
            assert out.metrics.J_p[j] == pytest.approx(tan.J_p, rel=1e-9)
            assert out.metrics.J_o[j] == pytest.approx(tan.J_o, rel=1e-9)
            assert out.metrics.J_tau[j] == pytest.approx(tan.J_tau, rel=1e-9)
            assert out.metrics.J_o_aim[j] == pytest.approx(aim.J_o, rel=1e-9)
        assert out.metrics.tau_peak[0] == pytest.approx(res.tau_peak, rel=1e-9)
        e_p, e_o = res.errors()
        assert out.metrics.e_p_final[0] == pytest.approx(np.linalg.norm(e_p[-1]), rel=1e-9)
        assert out.metrics.e_o_final[0] == pytest.approx(np.linalg.norm(e_o[-1]), rel=1e-9)


def test_diverged_run_keeps_its_partial_metrics_and_message():
    base = paper_simulation("I", t_start=1.0, t_end=3.0)
    sc = base.replace(adr_gains=dataclasses.replace(base.adr_gains, omega_c=1e6))
    logged = _logged_row(sc, WINDOWS[:1], TOL, None)
    assert logged["status"] == "diverged"
    (row,) = run_batch([sc], windows=WINDOWS[:1], converge_tol=TOL)
    assert row["status"] == "diverged"
    assert row["message"] == logged["message"]
    assert row["t_diverged"] == logged["t_diverged"]
    for key in ("tau_peak", "amp_ratio", "rate_ratio", "e_p_final", "e_o_final"):
        a, b = row[key], logged[key]
        assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-9), key
    assert math.isnan(row["J_p_1_4"])
    assert math.isnan(row["t_converge"])


def test_runs_the_batch_does_not_take_go_through_the_logs():
    base = paper_simulation("II", t_start=1.0, t_end=4.0)
    lim = ScalingLimits(nu_max=base.limits.nu_max * 0.5, a_max=base.limits.a_max)
    scheduled = base.replace(limit_schedule=((2.0, lim),))
    assert not _batch.eligible(scheduled)
    short = base.replace(t_end=3.5)  # the window (1, 4) is outside its samples
    assert not _batch.windows_inside(_batch.prepare(short, WINDOWS, TOL).inputs.t, WINDOWS)
    rows = run_batch([scheduled, short, base], windows=WINDOWS, converge_tol=TOL)
    assert_rows_equal(rows[0], _logged_row(scheduled, WINDOWS, TOL, None))
    assert rows[1]["status"] == "error"
    assert rows[1]["message"].startswith("metrics: ")
    assert_rows_equal(rows[2], _logged_row(base, WINDOWS, TOL, None))


def test_keep_traces_uses_the_logs_and_gives_the_same_metrics():
    sc = paper_simulation("saturation", t_start=1.0, t_end=4.0)
    (traced,) = run_batch([sc], windows=WINDOWS, converge_tol=TOL, keep_traces=0.5)
    (plain,) = run_batch([sc], windows=WINDOWS, converge_tol=TOL)
    assert traced["trace"]["t"].size == 9
    assert "trace" not in plain
    assert_rows_equal(plain, traced)


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="no JIT, plain lists")
def test_typed_lists_group_runs_by_record_layout():
    sc = paper_simulation("I", t_start=0.0, t_end=0.05)
    a = _batch.prepare(sc, WINDOWS[:0], TOL)
    b = _batch.prepare(sc, WINDOWS[:0], TOL)
    ro = a.eta_od.copy()
    ro.setflags(write=False)
    c = _batch.prepare(sc, WINDOWS[:0], TOL)._replace(eta_od=ro)
    groups = _batch._typed_lists([a, b, c])
    assert [len(g) for g in groups] == [2, 1]
    out = _batch.run_metrics([(sc, a), (sc, b), (sc, c)])
    assert [o.status for o in out] == ["ok"] * 3
    assert out[0].metrics.tau_peak[0] == out[2].metrics.tau_peak[0]


def test_a_task_split_into_several_compiled_calls_gives_the_same_rows(monkeypatch):
    import velscale.sweep.run as run_mod

    scenarios = drawn_scenarios(1) + noisy_jittered()[:1]
    calls = []
    real = _batch.run_metrics
    monkeypatch.setattr(_batch, "run_metrics", lambda runs: calls.append(len(runs)) or real(runs))
    whole = run_batch(scenarios, windows=WINDOWS, converge_tol=TOL)
    monkeypatch.setattr(run_mod, "BATCH_BYTES", 1)  # every run fills a call
    split = run_batch(scenarios, windows=WINDOWS, converge_tol=TOL)
    assert calls == [len(scenarios)] + [1] * len(scenarios)
    for a, b in zip(whole, split, strict=True):
        assert_rows_equal(a, b)
