"""The time-varying disturbance τ_dist(t) = τ_0 + A sin(2π f t) (spec §2), held per control period."""

from __future__ import annotations

import numpy as np
import pytest

from velscale.errors import ConfigError, ValidationError
from velscale.sim import Scenario, load_scenario, paper_simulation, simulate
from velscale.sim.simulate import disturbance_at

AMP = np.array([0.5, 0.0, 0.3, 0.0, 0.0, 0.1])


def test_disturbance_at_samples() -> None:
    sc = paper_simulation(tau_dist=[1, 0, 0, 0, 0, 0], dist_amplitude=AMP, dist_frequency=0.25)
    t = np.array([0.0, 1.0, 2.0, 3.0])
    d = disturbance_at(sc, t)
    np.testing.assert_allclose(d[:, 0], 1.0 + 0.5 * np.sin(2 * np.pi * 0.25 * t), atol=1e-15)
    np.testing.assert_allclose(d[1], [1.5, 0, 0.3, 0, 0, 0.1], atol=1e-15)  # sin(π/2) = 1
    np.testing.assert_allclose(d[2], [1.0, 0, 0, 0, 0, 0], atol=1e-15)  # sin(π) = 0
    still = paper_simulation(tau_dist=[1, 0, 0, 0, 0, 0], dist_amplitude=AMP)  # frequency 0
    np.testing.assert_array_equal(disturbance_at(still, t), np.tile([1, 0, 0, 0, 0, 0.0], (4, 1)))


def test_closed_loop_rejects_a_sinusoidal_disturbance() -> None:
    base = paper_simulation("I")
    quiet = simulate(base)
    shaken = simulate(base.replace(dist_amplitude=AMP, dist_frequency=0.1))
    assert not np.array_equal(quiet.eta, shaken.eta)  # the disturbance reaches the plant
    act = shaken.active
    assert np.all(np.abs(shaken.nubar_s[act]) <= 1.0 + 1e-12)
    assert np.all(np.abs(np.diff(shaken.nubar_s[act], axis=0)) <= 0.01 + 1e-12)
    m_q, m_s = quiet.metrics(30, 50), shaken.metrics(30, 50)
    assert m_s.J_p < 10 * max(m_q.J_p, 1e-3)  # the ESO absorbs it: still tracking in steady state
    assert m_s.J_p < 0.05


def test_round_trip_through_dict_and_toml(tmp_path) -> None:  # type: ignore[no-untyped-def]
    sc = paper_simulation(dist_amplitude=AMP, dist_frequency=0.2)
    back = Scenario.from_dict(sc.to_dict())
    np.testing.assert_array_equal(back.dist_amplitude, AMP)
    assert back.dist_frequency == 0.2
    p = tmp_path / "d.toml"
    p.write_text(
        "base = 'paper-simulation'\n[disturbance]\ntau_dist = [0, 0, 0, 0, 0, 0]\n"
        "amplitude = [0.5, 0, 0.3, 0, 0, 0.1]\nfrequency = 0.2\n"
    )
    sc2 = load_scenario(p)
    np.testing.assert_array_equal(sc2.dist_amplitude, AMP)
    assert sc2.dist_frequency == 0.2


def test_bad_values_named(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValidationError, match=r"dist_frequency = -1.0 must be >= 0 \(Hz\)"):
        paper_simulation(dist_frequency=-1.0)
    with pytest.raises(ValidationError, match=r"dist_amplitude\[2\] = nan must be finite"):
        paper_simulation(dist_amplitude=[0, 0, np.nan, 0, 0, 0])
    p = tmp_path / "bad.toml"
    p.write_text("base = 'paper-simulation'\n[disturbance]\nfrequency = -2\n")
    with pytest.raises(ConfigError, match=r"disturbance.frequency"):
        load_scenario(p)
