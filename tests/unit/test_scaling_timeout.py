"""Stale commands (issue 8, item 7): `VelocityScaler.tick` and `timeout`."""

from __future__ import annotations

import numpy as np
import pytest

from velscale.errors import ValidationError
from velscale.scaling import ScalingLimits, VelocityScaler

LIM = ScalingLimits(1.0, [0.5, 1, 1, 1], a_decel=[2.0, 1, 1, 1])
CMD = np.array([1.0, 0.0, 0.0, 0.0])
DT = 0.01


def _cruising(method: str, timeout: float | None) -> VelocityScaler:
    block = VelocityScaler(LIM, method, timeout=timeout)
    block.reset(0.0, [0.8, 0, 0, 0])
    block.step(DT, CMD)
    return block


@pytest.mark.parametrize("method", ["I", "II"])
def test_nav2_2633_stale_command_keeps_the_last_target_until_the_timeout(method: str) -> None:
    # Nav2 #2633: between commands the smoother must keep ramping toward the last command
    block = _cruising(method, timeout=0.5)
    ref = _cruising(method, timeout=None)
    run = VelocityScaler(LIM, method, timeout=0.5)  # run records its last sample as fresh too
    run.reset(0.0, [0.8, 0, 0, 0])
    run.run([DT], CMD[None, :])
    assert np.array_equal(run.tick(2 * DT).nu_s, _cruising(method, None).step(2 * DT, CMD).nu_s)
    for k in range(2, 40):
        a = block.tick(k * DT)
        b = ref.step(k * DT, CMD)
        assert not a.timed_out
        assert np.array_equal(a.nu_s, b.nu_s)  # the same as repeating the last command


@pytest.mark.parametrize("method", ["I", "II"])
def test_nav2_3481_timeout_brakes_at_a_decel_instead_of_sending_zero(method: str) -> None:
    # Nav2 #3481/#3512: on a timeout the output jumped to 0 instead of a deceleration ramp
    block = _cruising(method, timeout=0.1)
    prev = block.nubar_s[0]
    seen = []
    for k in range(2, 80):
        st = block.tick(k * DT)
        if k * DT - DT >= 0.1 - 1e-12:
            assert st.timed_out
            assert prev - st.nu_s[0] == pytest.approx(min(prev, 2.0 * DT))  # brakes at a_decel
        else:
            assert not st.timed_out
        assert st.nu_s[0] >= 0.0  # no sign flip
        seen.append(st.nu_s[0])
        prev = st.nu_s[0]
    assert seen[-1] == 0.0
    fresh = block.step(80 * DT, CMD)  # a fresh command ends the timeout
    assert not fresh.timed_out
    assert fresh.nu_s[0] == pytest.approx(0.5 * DT)


def test_tick_checks_time_and_the_timeout_is_validated() -> None:
    block = _cruising("I", timeout=0.2)
    with pytest.raises(ValidationError, match=r"t = 0.005 must be later than the previous sample"):
        block.tick(0.005)
    with pytest.raises(ValidationError, match=r"timeout = -1.0 must be >= 0 \(s"):
        VelocityScaler(LIM, timeout=-1.0)
    with pytest.raises(ValidationError, match=r"timeout = nan must be >= 0 \(s"):
        VelocityScaler(LIM, timeout=float("nan"))
    with pytest.raises(ValidationError, match=r"timeout = '1' is not numeric"):
        VelocityScaler(LIM, timeout="1")
    never = _cruising("I", timeout=float("inf"))
    for k in range(2, 500):  # timeout = inf: a tick never brakes
        assert not never.tick(k * DT).timed_out
    with pytest.raises(ValidationError, match=r"tick needs a block made with .*timeout=T"):
        _cruising("I", timeout=None).tick(0.5)
