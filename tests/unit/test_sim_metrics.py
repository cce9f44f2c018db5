"""Performance indices J_p, J_o, J_τ (eq. 29-31) on signals with closed-form integrals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from velscale.errors import ValidationError
from velscale.sim.metrics import mean_over_window, performance_indices, tracking_errors


def test_linear_integrand_is_exact_on_any_window():
    t = np.linspace(0.0, 10.0, 101)
    # mean of t over [2.05, 7.3] (edges between samples) is the midpoint
    assert mean_over_window(t, t, 2.05, 7.3) == pytest.approx((2.05 + 7.3) / 2, rel=1e-13)


def test_jittered_grid_quadratic_converges():
    rng = np.random.default_rng(1)
    dt = 0.01 + rng.uniform(-0.003, 0.003, 6000)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    t = t[t <= 50.0]
    # (1/(T2-5)) ∫_5^T2 t^2 dt = (T2^3 - 5^3) / (3 (T2 - 5))
    t2 = float(t[-1])
    got = mean_over_window(t, t**2, 5.0, t2)
    assert got == pytest.approx((t2**3 - 125.0) / 3 / (t2 - 5.0), rel=1e-6)


def test_indices_closed_form():
    # e_p = [3cos t, 4 sin t, 0]... use |e_p| = 5 constant, e_o = [0, 0, c] with wrap, tau = [t, 0...]
    t = np.linspace(0.0, 50.0, 5001)
    eta_d = np.zeros((t.size, 6))
    eta = np.zeros((t.size, 6))
    eta[:, 0] = 3 * np.cos(t)
    eta[:, 1] = 4 * np.sin(t) * 0 + 4
    eta_d[:, 0] = 6 * np.cos(t)  # e_x = 3cos t, e_y = -4 -> |e_p| = sqrt(9cos^2 + 16)
    eta_d[:, 5] = 2 * math.pi + 0.25  # wrapped difference is 0.25 rad
    tau = np.zeros((t.size, 6))
    tau[:, 0] = 2.0
    tau[:, 5] = t  # |tau|^2 = 4 + t^2
    m = performance_indices(t, eta, eta_d, tau, 5.0, 50.0)
    # J_o: constant 0.25; J_tau: 4 + (50^3 - 5^3)/(3*45)
    assert m.J_o == pytest.approx(0.25, rel=1e-12)
    assert m.J_tau == pytest.approx(4.0 + (50.0**3 - 5.0**3) / 135.0, rel=1e-6)
    ref = np.mean(np.sqrt(9 * np.cos(np.linspace(5, 50, 2_000_001)) ** 2 + 16))
    assert m.J_p == pytest.approx(ref, rel=1e-5)
    assert m.as_dict()["T1"] == 5.0


def test_tracking_error_wraps_each_angle():
    eta = np.array([[0, 0, 0, 0.0, 0.1, -3.0]])
    eta_d = np.array([[1, 2, 2, 0.0, 0.1, 3.0]])
    e_p, e_o = tracking_errors(eta, eta_d)
    np.testing.assert_allclose(e_p, [[1, 2, 2]])
    np.testing.assert_allclose(e_o, [[0.0, 0.0, 6.0 - 2 * math.pi]])


def test_window_errors():
    t = np.linspace(0, 1, 11)
    with pytest.raises(ValidationError, match="T2"):
        mean_over_window(t, t, 0.5, 0.5)
    with pytest.raises(ValidationError, match="window"):
        mean_over_window(t, t, 0.0, 2.0)
