"""Experiment features measured on signals whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from velscale.analysis import experiment_summary, moving_average, ramp_slope
from velscale.errors import ValidationError


def _ramp_run(dt: float = 0.006, jitter: float = 0.0):
    rng = np.random.default_rng(1)
    n = int(60.0 / dt)
    steps = dt * (1.0 + jitter * rng.uniform(-1, 1, n))
    t = np.concatenate([[0.0], np.cumsum(steps)])[:n]
    u = np.clip(0.1 * (t - 5.0), 0.0, 0.25)  # ramp at 0.1 m/s^2 from T_start = 5 s, cruise at 0.25
    u[t > 40.0] = 0.1
    s = np.zeros((n, 4))
    s[:, 0] = np.where(t >= 5.0, u, 0.0)
    tau = np.zeros((n, 6))
    tau[:, 0] = 0.3 * s[:, 0]
    return t, s, tau


def test_ramp_slope_and_cruise_time() -> None:
    t, s, tau = _ramp_run(jitter=0.2)
    summ = experiment_summary(
        t, s, tau, nu_max=[0.25, 0.2, 0.2, 0.2], a_max=[0.1, 0.4, 0.4, 0.4], t_start=5.0
    )
    assert summ.ramp_slope == pytest.approx(0.1, rel=1e-3)
    assert summ.ramp_start == pytest.approx(5.25, abs=0.01)
    # at the limit from 7.5 s to 40 s
    assert summ.time_at_limit == pytest.approx(40.0 - 7.5, abs=0.05)
    assert summ.max_rate[0] == pytest.approx(0.1, rel=1e-6) or summ.rate_violations[0] > 0
    assert summ.max_abs_tau_u == pytest.approx(0.3 * 0.25)


def test_rate_violations_counted() -> None:
    t, s, tau = _ramp_run()
    # the drop to 0.1 m/s at 40 s is a jump: one violation on u, none elsewhere (the start at 5 s is
    # not counted: the scaler memory is not the logged dormant value there)
    summ = experiment_summary(t, s, tau, nu_max=0.25, a_max=[0.1, 0.4, 0.4, 0.4], t_start=5.0)
    assert summ.rate_violations == (1, 0, 0, 0)
    assert summ.max_rate[0] == pytest.approx(0.15 / 0.006, rel=1e-6)


def test_hf_rms_of_white_noise() -> None:
    rng = np.random.default_rng(2)
    n = 20000
    t = np.arange(n) * 0.006
    s = np.zeros((n, 4))
    s[:, 1] = 0.01 * rng.standard_normal(n)
    tau = np.zeros((n, 6))
    summ = experiment_summary(t, s, tau, nu_max=1.0, a_max=100.0, t_start=0.0, hf_window=0.5)
    assert summ.hf_rms_nu_s[1] == pytest.approx(0.01, rel=0.05)
    assert summ.hf_rms_nu_s[0] == 0.0
    d = summ.to_dict()
    assert set(d["hf_rms_nu_s"]) == {"u", "p", "q", "r"}
    assert set(d["hf_rms_tau"]) == {"u", "v", "w", "p", "q", "r"}


def test_moving_average_of_constant_and_line() -> None:
    x = np.full((50, 2), 3.0)
    np.testing.assert_allclose(moving_average(x, 7), 3.0)
    line = np.arange(50.0)
    np.testing.assert_allclose(moving_average(line, 5)[5:-5], line[5:-5])


def test_ramp_never_reaching_limit_is_nan() -> None:
    t = np.linspace(0, 1, 11)
    slope, _, _ = ramp_slope(t, 0.01 * t, 1.0)
    assert np.isnan(slope)


def test_bad_time_axis_named() -> None:
    t = np.array([0.0, 0.1, 0.1, 0.3])
    with pytest.raises(ValidationError, match=r"t\[2\] = 0.1 must be greater than t\[1\]"):
        experiment_summary(t, np.zeros((4, 4)), np.zeros((4, 6)), nu_max=1, a_max=1, t_start=0)
    s = np.zeros((4, 4))
    s[1, 2] = np.nan
    with pytest.raises(ValidationError, match=r"nubar_s\[1, 2\] = nan must be finite"):
        experiment_summary(np.arange(4.0), s, np.zeros((4, 6)), nu_max=1, a_max=1, t_start=0)


def test_start_step_measured_from_the_scaler_memory() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    s = np.zeros((t.size, 4))
    s[t >= 5.0 - 1e-9, 2] = 0.3  # a jump of 0.3 rad/s at T_start, constant afterwards
    tau = np.zeros((t.size, 6))
    kw = {"nu_max": 1.0, "a_max": 1.0, "t_start": 5.0}
    jump = experiment_summary(t, s, tau, **kw)  # zero start: the jump is a rate of 30 rad/s^2
    assert jump.start_rate[2] == pytest.approx(30.0)
    assert jump.rate_violations == (0, 0, 1, 0)
    held = experiment_summary(t, s, tau, start_memory=[0, 0, 0.3, 0], **kw)  # bumpless memory
    assert held.start_rate == (0.0, 0.0, 0.0, 0.0)
    assert held.rate_violations == (0, 0, 0, 0)
