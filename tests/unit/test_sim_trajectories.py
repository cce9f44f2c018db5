"""Reference trajectories (eq. 24, 32) and desired angles (eq. 25-27, spec §7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from velscale.errors import ConfigError, ValidationError
from velscale.sim.trajectories import (
    ExperimentTrajectory,
    SimulationTrajectory,
    desired_angles,
    trajectory_from_dict,
    wrap_angle,
)

TRAJECTORIES = [
    SimulationTrajectory(),
    ExperimentTrajectory(),
    SimulationTrajectory(a_z=-0.5, w=0.3),
]


@pytest.mark.parametrize("traj", TRAJECTORIES, ids=lambda tr: tr.kind)
def test_derivatives_match_central_differences(traj):
    t = np.linspace(0.0, 60.0, 241)
    h = 1e-5
    ref, up, dn = traj(t), traj(t + h), traj(t - h)
    np.testing.assert_allclose(ref.dp, (up.p - dn.p) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(ref.ddp, (up.dp - dn.dp) / (2 * h), atol=1e-8)


def test_eq24_values_by_hand():
    w = math.pi / 25
    ref = SimulationTrajectory()(np.array([0.0, 12.5]))
    np.testing.assert_allclose(ref.p[0], [2.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(ref.dp[0], [0.0, 4 * w, 2 * w], atol=1e-15)
    # t = 12.5 s: wt = pi/2
    np.testing.assert_allclose(ref.p[1], [0.0, 4.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(ref.ddp[1], [0.0, -4 * w**2, 0.0], atol=1e-14)


def test_eq32_values_by_hand():
    ref = ExperimentTrajectory()(np.array([0.0, 20.0]))
    np.testing.assert_allclose(ref.p[0], [0.8, 0.0, 0.5], atol=1e-15)
    # t = 20 s: a = 0 so tanh a = 0, sech^2 a = 1; wt - pi/2 = 0
    np.testing.assert_allclose(ref.p[1], [2.8, 0.15 * math.tanh(3.0), 0.45], atol=1e-14)
    np.testing.assert_allclose(ref.dp[1], [0.1, 0.0225, -0.05 * math.pi / 40], atol=1e-15)
    np.testing.assert_allclose(ref.ddp[1], [0.0, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("sigma", [1, -1])
def test_desired_angles_point_body_axis_along_velocity(sigma):
    ref = SimulationTrajectory()(np.linspace(0.0, 50.0, 5001))
    eta_od, _rates = desired_angles(ref.dp, ref.ddp, sigma=sigma)
    phi, theta, psi = eta_od.T
    assert np.all(phi == 0.0)
    x_b = np.stack([np.cos(psi) * np.cos(theta), np.sin(psi) * np.cos(theta), -np.sin(theta)], 1)
    unit = sigma * ref.dp / np.linalg.norm(ref.dp, axis=1, keepdims=True)
    np.testing.assert_allclose(x_b, unit, atol=1e-12)
    # eq. 27 as printed agrees once psi_d is the azimuth (spec §7)
    den = ref.dp[:, 0] * np.cos(psi) + ref.dp[:, 1] * np.sin(psi)
    np.testing.assert_allclose(theta, np.arctan(-ref.dp[:, 2] / den), atol=1e-12)
    # continuous yaw, |theta_d| <= 45 deg for eq. 24 (spec §4.6)
    assert np.abs(np.diff(psi)).max() < 0.1
    assert np.abs(theta).max() <= math.pi / 4 + 1e-12
    assert psi[-1] - psi[0] == pytest.approx(sigma * 0 + 2 * math.pi, abs=1e-9)


def test_desired_angle_rates_match_finite_differences():
    traj = SimulationTrajectory()
    t = np.linspace(0.0, 50.0, 101)
    h = 1e-6
    _, rates = desired_angles(traj(t).dp, traj(t).ddp)
    up, _ = desired_angles(traj(t + h).dp, traj(t + h).ddp)
    dn, _ = desired_angles(traj(t - h).dp, traj(t - h).ddp)
    np.testing.assert_allclose(rates, (up - dn) / (2 * h), atol=1e-6)


def test_psi0_selects_branch_and_vertical_motion_holds_yaw():
    dp = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    eta_od, rates = desired_angles(dp, np.zeros((3, 3)), psi0=2 * math.pi)
    np.testing.assert_allclose(eta_od[:, 2], [2 * math.pi, 2 * math.pi, 2.5 * math.pi])
    assert eta_od[1, 1] == pytest.approx(-math.pi / 2)
    assert rates[1, 2] == 0.0


def test_wrap_angle_range():
    x = np.array([-math.pi, math.pi, 3 * math.pi, -3 * math.pi + 1e-3, 0.1, 7.0])
    w = wrap_angle(x)
    assert np.all(w > -math.pi)
    assert np.all(w <= math.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(x), atol=1e-12)
    assert w[0] == pytest.approx(math.pi)


def test_bad_inputs():
    with pytest.raises(ValidationError, match="sigma"):
        desired_angles(np.ones((2, 3)), np.ones((2, 3)), sigma=0)
    with pytest.raises(ValidationError, match="w = "):
        SimulationTrajectory(w=-1.0)
    with pytest.raises(ValidationError, match=r"t\[1\]"):
        SimulationTrajectory()([0.0, float("nan")])


def test_from_dict_round_trip_and_errors():
    traj = ExperimentTrajectory(v=0.2)
    again = trajectory_from_dict(traj.to_dict())
    assert isinstance(again, ExperimentTrajectory)
    assert again.v == 0.2
    with pytest.raises(ConfigError, match=r"trajectory\.kind = 'eq99'"):
        trajectory_from_dict({"kind": "eq99"})
    with pytest.raises(ConfigError, match=r"unknown key 'trajectory.ax' \(did you mean 'a_x'\?\)"):
        trajectory_from_dict({"kind": "eq24", "ax": 1.0})
    with pytest.raises(ConfigError, match=r"trajectory\.w"):
        trajectory_from_dict({"kind": "eq24", "w": 0.0})


def test_desired_attitude_is_desired_angles_without_the_rates() -> None:
    # what the simulator logs as η_d's angles: the same bits as desired_angles' first output
    from velscale.sim.trajectories import desired_attitude

    t = np.linspace(0.0, 50.0, 501)
    ref = SimulationTrajectory()(t)
    for sigma, psi0 in ((1, None), (-1, 7.0)):
        full, _ = desired_angles(ref.dp, ref.ddp, sigma=sigma, psi0=psi0)
        np.testing.assert_array_equal(desired_attitude(ref.dp, sigma=sigma, psi0=psi0), full)
    dp = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -1.0, 0.0]])  # a vertical sample
    np.testing.assert_array_equal(desired_attitude(dp), desired_angles(dp, np.zeros((3, 3)))[0])
