"""A user's row kernel on any number of named axes (``register_law(..., any_axes=True)``, issue 8)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from velscale._jit import njit
from velscale.errors import ValidationError
from velscale.scaling import ScalingLimits, VelocityScaler, register_law, scale_law
from velscale.scaling.registry import unregister_law


@njit
def _clip_each_axis(c, prev, lim, dt, out):  # type: ignore[no-untyped-def]
    """Each of the n axes clipped to prev ± a_i dt (eq. 12-13), then to [nu_min, nu_max] (eq. 9)."""
    amp = 0
    rate = 0
    for i in range(len(c)):
        d = lim.a_max[i] * dt
        x = min(max(c[i], prev[i] - d), prev[i] + d)
        rate |= int(x != c[i]) << i
        amp |= int(c[i] > lim.nu_max[i] or c[i] < lim.nu_min[i]) << i
        out[i] = min(max(x, lim.nu_min[i]), lim.nu_max[i])
    return 1.0, 1.0, amp, rate


@pytest.fixture
def laws() -> Iterator[None]:
    register_law("each-axis", _clip_each_axis, any_axes=True)
    register_law("each-axis-4", _clip_each_axis)  # the same kernel, declared for 4 axes only
    yield
    unregister_law("each-axis")
    unregister_law("each-axis-4")


ROBOT = ScalingLimits(nu_max=[1.0, 0.5, 2.0], a_max=[0.5, 1.0, 4.0], axes=("vx", "vy", "wz"),
                      units=("m/s", "m/s", "rad/s"))  # fmt: skip


def _expected(c: np.ndarray, prev: np.ndarray, dt: float) -> np.ndarray:
    d = ROBOT.a_max * dt
    return np.clip(np.clip(c, prev - d, prev + d), ROBOT.nu_min, ROBOT.nu_max)


@pytest.mark.usefixtures("laws")
def test_a_law_registered_for_any_axes_runs_on_three_named_axes() -> None:
    rng = np.random.default_rng(4)
    c = rng.normal(scale=2.0, size=(50, 3))
    prev = rng.uniform(-1.0, 1.0, size=(50, 3)) * ROBOT.nu_max * 0.9
    batch = scale_law("each-axis", c, prev, ROBOT, 0.1)
    np.testing.assert_array_equal(batch.nu_s, _expected(c, prev, 0.1))
    for k in range(50):  # batch = rows
        row = scale_law("each-axis", c[k], prev[k], ROBOT, 0.1)
        np.testing.assert_array_equal(row.nu_s, batch.nu_s[k])
        assert row.rate_mask == batch.rate_mask[k]
        assert row.amp_mask == batch.amp_mask[k]
    block = VelocityScaler(ROBOT, "each-axis", nubar_s0=prev[0])  # class = law
    step = block.step(0.1, c[1])
    np.testing.assert_array_equal(step.nu_s, scale_law("each-axis", c[1], prev[0], ROBOT, 0.1).nu_s)
    with pytest.raises(ValidationError, match=r"shape \(\.\.\., 3\)"):
        scale_law("each-axis", np.zeros(4), np.zeros(4), ROBOT, 0.1)


@pytest.mark.usefixtures("laws")
def test_a_law_registered_for_four_axes_is_refused_on_three() -> None:
    for call in (
        lambda: scale_law("each-axis-4", np.zeros(3), np.zeros(3), ROBOT, 0.1),
        lambda: VelocityScaler(ROBOT, "each-axis-4"),
    ):
        with pytest.raises(ValidationError, match=r"takes 4 axes.*3 \(vx, vy, wz\).*any_axes=True"):
            call()
    paper = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=1.0)  # and runs on the paper's axes
    got = scale_law("each-axis-4", np.full(4, 2.0), np.zeros(4), paper, 0.1)
    np.testing.assert_array_equal(got.nu_s, np.full(4, 0.1))
