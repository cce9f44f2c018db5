"""Asymmetric box, deceleration limit and deadband (issue 8 items 2, 3, 5): hand-worked cases,
validation, and the Nav2 velocity-smoother failures pinned by name."""

from __future__ import annotations

import numpy as np
import pytest

from velscale.errors import ValidationError
from velscale.scaling import (
    ScalingLimits,
    VelocityScaler,
    scale_method_one,
    scale_method_two,
    scale_saturation,
)

Z4 = np.zeros(4)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"nu_min": [0.1, -1, -1, -1]}, r"nu_min\[0\] = 0.1 must be <= 0 \(m/s\)"),
        ({"nu_min": [-1, np.nan, -1, -1]}, r"nu_min\[1\] = nan must be finite and <= 0 \(rad/s\)"),
        ({"a_decel": [1, 1, 0, 1]}, r"a_decel\[2\] = 0.0 must be finite and > 0 \(rad/s\^2\)"),
        ({"a_decel": "fast"}, r"a_decel = 'fast' is not numeric"),
        (
            {"deadband": [-0.1, 0, 0, 0]},
            r"deadband\[0\] = -0.1 must be >= 0 and < min\(nu_max\[0\]",
        ),
        (
            {"deadband": [0, 0, 0, 1.0]},
            r"deadband\[3\] = 1.0 must be >= 0 and < .* = 1.0 \(rad/s\)",
        ),
        (
            {"nu_min": [-0.2, -1, -1, -1], "deadband": [0.3, 0, 0, 0]},
            r"deadband\[0\] = 0.3 must be >= 0 and < min\(nu_max\[0\], -nu_min\[0\]\) = 0.2",
        ),
        ({"nu_min": [True, -1, -1, -1]}, r"nu_min\[0\] = True must be a real number, not a bool"),
    ],
)
def test_new_limit_fields_are_validated_with_field_index_value_and_unit(kwargs, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValidationError, match=message):
        ScalingLimits(1.0, 1.0, **kwargs)


def test_the_paper_box_given_explicitly_is_the_paper_path() -> None:
    a = ScalingLimits([1.0, 0.5, 0.5, 0.5], [1.0, 2, 2, 2])
    b = ScalingLimits(
        [1.0, 0.5, 0.5, 0.5], [1.0, 2, 2, 2], nu_min=[-1.0, -0.5, -0.5, -0.5], a_decel=[1.0, 2, 2, 2],
        deadband=0.0,
    )  # fmt: skip
    assert not b.kernel.general
    c = np.array([2.0, -0.3, 0.4, 0.1])
    for law in (scale_method_one, scale_method_two):
        assert np.array_equal(law(c, Z4, a, 0.05).nu_s, law(c, Z4, b, 0.05).nu_s)


@pytest.mark.parametrize("law", [scale_method_one, scale_method_two])
def test_general_path_with_the_paper_limits_equals_the_paper_path(law) -> None:  # type: ignore[no-untyped-def]
    # a deadband far below every command switches to the general kernel with the paper's limits
    paper = ScalingLimits([1.0, 0.5, 0.5, 0.5], [1.0, 2, 2, 2])
    general = ScalingLimits([1.0, 0.5, 0.5, 0.5], [1.0, 2, 2, 2], deadband=1e-300)
    assert general.kernel.general
    rng = np.random.default_rng(5)
    c = rng.normal(scale=1.5, size=(500, 4)) * paper.nu_max
    prev = rng.uniform(-1, 1, size=(500, 4)) * paper.nu_max
    dt = rng.uniform(0.001, 0.3, 500)
    x, y = law(c, prev, paper, dt), law(c, prev, general, dt)
    np.testing.assert_allclose(y.nu_s, x.nu_s, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(y.s_v, x.s_v, rtol=1e-12)
    np.testing.assert_array_equal(y.amp_mask, x.amp_mask)
    for k in range(0, 500, 37):  # batch = rows on the general path
        row = law(c[k], prev[k], general, float(dt[k]))
        assert np.array_equal(row.nu_s, y.nu_s[k])


def test_asymmetric_box_prescale_keeps_the_direction() -> None:
    lim = ScalingLimits([1.0, 0.5, 0.5, 0.5], 10.0, nu_min=[-2.0, -0.5, -0.5, -0.5])
    c = np.array([-4.0, 0.5, 0.0, 0.0])  # u at twice its lower limit: s_v = 1/2
    st = scale_method_one(c, Z4, lim, 1.0)
    assert st.s_v == 0.5
    np.testing.assert_array_equal(
        st.nu_s, [-2.0, 0.25, 0.0, 0.0]
    )  # descends at 2 m/s, direction kept
    np.testing.assert_array_equal(scale_saturation(c, None, lim).nu_s, [-2.0, 0.5, 0.0, 0.0])


def test_a_step_through_zero_brakes_at_a_decel_then_accelerates_at_a_max() -> None:
    # p = 0.1, a = 1, d = 2, τ = 0.1: 0.05 s to brake to 0, 0.05 s at a → −0.05 (the rule)
    lim = ScalingLimits(1.0, 1.0, a_decel=2.0)
    prev = np.array([0.1, 0.0, 0.0, 0.0])
    st = scale_method_two(np.array([-1.0, 0, 0, 0]), prev, lim, 0.1)
    assert st.nu_s[0] == pytest.approx(-0.05, rel=1e-15)
    assert st.rate_mask == 0b0001
    st1 = scale_method_one(np.array([-1.0, 0, 0, 0]), prev, lim, 0.1)
    assert st1.nu_s[0] == pytest.approx(-0.05, rel=1e-15)  # one axis: the same point
    assert st1.s_a == pytest.approx(0.15 / 1.1)


def test_nav2_3526_negative_speed_brakes_at_a_decel_and_speeds_up_at_a_max() -> None:
    # Nav2 #3526: accel and decel were swapped for negative speeds
    lim = ScalingLimits(1.0, [0.5, 1, 1, 1], a_decel=[2.0, 1, 1, 1])
    prev = np.array([-0.5, 0.0, 0.0, 0.0])
    for law in (scale_method_one, scale_method_two):
        braking = law(np.zeros(4), prev, lim, 0.01).nu_s[0]
        assert braking == pytest.approx(-0.5 + 2.0 * 0.01)  # |u| shrinks: a_decel
        faster = law(np.array([-1.0, 0, 0, 0]), prev, lim, 0.01).nu_s[0]
        assert faster == pytest.approx(-0.5 - 0.5 * 0.01)  # |u| grows: a_max


def test_nav2_3699_deadband_applies_to_the_command_so_a_ramp_from_rest_is_never_stuck_at_zero() -> (
    None
):
    # Nav2 #3699: a deadband on the output kept a slow ramp from rest at 0 forever
    lim = ScalingLimits(1.0, 1.0, deadband=0.1)
    for method in ("I", "II"):
        block = VelocityScaler(lim, method)
        u = [block.step(0.01 * k, np.array([0.5, 0.0, 0.0, 0.0])).nu_s[0] for k in range(1, 21)]
        np.testing.assert_allclose(u, 0.01 * np.arange(1, 21), rtol=1e-12)  # ramps from 0
        assert block.step(0.21, np.array([0.05, 0.0, 0.0, 0.0])).nu_s[0] == pytest.approx(0.19)
        # a command inside the deadband is 0: the output brakes toward 0 at the rate limit


def test_limits_from_a_table_name_the_key() -> None:
    from velscale.scaling import limits_from_mapping

    lim = limits_from_mapping(
        {"axes": ["u", "p", "q", "r"], "nu_max": [1, 0.5, 0.5, 0.5], "a_max": 2, "a_decel": 4,
         "nu_min": [-2, -0.5, -0.5, -0.5], "deadband": 0.01, "groups": []}
    )  # fmt: skip
    np.testing.assert_array_equal(lim.a_decel, [4.0] * 4)
    assert lim.kernel.general
    cases = [
        ({"nu_max": 1}, r"^limits\.a_max is missing"),
        (
            {"nu_max": 1, "a_max": 1, "speed": 2},
            r"^limits\.speed: unknown key \(allowed: axes, units",
        ),
        (
            {"nu_max": 1, "a_max": 1, "a_decel": [1, 1, 0, 1]},
            r"^limits\.a_decel\[2\] = 0.0 must be",
        ),
        ({"nu_max": "1", "a_max": 1}, r"^limits\.nu_max = '1' is not numeric"),
        ({"nu_max": 1, "a_max": 1, "axes": ["vx", "vx"]}, r"^limits\.axes\[1\] = 'vx' is rep"),
        (
            {"nu_max": 1, "a_max": 1, "groups": [{"axes": ["u"]}]},
            r"^limits\.groups\[0\]\.nu_max is",
        ),
        ({"nu_max": 1, "a_max": 1, "units": ["m/s"] * 4}, r"^limits\.units = .* needs axes"),
    ]
    for data, message in cases:
        with pytest.raises(ValidationError, match=message):
            limits_from_mapping(data)
    with pytest.raises(ValidationError, match=r"^zone\.toml must be a table"):
        limits_from_mapping([1, 2], where="zone.toml")


def test_reset_checks_the_asymmetric_box_not_its_symmetric_hull() -> None:
    """Found in issue 9's limits file: reset tested |x| <= nu_max, refusing -1.5 in [-2, 1] and
    accepting 1.5 outside it."""
    lim = ScalingLimits([1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0], nu_min=[-2.0, -1.0, -1.0, -1.0])
    block = VelocityScaler(lim)
    block.reset(0.0, [-1.5, 0.0, 0.0, 0.0])
    with pytest.raises(
        ValidationError, match=r"nubar_s0\[0\] = 1.5 must lie in the amplitude box \[-2.0, 1.0\]"
    ):
        block.reset(0.0, [1.5, 0.0, 0.0, 0.0])
    with pytest.raises(ValidationError, match=r"\[-2.0, 1.0\]"):
        scale_method_one(np.zeros(4), np.array([-2.5, 0.0, 0.0, 0.0]), lim, 0.1)


def test_nu_min_zero_is_accepted_with_a_deadband_below_nu_max() -> None:
    """nu_min = 0 (an axis that never goes negative) was refused: the deadband rule asked for
    deadband < min(nu_max, -nu_min) = 0 even with the default deadband 0."""
    lim = ScalingLimits([1.0, 1.0, 1.0, 1.0], [1.0] * 4, nu_min=[0.0, -1.0, -1.0, -1.0],
                        deadband=[0.1, 0.0, 0.0, 0.0])  # fmt: skip
    assert lim.nu_min[0] == 0.0
    out = scale_saturation(np.array([-0.5, 0.2, 0.0, 0.0]), np.zeros(4), lim, 0.1)
    assert out.nu_s[0] == 0.0
    assert out.nu_s[1] == 0.2
    with pytest.raises(
        ValidationError, match=r"deadband\[0\] = 1.0 must be >= 0 and < nu_max\[0\]"
    ):
        ScalingLimits([1.0] * 4, [1.0] * 4, nu_min=[0.0, -1.0, -1.0, -1.0], deadband=[1.0, 0, 0, 0])
