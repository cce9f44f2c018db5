"""The airship experiment in simulation (paper §5, Fig. 6; spec §8.7) and the Table 3 / loop commands."""

from __future__ import annotations

import json

import numpy as np
import pytest

from velscale import realtime as _realtime
from velscale.analysis import experiment_summary
from velscale.cli import main
from velscale.cli.experiment_cmds import start_memory
from velscale.sim import paper_experiment, simulate
from velscale.sim.airship_loop import run_loop

A_MAX = np.array([0.1, 0.4, 0.4, 0.4])
NU_MAX = np.array([0.25, 0.2, 0.2, 0.2])


@pytest.fixture(scope="module")
def runs() -> dict[tuple[str, bool], object]:
    return {(m, noise): simulate(paper_experiment(m, noise=noise, seed=3))
            for m in ("I", "II", "saturation") for noise in (False, True)}  # fmt: skip


def _summary(result):  # type: ignore[no-untyped-def]
    sc = result.scenario
    return experiment_summary(result.t, result.nubar_s, result.tau, nu_max=sc.limits.nu_max,
                              a_max=sc.limits.a_max, t_start=sc.t_start,
                              start_memory=start_memory(result))  # fmt: skip


def test_scenario_is_the_papers() -> None:
    sc = paper_experiment("I", noise=False)
    np.testing.assert_array_equal(sc.limits.nu_max, NU_MAX)
    np.testing.assert_array_equal(sc.limits.a_max, A_MAX)
    np.testing.assert_array_equal(np.diag(sc.vehicle.S_act), [1, 0, 1, 0, 1, 1])
    assert sc.bumpless


@pytest.mark.parametrize("method", ["I", "II"])
def test_ramp_cruise_then_converge_without_noise(runs, method) -> None:  # type: ignore[no-untyped-def]
    r = runs[(method, False)]
    s = _summary(r)
    assert s.ramp_slope == pytest.approx(A_MAX[0], rel=0.02)  # u_s rises at a_1m ...
    assert s.ramp_start == pytest.approx(5.0, abs=0.5)  # ... right after T_start
    assert s.time_at_limit > 3.0  # ... then cruises at nu_1m
    e_p, _ = r.errors()
    e_norm = np.linalg.norm(e_p, axis=1)
    at_limit = (r.t >= r.scenario.t_start) & (np.abs(r.nubar_s[:, 0]) >= 0.995 * NU_MAX[0])
    assert e_norm[at_limit].min() > 0.2  # while the error is large
    assert e_norm[-1] < 0.02  # and the errors converge
    assert np.all(np.abs(r.nubar_s[r.active]) <= NU_MAX + 1e-12)


@pytest.mark.parametrize("method", ["I", "II", "saturation"])
@pytest.mark.parametrize("noise", [False, True])
def test_no_sway_force_ever(runs, method, noise) -> None:  # type: ignore[no-untyped-def]
    tau = runs[(method, noise)].tau
    assert np.all(tau[:, 1] == 0.0)  # tau_v: the airship has no sway actuator
    assert np.all(tau[:, 3] == 0.0)  # tau_p: roll is passive (spec §2 AIR)


@pytest.mark.parametrize("method", ["I", "II"])
def test_rate_limits_hold_with_noise(runs, method) -> None:  # type: ignore[no-untyped-def]
    r = runs[(method, True)]
    act = np.flatnonzero(r.active)
    # every step from the scaler's memory: clip(nu_hat) at the bumpless start, then its own output
    prev = np.vstack([start_memory(r), r.nubar_s[act[:-1]]])
    assert np.all(start_memory(r) != 0.0)  # the start really is bumpless (not from zero)
    d_nu = np.abs(r.nubar_s[act] - prev)
    bound = A_MAX * r.dt[act, None]  # the measured interval tau_s,k (eq. 13)
    assert np.all(d_nu <= bound * (1 + 1e-9) + 1e-12)
    assert _summary(r).rate_violations == (0, 0, 0, 0)


def test_saturation_jumps_at_t_start_without_noise(runs) -> None:  # type: ignore[no-untyped-def]
    s = _summary(runs[("saturation", False)])
    assert s.start_rate[0] == pytest.approx(NU_MAX[0] / 0.006, rel=1e-9)  # 0 -> nu_1m in one sample
    assert s.rate_violations[0] >= 1
    for method in ("I", "II"):
        assert _summary(runs[(method, False)]).start_rate[0] <= A_MAX[0] * (1 + 1e-9)


def test_saturation_breaks_the_rate_limits_with_noise(runs) -> None:  # type: ignore[no-untyped-def]
    s = _summary(runs[("saturation", True)])
    assert sum(s.rate_violations) > 100
    assert max(m / a for m, a in zip(s.max_rate, A_MAX, strict=True)) > 10


def test_rate_limits_cap_the_noise(runs) -> None:  # type: ignore[no-untyped-def]
    hf_i = np.array(_summary(runs[("I", True)]).hf_rms_nu_s)
    hf_sat = np.array(_summary(runs[("saturation", True)]).hf_rms_nu_s)
    assert np.all(hf_i[2:] < 0.8 * hf_sat[2:])  # q_s, r_s: the noisy, observer-driven axes
    peak_i = np.abs(runs[("I", True)].tau[:, 0]).max()
    peak_sat = np.abs(runs[("saturation", True)].tau[:, 0]).max()
    assert peak_sat > 3 * peak_i  # the start of saturation kicks tau_u


def test_noisy_runs_reproducible_from_seed() -> None:
    a = simulate(paper_experiment("I", seed=11, t_end=8.0))
    b = simulate(paper_experiment("I", seed=11, t_end=8.0))
    c = simulate(paper_experiment("I", seed=12, t_end=8.0))
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.eta_meas, b.eta_meas)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert a.t.shape != c.t.shape or not np.array_equal(a.eta_meas, c.eta_meas)
    assert np.std(np.diff(a.t)) > 0  # the sampling interval jitters


class _FakeTime:
    """Stands in for the `time` module of the harness: a clock that moves only when read or slept."""

    def __init__(self) -> None:
        self.now = 0.0

    def perf_counter(self) -> float:
        self.now += 2e-6
        return self.now

    def sleep(self, s: float) -> None:
        self.now += max(s, 0.0)


def test_table3_command_json(monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr(_realtime, "time", _FakeTime())
    assert main(["table3", "--iterations", "200", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["methods"]) == {"I", "II", "I-blocks", "II-qp"}
    for v in data["methods"].values():
        assert v["f_hz"] > 0
        assert v["sigma_s"] >= 0


def test_loop_command_reports(monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr(_realtime, "time", _FakeTime())
    rc = main(["loop", "--rate", "165", "--duration", "0.5", "--method", "I", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert rc == (0 if data["overruns"] == 0 else 3)
    assert data["steps"] + data["skipped_ticks"] == int(0.5 * 165)
    assert {"achieved_hz", "jitter_s", "overruns", "tracking"} <= set(data)


def test_run_loop_passes_measured_time(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    fake = _FakeTime()
    report, tracking = run_loop("II", rate=100.0, duration=6.0, clock=fake.perf_counter,
                                sleep=fake.sleep)  # fmt: skip
    assert report.steps == 600
    assert report.overruns == 0
    assert tracking["simulated_s"] == pytest.approx(5.99, abs=0.01)


def test_loop_rejects_unknown_method(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["loop", "--method", "III", "--duration", "0.1"]) == 2
    assert "method = 'III' must be one of" in capsys.readouterr().err


def test_experiment_command_compare_writes_files(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "exp"
    assert main(["experiment", "--compare", "--t-end", "10", "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["methods"]) == {"I", "II", "saturation", "I-jerk"}
    rows = data["against_I"]["laws"]  # issue 11: each law against method I
    assert set(rows) == {"I", "II", "saturation", "I-jerk"}
    assert rows["I"]["J_p_ratio"] == 1.0
    assert rows["I"]["hf_rms_tau_ratio"] == [1.0, 1.0, 1.0]
    # with the paper's noise the jerk bound removes most of the commanded rates' HF content
    assert rows["I-jerk"]["hf_rms_rate_ratio_mean"] < 0.5
    assert rows["saturation"]["hf_rms_rate_ratio_mean"] > 1.0
    rec = data["methods"]["I"]
    assert {"ramp_slope", "time_at_limit", "max_rate", "hf_rms_nu_s", "hf_rms_tau", "J_p", "J_o",
            "J_tau", "max_abs_tau_u"} <= set(rec)  # fmt: skip
    for name in ("experiment.json", "experiment_comparison.png", "experiment_I.png",
                 "experiment_saturation.npz"):  # fmt: skip
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "experiment.json").read_text())["methods"]["II"]["J_p"] > 0


def test_experiment_rejects_a_horizon_without_active_phase(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "none"
    assert main(["experiment", "--t-end", "3", "--out", str(out)]) == 2
    assert "--t-end = 3.0 s must exceed T_start" in capsys.readouterr().err
    assert not out.exists()  # nothing written before the input was checked
