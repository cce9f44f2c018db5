"""Limits changed in flight (issue 8, item 6): `VelocityScaler.set_limits` and the laws' ``ramp``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from velscale.errors import ValidationError
from velscale.scaling import ScalingLimits, VelocityScaler, scale_method_one, scale_method_two

FAST = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=[0.5, 1.0, 1.0, 1.0])
SLOW = ScalingLimits(nu_max=[0.3, 0.5, 0.5, 0.5], a_max=[0.5, 1.0, 1.0, 1.0])
DT = 0.01


def _cruise(method: str) -> VelocityScaler:
    block = VelocityScaler(FAST, method)
    block.reset(0.0, [1.0, 0.2, 0.0, -0.1])
    return block


def test_lowering_nu_max_while_cruising_no_longer_raises() -> None:
    # the failure measured in issue 8: after cruising at u = 1.0 m/s, nu_1m = 0.3 m/s raised
    prev = np.array([1.0, 0.2, 0.0, -0.1])
    with pytest.raises(ValidationError, match=r"nubar_s_prev\[0\] = 1.0 must lie in the amplitude"):
        scale_method_one(prev, prev, SLOW, DT)  # corrupted memory stays an error by default
    for law in (scale_method_one, scale_method_two):
        out = law(prev, prev, SLOW, DT, ramp=True).nu_s
        assert out[0] == pytest.approx(1.0 - 0.5 * DT)  # u decelerates at a_1m, no jump to 0.3
    block = _cruise("I")
    block.set_limits(SLOW)
    assert block.limits is SLOW
    assert block.step(DT, prev).nu_s[0] == pytest.approx(1.0 - 0.5 * DT)


@pytest.mark.parametrize("method", ["I", "II"])
def test_lowered_limit_mid_motion_ramps_without_jump_overshoot_or_sign_flip(method: str) -> None:
    # the Ruckig complaints (#44, #146, #45): limits lowered mid-motion must not make the output dip
    # below the new limit, jump, or change sign
    block = _cruise(method)
    block.set_limits(SLOW)
    cmd = np.array([1.0, 0.2, 0.0, -0.1])  # still asks for 1 m/s
    prev = block.nubar_s
    us = []
    for k in range(1, 301):
        nu = block.step(k * DT, cmd).nu_s
        assert np.all(np.abs(nu - prev) <= SLOW.a_max * DT * (1 + 1e-12))  # (12) at every sample
        assert nu[0] >= 0.3 - 1e-12  # never below the new limit: no dip, no overshoot
        assert np.all(np.sign(nu) * np.sign(cmd) >= 0)  # no sign flip
        us.append(nu[0])
        prev = nu
    u = np.array(us)
    assert np.all(np.diff(u) <= 0.0)  # the distance to the box never grows
    k_in = int(np.argmax(u <= 0.3))
    assert k_in == pytest.approx(0.7 / (0.5 * DT), abs=2)  # reached at the rate limit a_1m
    np.testing.assert_allclose(u[k_in:], 0.3, rtol=1e-12)  # (9) holds from then on


def test_a_target_of_the_other_sign_is_reached_through_zero_at_the_rate_limit() -> None:
    block = _cruise("II")
    block.set_limits(SLOW)
    prev = block.nubar_s
    for k in range(1, 401):
        nu = block.step(k * DT, np.array([-1.0, 0.0, 0.0, 0.0])).nu_s
        assert abs(nu[0] - prev[0]) <= 0.5 * DT * (1 + 1e-12)
        prev = nu
    assert prev[0] == pytest.approx(-0.3)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    method=st.sampled_from(["I", "II"]),
    seed=st.integers(0, 2**32 - 1),
    switch=st.integers(1, 40),
)
def test_set_limits_at_a_random_time_keeps_every_guarantee(
    method: str, seed: int, switch: int
) -> None:
    rng = np.random.default_rng(seed)
    lim_a = ScalingLimits(rng.uniform(0.2, 3.0, 4), rng.uniform(0.2, 5.0, 4))
    lim_b = ScalingLimits(rng.uniform(0.05, 3.0, 4), rng.uniform(0.2, 5.0, 4))
    block = VelocityScaler(lim_a, method)
    t, prev, lim = 0.0, np.zeros(4), lim_a
    dist_prev, inside = np.inf, False
    for k in range(120):
        if k == switch:
            block.set_limits(lim_b)
            lim, inside, dist_prev = lim_b, False, np.inf
        t += float(rng.uniform(0.002, 0.05))
        c = rng.normal(scale=2.0, size=4) * lim.nu_max
        st_ = block.step(t, c)
        dt = st_.dt
        nu = st_.nu_s
        assert np.all(np.abs(nu - prev) <= lim.a_max * dt * (1 + 1e-9) + 1e-300)  # (12)
        excess = np.maximum(np.abs(nu) - lim.nu_max, 0.0)
        dist = float(np.linalg.norm(excess))
        assert dist <= dist_prev * (1 + 1e-12) + 1e-12  # the distance to the box never grows
        inside = inside or dist == 0.0
        if inside:
            assert np.all(np.abs(nu) <= lim.nu_max * (1 + 1e-12))  # (9) once reached
        if method == "I" and dist > 0.0:  # on the segment from prev toward s_v c (direction kept)
            star = st_.s_v * c
            step, full = nu - prev, star - prev
            np.testing.assert_allclose(step, st_.s_a * full, rtol=1e-9, atol=1e-12)
        dist_prev, prev = dist, nu
