"""Scenarios: the paper presets, validation, TOML loading and its key-naming errors."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from velscale.errors import ConfigError, ValidationError
from velscale.sim import (
    ExperimentTrajectory,
    MeasurementNoise,
    SamplingJitter,
    Scenario,
    SimulationTrajectory,
    load_scenario,
    paper_experiment,
    paper_simulation,
    sample_times,
)
from velscale.vehicle import AIRSHIP, SIM

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _same(a: Scenario, b: Scenario) -> None:
    assert a.to_dict() == b.to_dict()


def test_paper_simulation_settings():
    sc = paper_simulation()
    assert sc.vehicle is SIM
    assert sc.method == "I"
    assert isinstance(sc.trajectory, SimulationTrajectory)
    np.testing.assert_array_equal(sc.limits.nu_max, 1.0)
    np.testing.assert_array_equal(sc.limits.a_max, 1.0)
    np.testing.assert_array_equal(sc.eta0, [-6, -6, -2, 0, 0, 0])
    assert (sc.t_end, sc.dt, sc.n_sub, sc.t_start, sc.sigma) == (50.0, 0.01, 5, 5.0, 1)
    assert sc.n_samples_nominal == 5001
    assert not sc.noise.enabled
    assert not sc.jitter.enabled
    assert not sc.bumpless


def test_paper_experiment_settings():
    sc = paper_experiment("II", seed=3)
    assert sc.vehicle is AIRSHIP
    assert sc.method == "II"
    assert isinstance(sc.trajectory, ExperimentTrajectory)
    np.testing.assert_allclose(sc.limits.nu_max, [0.25, 0.2, 0.2, 0.2])
    np.testing.assert_allclose(sc.limits.a_max, [0.1, 0.4, 0.4, 0.4])
    assert (sc.dt, sc.t_end, sc.seed, sc.bumpless) == (0.006, 60.0, 3, True)
    assert sc.noise.position_std == 1e-3
    assert sc.noise.angle_std == pytest.approx(math.radians(0.2))
    assert sc.jitter.enabled
    quiet = paper_experiment(noise=False)
    assert not quiet.noise.enabled
    assert not quiet.jitter.enabled


def test_replace_and_overrides_validate():
    sc = paper_simulation("sat", nominal_mass_scale=0.7)
    assert sc.method == "saturation"
    sc2 = dataclasses.replace(sc, method="2")
    assert sc2.method == "II"
    with pytest.raises(ValidationError, match="nominal_mass_scale"):
        sc.replace(nominal_mass_scale=-1.0)
    with pytest.raises(ValidationError, match="no field"):
        paper_simulation(kp=3)
    with pytest.raises(ValidationError, match="method = 'III'"):
        paper_simulation("III")
    with pytest.raises(ValidationError, match=r"eta0\[4\]"):
        paper_simulation(eta0=[0, 0, 0, 0, 1.56, 0])
    with pytest.raises(ValidationError, match="tau_dist must have shape"):
        paper_simulation(tau_dist=[1, 2])
    with pytest.raises(ValidationError, match="n_sub"):
        paper_simulation(n_sub=0)
    with pytest.raises(ValidationError, match="vehicle must be a RigidBody"):
        paper_simulation(vehicle="SIM")
    with pytest.raises(ValidationError, match="kind"):
        SamplingJitter(kind="gauss")
    with pytest.raises(ValidationError, match=r"angle_std = -1\.0 must be >= 0 \(rad\)"):
        MeasurementNoise(angle_std=-1.0)


def test_dict_round_trip():
    for sc in (paper_simulation("II", tau_dist=[1, 0.5, 0, 0, 0, 0.2]), paper_experiment()):
        _same(Scenario.from_dict(sc.to_dict()), sc)


def test_example_toml_reproduces_paper_simulation():
    _same(load_scenario(EXAMPLES / "paper_simulation.toml"), paper_simulation())
    _same(Scenario.from_toml(EXAMPLES / "paper_experiment.toml"), paper_experiment())


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            'base = "paper-simulation"\n[gains]\nkp = 1',
            r"unknown key 'gains\.kp' \(did you mean 'k_p'\?\)",
        ),
        (
            'base = "paper-simulation"\n[limits]\na_max = [1, 1, -1, 1]',
            r"limits\.a_max\[2\] = -1\.0 must be finite and > 0 \(rad/s\^2\)",
        ),
        (
            'base = "paper-simulation"\n[limits]\nnu_max = [1, 1, 1]',
            r"limits\.nu_max must be a scalar or have length 4, got shape \(3,\)",
        ),
        (
            'base = "paper-simulation"\n[initial]\neta0 = [0, 0, 0]',
            r"initial\.eta0 must have 6 entries",
        ),
        (
            'base = "paper-simulation"\n[initial]\neta0 = [0, 0, "a", 0, 0, 0]',
            r"initial\.eta0\[2\] = 'a' must be a number \(m\)",
        ),
        ('base = "paper-simulation"\n[time]\ndt = -0.01', r"time\.dt = -0\.01 must be > 0 \(s\)"),
        (
            'base = "paper-simulation"\n[time]\nn_sub = 2.5',
            r"time\.n_sub = 2\.5 must be an integer",
        ),
        ('base = "paper-simulation"\nmethod = "III"', r"method = 'III' must be one of"),
        ('base = "paper-simulation"\n[vehicle]\npreset = "BOAT"', r"vehicle\.preset = 'BOAT'"),
        ('base = "paper-simulation"\n[vehicle]\nm = 0', r"vehicle\.m = 0(\.0)? must be > 0 \(kg\)"),
        ('base = "paper-simulation"\n[vehicle]\nS_act = [1, 1]', r"vehicle\.S_act must have shape"),
        ('base = "paper-simulation"\n[vehicle]\nmass = 5', r"unknown key 'vehicle\.mass'"),
        (
            'base = "paper-simulation"\n[trajectory]\nkind = "eq24"\nw = -1',
            r"trajectory\.w = -1\.0 must be > 0",
        ),
        (
            'base = "paper-simulation"\n[controller]\nsigma = 2',
            r"controller\.sigma = 2 must be 1 or -1",
        ),
        (
            'base = "paper-simulation"\n[noise]\nangle_std = -0.1',
            r"noise\.angle_std = -0\.1 must be >= 0 \(rad\)",
        ),
        ('base = "paper-simulation"\n[jitter]\nkind = "gauss"', r"jitter\.kind = 'gauss'"),
        (
            'base = "paper-simulation"\n[timing]\ndt = 1',
            r"unknown key 'timing' \(did you mean 'time'\?\)",
        ),
        ('base = "paper-simulation"\ngains = 3', r"gains must be a table"),
        ('base = "paper-sim"', r"base = 'paper-sim' must be one of"),
        ("method = 'I'", r"vehicle is missing"),
        ('[vehicle]\npreset = "SIM"\n[limits]\nnu_max = 1\na_max = 1', r"trajectory is missing"),
        ("x = [1, 2", r"invalid TOML"),
    ],
)
def test_toml_errors_name_the_key(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message) as info:
        load_scenario(_write(tmp_path, text))
    assert str(tmp_path / "s.toml") in str(info.value)


def test_toml_minimal_without_base(tmp_path):
    text = """
method = "II"
[vehicle]
preset = "AIRSHIP"
BG = 0.2
[limits]
nu_max = 0.5
a_max = [0.1, 0.4, 0.4, 0.4]
[trajectory]
kind = "eq32"
[controller]
t_start = 1.0
[time]
t_end = 2.0
dt = 0.005
[noise]
angle_std_deg = 0.5
"""
    sc = load_scenario(_write(tmp_path, text))
    assert sc.method == "II"
    assert sc.vehicle.BG == 0.2
    assert sc.vehicle.m == AIRSHIP.m
    np.testing.assert_array_equal(sc.limits.nu_max, 0.5)
    assert sc.noise.angle_std == pytest.approx(math.radians(0.5))
    assert (sc.t_end, sc.dt) == (2.0, 0.005)


def test_sample_times_nominal_and_jittered():
    sc = paper_simulation(t_end=1.0, t_start=0.5)
    t = sample_times(sc, np.random.default_rng(0))
    np.testing.assert_array_equal(t, np.arange(101) * 0.01)
    sj = sc.replace(jitter=SamplingJitter(kind="uniform", scale=0.004))
    t1 = sample_times(sj, np.random.default_rng(5))
    t2 = sample_times(sj, np.random.default_rng(5))
    np.testing.assert_array_equal(t1, t2)
    d = np.diff(t1)
    assert t1[0] == 0.0
    assert t1[-1] == 1.0
    assert d.min() >= 0.002 - 1e-15  # min_fraction = 0.2
    assert d[:-1].min() >= 0.006 - 1e-15
    assert d.max() <= 0.014 + 0.002 + 1e-15
    big = sc.replace(jitter=SamplingJitter(kind="normal", scale=0.05, min_fraction=0.5))
    assert np.diff(sample_times(big, np.random.default_rng(1))).min() >= 0.005 - 1e-15


def test_nominal_vehicle_field_and_toml(tmp_path):
    heavy = SIM.replace(m=6.5)
    sc = paper_simulation(nominal_vehicle=heavy)
    _same(Scenario.from_dict(sc.to_dict()), sc)
    assert Scenario.from_dict(sc.to_dict()).nominal_vehicle.m == 6.5
    text = 'base = "paper-simulation"\n[nominal_vehicle]\nm = 6.5\n'
    loaded = load_scenario(_write(tmp_path, text))
    assert loaded.nominal_vehicle.m == 6.5
    assert loaded.vehicle.m == SIM.m
    with pytest.raises(ValidationError, match="nominal_vehicle must be a RigidBody"):
        paper_simulation(nominal_vehicle="SIM")
    with pytest.raises(ConfigError, match=r"unknown key 'nominal_vehicle\.mass'"):
        load_scenario(_write(tmp_path, 'base = "paper-simulation"\n[nominal_vehicle]\nmass = 1\n'))


@pytest.mark.parametrize("name", ["../escape", "a/b", "a\\b", "", ".hidden", "x y", "é", "a" * 101])
def test_name_must_be_a_safe_file_stem(name):
    with pytest.raises(ValidationError, match=r"name = .* must be 1-100 characters"):
        paper_simulation(name=name)


def test_name_accepts_letters_digits_dash_underscore_dot():
    assert paper_simulation(name="run-1_v2.0").name == "run-1_v2.0"
    with pytest.raises(ValidationError, match="name = 3 must be a string"):
        paper_simulation(name=3)


def test_toml_name_escaping_out_is_rejected(tmp_path):
    with pytest.raises(ConfigError, match=r"s\.toml: name = '\.\./escape' must be") as info:
        load_scenario(_write(tmp_path, 'base = "paper-simulation"\nname = "../escape"\n'))
    assert str(tmp_path / "s.toml") in str(info.value)
    with pytest.raises(ConfigError, match="name = 3 must be a string"):
        load_scenario(_write(tmp_path, 'base = "paper-simulation"\nname = 3\n'))


def test_huge_horizon_is_rejected_before_allocating():
    with pytest.raises(
        ValidationError, match=r"gives 1e\+14 control samples, more than 5e\+07"
    ) as info:
        paper_simulation(t_end=1e12)
    assert "GB" in str(info.value)
    from velscale.sim.scenario import MAX_SAMPLES

    ok = paper_simulation(t_end=(MAX_SAMPLES - 1) * 0.01)  # validating does not allocate the logs
    assert ok.n_samples_nominal == MAX_SAMPLES


def test_t_start_must_precede_t_end():
    with pytest.raises(ValidationError, match=r"t_start = 5\.0 must be < t_end = 4\.0 \(s\)"):
        paper_simulation(t_end=4.0)
    with pytest.raises(ValidationError, match=r"t_start = 5\.0 must be < t_end = 5\.0"):
        paper_simulation(t_end=5.0)
    assert paper_simulation(t_end=4.0, t_start=0.0).t_start == 0.0


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"seed": math.inf}, r"seed = inf must be a finite integer >= 0"),
        ({"seed": -1}, r"seed = -1 must be an integer >= 0"),
        ({"seed": True}, r"seed = True must be an integer >= 0, not a bool"),
        ({"seed": 1.5}, r"seed = 1\.5 must be a finite integer"),
        ({"n_sub": math.nan}, r"n_sub = nan must be a finite integer >= 1"),
        ({"n_sub": True}, r"n_sub = True must be an integer >= 1, not a bool"),
        ({"t_end": True}, r"t_end = True must be a number, not a bool \(s\)"),
        ({"dt": True}, r"dt = True must be a number, not a bool \(s\)"),
        ({"t_start": False}, r"t_start = False must be a number, not a bool \(s\)"),
        ({"nominal_mass_scale": True}, r"nominal_mass_scale = True must be a number, not a bool"),
        ({"eta0": [True, 0, 0, 0, 0, 0]}, r"eta0 = .* must be numbers, not bools"),
        ({"tau_dist": np.zeros(6, dtype=bool)}, r"tau_dist = .* must be numbers, not bools"),
        ({"sigma": np.True_}, r"sigma = .* must be \+1 or -1"),
    ],
)
def test_numeric_fields_reject_non_numbers(overrides, message):
    with pytest.raises(ValidationError, match=message):
        paper_simulation(**overrides)


def test_sub_objects_reject_bools():
    with pytest.raises(ValidationError, match="position_std = True must be a number, not a bool"):
        MeasurementNoise(position_std=True)
    with pytest.raises(ValidationError, match="scale = True must be a number, not a bool"):
        SamplingJitter(kind="normal", scale=True)
    with pytest.raises(ValidationError, match="w = True must be a number, not a bool"):
        SimulationTrajectory(w=True)
    with pytest.raises(ValidationError, match="v = False must be a number, not a bool"):
        ExperimentTrajectory(v=False)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[limits]\nnu_max = 1e-310", r"limits\.nu_max\[0\] = 1e-310 must be >= .*a normal float"),
        ("[limits]\na_max = [1, 1, 1, 1e-320]", r"limits\.a_max\[3\] = 1e-320 must be"),
        ("[initial]\neta0 = [0, 0, 0, 0, 1.56, 0]", r"initial\.eta0\[4\] = 1\.56 must satisfy"),
        (
            "[time]\nt_end = 1e12",
            r"time\.t_end = 1e\+12 with dt = 0\.01 gives 1e\+14 control samples",
        ),
        ("[time]\nt_end = 0.001", r"time\.t_end = 0\.001 must be >= dt = 0\.01 \(s\)"),
        ("[controller]\nt_start = 60.0", r"controller\.t_start = 60\.0 must be < t_end = 50\.0"),
        ("[trajectory]\nkind = 'eq24'\nw = true", r"trajectory\.w = True must be a number"),
    ],
)
def test_toml_errors_from_sub_objects_name_file_and_key(tmp_path, text, message):
    path = _write(tmp_path, 'base = "paper-simulation"\n' + text + "\n")
    with pytest.raises(ConfigError, match=message) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}: ")
