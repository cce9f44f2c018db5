"""The airship through a slow zone (issue 8 item 8): u_s ramps down at a_decel, tracking resumes.

`velscale.sim.paper.paper_slow_zone`: ν_1m halves (0.25 → 0.125 m/s) from t = 30 s to 40 s with
a_decel = 0.05 m/s²; the reference runs at 0.15 m/s. The checks below read the logs directly (not
only through `slow_zone_summary`), with the limits in force at every sample.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from velscale.cli import main
from velscale.errors import ValidationError
from velscale.sim import load_scenario, simulate
from velscale.sim.paper import SLOW_ZONE, paper_experiment, paper_slow_zone
from velscale.sim.slow_zone import admissible_steps, limits_per_sample, slow_zone_summary

ROOT = Path(__file__).resolve().parents[2]
NU_IN, A_DECEL = 0.125, 0.05


@pytest.fixture(scope="module")
def runs() -> dict[tuple[str, bool], object]:
    return {(m, noise): simulate(paper_slow_zone(m, noise=noise))
            for m in ("I", "II", "saturation") for noise in (True, False)}  # fmt: skip


def _zone_index(r):  # type: ignore[no-untyped-def]
    t = r.t
    return int(np.searchsorted(t, SLOW_ZONE["t_in"])), int(np.searchsorted(t, SLOW_ZONE["t_out"]))


def test_the_preset_and_its_example_file() -> None:
    sc = paper_slow_zone("I")
    assert [t for t, _ in sc.limit_schedule] == [30.0, 40.0]
    zone, out = sc.limit_schedule[0][1], sc.limit_schedule[1][1]
    assert zone.nu_max[0] == 0.5 * sc.limits.nu_max[0] == NU_IN  # ν_1m halves
    assert zone.a_decel[0] == A_DECEL
    assert zone.a_max[0] == sc.limits.a_max[0]
    np.testing.assert_array_equal(out.nu_max, sc.limits.nu_max)
    np.testing.assert_array_equal(out.a_decel, sc.limits.a_decel)
    assert sc.trajectory.v == SLOW_ZONE["v"]
    # everything else is the paper's experiment
    base = paper_experiment("I").to_dict()
    mine = sc.to_dict()
    for key in ("vehicle", "gains", "initial", "noise", "jitter", "controller"):
        assert mine.get(key) == base.get(key), key
    assert load_scenario(ROOT / "examples" / "slow_zone.toml").to_dict() == mine
    # a shorter horizon drops the changes after it
    assert [t for t, _ in paper_slow_zone("I", t_end=35.0).limit_schedule] == [30.0]


@pytest.mark.parametrize("method", ["I", "II"])
@pytest.mark.parametrize("noise", [True, False])
def test_u_s_ramps_down_at_a_decel_without_a_jump(runs, method, noise) -> None:  # type: ignore[no-untyped-def]
    r = runs[(method, noise)]
    u, dt = r.nubar_s[:, 0], r.dt
    k_in, k_out = _zone_index(r)
    assert u[k_in - 1] > NU_IN + 0.02  # the airship enters the zone faster than its limit
    # the ramp: every step from the entry until u_s is in the new box is −a_decel τ_s, no larger
    over = np.flatnonzero(u[k_in:k_out] > NU_IN + 1e-12)
    k_end = k_in + int(over[-1]) + 1  # the first sample in the box for good
    du = np.diff(u[k_in - 1 : k_end + 1])
    assert np.all(np.abs(du) <= A_DECEL * dt[k_in : k_end + 1] * (1 + 1e-9))
    assert np.all(du < 0.0)  # down all the way
    at_decel = np.isclose(du[:-1], -A_DECEL * dt[k_in:k_end], rtol=1e-9, atol=0.0)
    # at a_decel (method I keeps the step's direction: near the box another axis's rate can bind
    # and shorten u's step too; method II clips per axis)
    assert at_decel.mean() > (0.85 if method == "I" else 0.999)
    assert 0.3 < r.t[k_end] - r.t[k_in] < 0.8  # (0.153 − 0.125) / 0.05 ≈ 0.57 s
    assert np.all(u[k_end:k_out] <= NU_IN + 1e-12)  # the amplitude limit from the ramp's end on
    assert np.all(u[k_in:] > 0.0)  # never a sign change
    # the rate rule (grow at a_max, shrink at a_decel, through 0 both) at every active sample
    _nu_max, _, a_max, a_decel = limits_per_sample(r.scenario, r.t)
    k = np.arange(np.flatnonzero(r.active)[0] + 1, r.t.size)
    assert admissible_steps(r.nubar_s[k - 1], r.nubar_s[k], a_max[k], a_decel[k], dt[k]).all()
    s = slow_zone_summary(r)
    assert s.ramp_end == r.t[k_end]
    assert s.ramp_slope == pytest.approx(-A_DECEL, rel=1e-9)
    assert s.ramp_max_rate_ratio <= 1 + 1e-9
    assert s.rate_violations == {"u": 0, "p": 0, "q": 0, "r": 0}
    assert s.amplitude_violations_in_zone == 0
    assert s.sign_changes == 0
    assert s.time_at_zone_limit > 8.0  # it flies at the zone's limit, the reference being faster


@pytest.mark.parametrize("method", ["I", "II", "saturation"])
def test_tracking_resumes_after_the_zone(runs, method) -> None:  # type: ignore[no-untyped-def]
    r = runs[(method, True)]
    s = slow_zone_summary(r)
    e = np.linalg.norm(r.errors()[0], axis=1)
    k_in, k_out = _zone_index(r)
    assert e[k_in] < 0.03  # tracking when it enters the zone
    assert 0.2 < e[k_out] < 0.3  # 10 s at 0.125 m/s behind a 0.15 m/s reference
    assert s.resume_after_exit < 9.0  # |e_p| < 1 cm to the end within 9 s of the exit
    assert np.all(e[r.t >= s.t_resume] < 0.01)
    assert e[r.t < s.t_resume][-1] >= 0.01  # the first sample of the stay below the bound


def test_the_run_before_the_zone_is_the_run_without_it(runs) -> None:  # type: ignore[no-untyped-def]
    r = runs[("I", True)]
    plain = simulate(r.scenario.replace(limit_schedule=()))
    k_in, _ = _zone_index(r)
    np.testing.assert_array_equal(r.nubar_s[:k_in], plain.nubar_s[:k_in])
    np.testing.assert_array_equal(r.eta[:k_in], plain.eta[:k_in])
    assert not np.array_equal(r.nubar_s[k_in], plain.nubar_s[k_in])


def test_saturation_jumps_into_the_zone(runs) -> None:  # type: ignore[no-untyped-def]
    s = slow_zone_summary(runs[("saturation", True)])
    assert s.ramp_duration == 0.0  # no rate limit: in the box at the first sample
    assert s.entry_step < -0.02  # a jump of ≈ −0.026 m/s in one 6-ms sample
    assert s.rate_violations["u"] > 0


def test_the_summary_sees_a_jump_and_a_sign_change(runs) -> None:  # type: ignore[no-untyped-def]
    r = runs[("I", False)]
    k_in, k_out = _zone_index(r)
    nu = r.nubar_s.copy()
    nu[k_in + 5, 0] = NU_IN  # a jump to the box in the middle of the ramp
    nu[k_out - 3, 0] = -0.01  # and a sign change inside the zone
    s = slow_zone_summary(dataclasses.replace(r, nubar_s=nu))
    assert s.rate_violations["u"] >= 3
    assert s.sign_changes == 2
    assert s.ramp_end == slow_zone_summary(r).ramp_end  # −0.01 lies inside [−0.125, 0.125]
    with pytest.raises(ValidationError, match="no slow zone"):
        slow_zone_summary(dataclasses.replace(r, scenario=r.scenario.replace(limit_schedule=())))
    with pytest.raises(ValidationError, match="bound"):
        slow_zone_summary(r, bound=0.0)


def test_admissible_steps_by_hand() -> None:
    a, d, tau = np.full((5, 1), 1.0), np.full((5, 1), 2.0), np.full(5, 0.1)
    prev = np.array([[0.5], [0.5], [0.5], [0.1], [0.1]])
    new = np.array([[0.6], [0.31], [0.29], [-0.05], [-0.09]])
    # grow by a·τ = 0.1 ok; shrink by 0.19 ≤ d·τ = 0.2 ok; by 0.21 no; through 0:
    # 0.1/2 + 0.05/1 = 0.1 ≤ τ ok; 0.1/2 + 0.09/1 = 0.14 > τ no
    np.testing.assert_array_equal(admissible_steps(prev, new, a, d, tau)[:, 0],
                                  [True, True, False, True, False])  # fmt: skip


def test_experiment_slow_zone_cli(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "zone"
    assert main(["experiment", "--slow-zone", "--method", "II", "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["scenario"] == "paper-slow-zone"
    assert data["method"] == "II"
    s = data["summary"]
    assert s["nu_in"] == NU_IN
    assert s["a_decel"] == A_DECEL
    assert s["ramp_slope"] == pytest.approx(-A_DECEL, rel=1e-9)
    assert s["rate_violations"] == {"u": 0, "p": 0, "q": 0, "r": 0}
    assert s["resume_after_exit"] < 9.0
    assert json.loads((out / "slow_zone.json").read_text()) == data
    written = sorted(p.name for p in out.iterdir())
    assert written == [
        "slow_zone.json",
        "slow_zone_II.npz",
        "slow_zone_II.png",
        "velscale-run.json",
    ]
    assert (out / "slow_zone_II.png").stat().st_size > 10_000
    text_out = tmp_path / "text"
    assert main(["experiment", "--slow-zone", "--no-noise", "--out", str(text_out)]) == 0
    assert "tracking: |e_p|" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--compare"], "drop --compare"),
        (["--t-end", "20"], "must exceed the zone entry"),
        (["--resume-bound", "-1"], "--resume-bound"),
        (["--method", "I-jerk"], "cannot run the slow zone"),
    ],
)
def test_experiment_slow_zone_bad_options(tmp_path, capsys, extra, message) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "o"
    assert main(["experiment", "--slow-zone", "--out", str(out), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists() or not any(p.suffix in (".npz", ".png") for p in out.iterdir())


def test_a_zone_to_the_end_of_the_run(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from velscale.plots.slow_zone import plot_slow_zone

    r = simulate(paper_slow_zone("I", noise=False, t_end=36.0))
    s = slow_zone_summary(r)
    assert np.isnan(s.t_out)
    assert np.isnan(s.e_exit)
    assert s.ramp_slope == pytest.approx(-A_DECEL, rel=1e-9)
    plot_slow_zone(r, tmp_path / "z.png", summary=s)
    assert (tmp_path / "z.png").stat().st_size > 10_000
