"""Independent oracles for the scaling laws: the DAQP QP solver (method II) and Ruckig (method I).

* DAQP solves the QP of eq. 20-22 (as corrected in spec §5.3) in its general form; the closed-form
  clip must agree to 1e-9.
* Ruckig's velocity interface with phase synchronisation, acceleration limits a_m and unbounded jerk
  moves all axes along the straight line from the current to the target velocity, with the slowest
  axis at its limit: after one cycle of length τ_s that is exactly method I's rate step (eq. 16-19)
  towards the prescaled target ν̄*_c.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from velscale.scaling import ScalingLimits, scale_method_one, scale_method_two, scale_method_two_qp

TOL = 1e-9


def _cases(n: int, seed: int):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    for _ in range(n):
        nu_max = rng.uniform(0.1, 3.0, 4)
        a_max = rng.uniform(0.1, 5.0, 4)
        lim = ScalingLimits(nu_max, a_max)
        scale = rng.choice([0.5, 2.0, 20.0])
        c = rng.normal(scale=scale, size=4) * nu_max
        prev = rng.uniform(-1.0, 1.0, 4) * nu_max
        dt = float(rng.uniform(1e-3, 0.5))
        yield lim, c, prev, dt


def test_method_two_equals_daqp() -> None:
    pytest.importorskip("daqp")
    worst = 0.0
    for lim, c, prev, dt in _cases(300, seed=20):
        closed = scale_method_two(c, prev, lim, dt)
        qp = scale_method_two_qp(c, prev, lim, dt)
        err = float(np.max(np.abs(closed.nu_s - qp.nu_s) / lim.nu_max))
        worst = max(worst, err)
        assert closed.s_v == pytest.approx(qp.s_v, rel=1e-14)
        assert closed.amp_mask == qp.amp_mask
    assert worst <= TOL


def test_daqp_batch_and_six_vectors() -> None:
    pytest.importorskip("daqp")
    lim = ScalingLimits([1.0, 0.5, 0.5, 0.5], [1.0, 2.0, 2.0, 2.0])
    rng = np.random.default_rng(4)
    c = rng.normal(size=(7, 4))
    dt = rng.uniform(0.01, 0.3, 7)
    qp = scale_method_two_qp(c, np.zeros(4), lim, dt)
    closed = scale_method_two(c, np.zeros(4), lim, dt)
    np.testing.assert_allclose(qp.nu_s, closed.nu_s, atol=TOL)
    np.testing.assert_array_equal(qp.rate_mask, closed.rate_mask)
    six = scale_method_two_qp(np.insert(c[0], 1, [5.0, 5.0]), np.zeros(6), lim, 0.1)
    assert six.nu_s.shape == (6,)
    assert six.nu_s[1] == six.nu_s[2] == 0.0


def _ruckig_step(prev, target, a_max, dt):  # type: ignore[no-untyped-def]
    ruckig = pytest.importorskip("ruckig")
    otg = ruckig.Ruckig(4, dt)
    inp = ruckig.InputParameter(4)
    out = ruckig.OutputParameter(4)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.synchronization = ruckig.Synchronization.Phase
    inp.current_position = [0.0] * 4
    inp.current_velocity = list(prev)
    inp.current_acceleration = [0.0] * 4
    inp.target_velocity = list(target)
    inp.target_acceleration = [0.0] * 4
    inp.max_velocity = [1e9] * 4
    inp.max_acceleration = list(a_max)
    inp.max_jerk = [math.inf] * 4
    result = otg.update(inp, out)
    assert result in (ruckig.Result.Working, ruckig.Result.Finished)
    return np.array(out.new_velocity)


def test_method_one_rate_step_equals_ruckig_velocity_interface() -> None:
    pytest.importorskip("ruckig")
    worst = 0.0
    limited = 0
    for lim, c, prev, dt in _cases(200, seed=21):
        one = scale_method_one(c, prev, lim, dt)
        target = one.s_v * c  # ν̄*_c of eq. (15): Ruckig does the rate part only
        got = _ruckig_step(prev, target, lim.a_max, dt)
        worst = max(worst, float(np.max(np.abs(got - one.nu_s) / lim.nu_max)))
        limited += one.s_a < 1.0
    assert worst <= TOL
    assert limited > 100  # most cases exercise the rate limit, not just "target reached"
