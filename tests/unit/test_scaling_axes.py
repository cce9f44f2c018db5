"""Named axes and norm groups of `ScalingLimits` (issue 8 items 1 and 4): the API, the bad-input
messages (field, index, axis, value, unit) and small worked cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from velscale.errors import ValidationError
from velscale.scaling import (
    NormGroup,
    ScalingLimits,
    VelocityScaler,
    limits_from_mapping,
    scale_jerk,
    scale_method_one,
    scale_method_two,
    scale_method_two_qp,
    scale_saturation,
)

AXES3 = ("vx", "vy", "wz")
UNITS3 = ("m/s", "m/s", "rad/s")


def ground(**kw) -> ScalingLimits:
    return ScalingLimits(
        [1.0, 1.0, 2.0], [0.5, 0.5, 1.0], axes=AXES3, units=UNITS3,
        groups=[NormGroup(("vx", "vy"), 1.0, 0.5)], **kw,
    )  # fmt: skip


def test_attributes_of_named_axes_and_groups():
    lim = ground()
    assert lim.n == 3
    assert lim.axes == AXES3
    assert lim.units == UNITS3
    assert lim.rate_units == ("m/s^2", "m/s^2", "rad/s^2")
    assert lim.groups == (NormGroup(("vx", "vy"), 1.0, 0.5, index=(0, 1)),)
    assert lim.packed.shape == (11, 3)
    assert lim.nu_max.shape == (3,)
    assert lim.kernel.general
    # without axes and groups: the paper's limits, on the fast path (general is False)
    paper = ScalingLimits(1.0, 1.0)
    assert paper.axes == ("u", "p", "q", "r")
    assert not paper.custom
    assert not paper.kernel.general
    # groups by index, as mappings, on the paper's axes (6-vectors still accepted)
    g = ScalingLimits(1.0, 1.0, groups=[{"axes": [1, "q"], "nu_max": 0.5, "a_max": 1.0}])
    assert g.groups[0].index == (1, 2)
    assert g.groups[0].axes == ("p", "q")
    st = scale_saturation(np.array([0.0, 0.0, 0.0, 1.0, 1.0, 0.0]), None, g)
    assert st.nu_s.shape == (6,)
    np.testing.assert_allclose(st.nu_s[[3, 4]], [0.5 / math.sqrt(2)] * 2)
    # units default: known names keep the paper's units, others are unnamed
    assert ScalingLimits(1.0, 1.0, axes=("u", "yaw")).units == ("m/s", "")
    assert "groups=" in repr(lim)
    assert "axes=" in repr(lim)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"a_max": [0.5, 0.5, -1.0]},
            r"^a_max\[2\] = -1\.0 must be finite and > 0 \(wz, rad/s\^2\)$",
        ),
        ({"nu_max": [1.0, 1.0]}, r"^nu_max must be a scalar or have length 3, got shape \(2,\)$"),
        ({"nu_min": [0.0, 0.1, 0.0]}, r"^nu_min\[1\] = 0\.1 must be <= 0 \(vy, m/s\)$"),
        (
            {"groups": [{"axes": ["vx", "vq"], "nu_max": 1, "a_max": 1}]},
            r"^groups\[0\]\.axes\[1\] = 'vq' is not an axis of the limits \(axes: vx, vy, wz\)$",
        ),
        (
            {"groups": [{"axes": ["vx", "vx"], "nu_max": 1, "a_max": 1}]},
            r"^groups\[0\]\.axes\[1\] = 'vx' is repeated",
        ),
        (
            {"groups": [{"axes": ["vx", 0], "nu_max": 1, "a_max": 1}]},
            r"^groups\[0\]\.axes\[1\] = 0 repeats axis 'vx' \(index 0\)$",
        ),
        (
            {"groups": [{"axes": ["vx"], "nu_max": 1, "a_max": 1}]},
            r"^groups\[0\]\.axes = \['vx'\] must name >= 2 axes",
        ),
        (
            {"groups": [{"axes": [0, 5], "nu_max": 1, "a_max": 1}]},
            r"^groups\[0\]\.axes\[1\] = 5 is not an axis index \(0 <= index < 3",
        ),
        (
            {"groups": [{"axes": ["vx", "vy"], "nu_max": -1.0, "a_max": 1}]},
            r"^groups\[0\]\.nu_max = -1\.0 must be finite and > 0 \(vx, vy; m/s\)$",
        ),
        (
            {"groups": [{"axes": ["vx", "wz"], "nu_max": 1.0, "a_max": math.nan}]},
            r"^groups\[0\]\.a_max = nan must be finite and > 0 \(vx, wz; m/s\^2, rad/s\^2\)$",
        ),
        (
            {"groups": [{"axes": ["vx", "vy"], "nu_max": 1, "a_max": 1}, ("vy", "wz")]},
            r"^groups\[1\] = \('vy', 'wz'\) must be a NormGroup or a table",
        ),
        (
            {
                "groups": [
                    NormGroup(("vx", "vy"), 1.0, 1.0),
                    NormGroup(("wz", "vy"), 1.0, 1.0),
                ]
            },
            r"^groups\[1\]\.axes\[1\] = 'vy' is already in groups\[0\] \(groups must be disjoint\)$",
        ),
        (
            {"groups": [{"axes": ["vx", "vy"], "nu_max": 1, "a_max": 1, "j": 2}]},
            r"^groups\[0\]\.j: unknown key \(allowed: axes, nu_max, a_max\)$",
        ),
        ({"units": ("m/s", "m/s")}, r"^units has 2 entries but axes has 3 \(vx, vy, wz\)"),
        ({"axes": ("vx", "vx", "wz")}, r"^axes\[1\] = 'vx' is repeated"),
        ({"axes": ("vx", "", "wz")}, r"^axes\[1\] = '' must be a non-empty str"),
        ({"axes": ()}, r"^axes has 0 names; it must have 1 to 63$"),
    ],
)
def test_bad_limits_name_field_index_axis_value_and_unit(kwargs, message):
    base = {"nu_max": [1.0, 1.0, 2.0], "a_max": [0.5, 0.5, 1.0], "axes": AXES3, "units": UNITS3}
    base.update(kwargs)
    nu, a = base.pop("nu_max"), base.pop("a_max")
    with pytest.raises(ValidationError, match=message):
        ScalingLimits(nu, a, **base)


def test_norm_group_checks_itself():
    with pytest.raises(ValidationError, match=r"^axes\[1\] = True must be an axis name"):
        NormGroup(("vx", True), 1.0, 1.0)
    with pytest.raises(ValidationError, match=r"^nu_max = 0\.0 must be finite and > 0$"):
        NormGroup(("vx", "vy"), 0.0, 1.0)
    with pytest.raises(ValidationError, match=r"^axes = 'vx' must be a sequence"):
        NormGroup("vx", 1.0, 1.0)


def test_commands_must_match_the_axes():
    lim = ground()
    with pytest.raises(
        ValidationError,
        match=r"^nubar_c must have shape \(\.\.\., 3\) \[vx, vy, wz\] \(the limits' axes\), got \(4,\)$",
    ):
        scale_method_one(np.zeros(4), np.zeros(3), lim, 0.1)
    with pytest.raises(
        ValidationError, match=r"^nubar_c\[1, 2\] = nan must be finite \(wz, rad/s\)$"
    ):
        scale_method_one(np.array([[0.0, 0, 0], [0, 0, math.nan]]), np.zeros(3), lim, 0.1)
    with pytest.raises(
        ValidationError,
        match=r"^nubar_s_prev\[0\] = 1\.5 must lie in the amplitude box \[-1\.0, 1\.0\] \(vx, m/s; eq\. 9\)$",
    ):
        scale_method_two(np.zeros(3), np.array([1.5, 0.0, 0.0]), lim, 0.1)
    with pytest.raises(
        ValidationError,
        match=r"^nubar_s_prev\[0, 1\] has norm 1\.2727922061357855 > groups\[0\]\.nu_max = 1\.0",
    ):
        scale_method_one(np.zeros(3), np.array([0.9, 0.9, 0.0]), lim, 0.1)
    block = VelocityScaler(lim)
    with pytest.raises(ValidationError, match=r"^nubar_c must have shape \(3,\) \[vx, vy, wz\]"):
        block.step(0.1, np.zeros(6))
    with pytest.raises(ValidationError, match=r"^nubar_s0\[0, 1\] has norm"):
        block.reset(0.0, [0.9, 0.9, 0.0])
    with pytest.raises(ValidationError, match=r"^limits\.axes = \['u', 'p', 'q', 'r'\] must be"):
        block.set_limits(ScalingLimits(1.0, 1.0))
    with pytest.raises(ValidationError, match=r"^nubar_c\[2\] = nan must be finite \(wz, rad/s\)$"):
        block.step(0.1, np.array([0.0, 0.0, math.nan]))


def test_laws_and_block_that_cannot_take_named_axes_or_groups_say_so():
    lim = ScalingLimits(1.0, 1.0, j_max=1.0, groups=[NormGroup(("p", "q"), 1.0, 1.0)])
    with pytest.raises(ValidationError, match=r"I-jerk' works on the paper's axes"):
        VelocityScaler(lim, "I-jerk")
    with pytest.raises(ValidationError, match=r"I-jerk' works on the paper's axes"):
        scale_jerk(np.zeros(4), np.zeros(4), np.zeros(4), lim, 0.1)
    with pytest.raises(ValidationError, match=r"^scale_method_two_qp solves the paper's QP"):
        scale_method_two_qp(np.zeros(4), np.zeros(4), lim, 0.1)
    from velscale.control import CascadeController
    from velscale.vehicle import SIM

    with pytest.raises(ValidationError, match=r"^limits\.axes = \['vx', 'vy', 'wz'\]: the cascade"):
        CascadeController(SIM, limits=ground())


def test_method_one_folds_the_ball_into_s_v_and_s_a():
    lim = ground()
    # (2, 2) is 2√2 beyond the horizontal ball: s_v = 1/(2√2) keeps the direction
    st = scale_method_one(np.array([2.0, 2.0, 0.0]), np.zeros(3), lim, 10.0)
    np.testing.assert_allclose(st.nu_s, [math.sqrt(0.5), math.sqrt(0.5), 0.0], rtol=1e-15)
    assert st.s_v == pytest.approx(1 / (2 * math.sqrt(2)), rel=1e-15)
    assert st.amp_mask == 0b011
    # the rate ball: ‖Δ‖ ≤ 0.5 · 0.1 along the diagonal (each axis alone would allow 0.05)
    st = scale_method_one(np.array([0.5, 0.5, 0.0]), np.zeros(3), lim, 0.1)
    np.testing.assert_allclose(np.linalg.norm(st.nu_s[:2]), 0.05, rtol=1e-15)
    assert st.rate_mask == 0b011
    assert st.amp_active.shape == (3,)


def test_method_two_projects_onto_the_ball_not_the_box_corner():
    lim = ground()
    prev = np.array([0.0, 0.0, 0.0])
    st = scale_method_two(np.array([1.0, 0.2, 0.0]), prev, lim, 0.1)
    # projection of (1, 0.2) onto the rate disc of radius 0.05 (the per-axis boxes are wider)
    d = np.array([1.0, 0.2]) / np.hypot(1.0, 0.2) * 0.05
    np.testing.assert_allclose(st.nu_s[:2], d, rtol=1e-12)


def test_set_limits_ramps_into_a_lowered_ball():
    lim = ScalingLimits(2.0, 1.0, axes=("vx", "vy"), groups=[NormGroup((0, 1), 2.0, 1.0)])
    block = VelocityScaler(lim, "I", nubar_s0=[1.2, 1.2])
    slow = ScalingLimits(2.0, 1.0, axes=("vx", "vy"), groups=[NormGroup((0, 1), 0.5, 1.0)])
    block.set_limits(slow)
    norms = [
        np.linalg.norm(block.step(0.1 * (k + 1), np.array([1.2, 1.2])).nu_s) for k in range(30)
    ]
    assert all(b <= a + 1e-15 for a, b in itertools.pairwise(norms))
    assert np.diff(np.r_[math.hypot(1.2, 1.2), norms]).min() >= -0.1 - 1e-12  # at most a_max·τ
    assert norms[-1] == pytest.approx(0.5, rel=1e-12)


def test_limits_from_a_table_with_axes_and_groups():
    lim = limits_from_mapping(
        {
            "axes": ["vx", "vy", "wz"],
            "units": ["m/s", "m/s", "rad/s"],
            "nu_max": [1, 1, 2],
            "a_max": 1,
            "groups": [{"axes": ["vx", "vy"], "nu_max": 1.0, "a_max": 0.5}],
        }
    )
    assert lim.groups[0].index == (0, 1)
    with pytest.raises(
        ValidationError, match=r"^limits\.groups\[0\]\.axes\[0\] = 'x' is not an axis"
    ):
        limits_from_mapping(
            {"nu_max": 1, "a_max": 1, "groups": [{"axes": ["x", "u"], "nu_max": 1, "a_max": 1}]}
        )


def test_one_axis_and_many_axes():
    one = ScalingLimits(1.0, 1.0, axes=("v",), units=("m/s",))
    st = scale_method_one(np.array([3.0]), np.array([0.0]), one, 0.5)
    np.testing.assert_array_equal(st.nu_s, [0.5])
    many = ScalingLimits(1.0, 1.0, axes=tuple(f"a{i}" for i in range(12)))
    st = scale_method_two(np.full((2, 12), 3.0), np.zeros((2, 12)), many, 0.5)
    assert st.amp_mask.dtype == np.uint64
    assert int(st.amp_mask[0]) == (1 << 12) - 1
    assert st.amp_active.shape == (2, 12)


@pytest.mark.parametrize("method", ["I", "II"])
def test_a_group_on_the_angular_rates_holds_in_the_closed_loop(method):
    from velscale.sim import paper_simulation, simulate

    lim = ScalingLimits(1.0, 1.0, groups=[NormGroup(("p", "q", "r"), 0.6, 0.8)])
    res = simulate(paper_simulation(method, t_end=12.0).replace(limits=lim))
    nu = np.asarray(res.nubar_s)
    dt = np.diff(np.asarray(res.t))
    assert np.linalg.norm(nu[:, 1:], axis=1).max() <= 0.6 * (1 + 1e-12)
    steps = np.linalg.norm(np.diff(nu[:, 1:], axis=0), axis=1)
    assert np.all(steps <= 0.8 * dt + 1e-9)
    assert np.abs(nu).max() > 0.1  # it moved


def test_scenario_toml_takes_groups_and_refuses_other_axes():
    import tomllib

    from velscale.errors import ConfigError
    from velscale.sim import Scenario

    text = """
base = "paper-simulation"
[limits]
nu_max = [1.0, 1.0, 1.0, 1.0]
[[limits.groups]]
axes = ["p", "q", "r"]
nu_max = 0.6
a_max = 0.8
"""
    sc = Scenario.from_dict(tomllib.loads(text))
    assert sc.limits.groups[0].index == (1, 2, 3)
    back = Scenario.from_dict(sc.to_dict())
    np.testing.assert_array_equal(back.limits.packed, sc.limits.packed)
    bad = text.replace("[limits]\n", '[limits]\naxes = ["vx", "vy", "vz", "wz"]\n').replace(
        '["p", "q", "r"]', '["vx", "vy"]'
    )
    with pytest.raises((ConfigError, ValidationError), match=r"limits\.axes = \['vx'"):
        Scenario.from_dict(tomllib.loads(bad))


def test_a_bumpless_start_puts_the_memory_in_the_groups_ball():
    from velscale.sim import paper_simulation, simulate

    lim = ScalingLimits(1.0, 1.0, groups=[NormGroup(("p", "q", "r"), 0.05, 0.8)])
    sc = paper_simulation("I", t_end=1.5, bumpless=True, t_start=0.2)
    sc = sc.replace(limits=lim, nu0=np.array([0.0, 0.0, 0.0, 0.3, -0.3, 0.3]))
    nu = np.asarray(simulate(sc).nubar_s)
    assert np.linalg.norm(nu[:, 1:], axis=1).max() <= 0.05 * (1 + 1e-12)
    assert np.linalg.norm(nu[:, 1:], axis=1).max() >= 0.04  # the start was on the ball's edge


def test_the_block_on_three_axes_holds_ticks_and_runs():
    lim = ground(a_decel=[1.0, 1.0, 2.0])
    block = VelocityScaler(lim, "II", on_invalid="hold", timeout=0.05)
    a = block.step(0.1, np.array([2.0, 0.0, 1.0]))
    held = block.step(0.2, np.array([math.nan, 0.0, 0.0]))
    assert held.held
    np.testing.assert_array_equal(held.nu_s, a.nu_s)
    braking = block.tick(0.3)
    assert braking.timed_out
    assert np.all(np.abs(braking.nu_s) <= np.abs(a.nu_s))
    run = VelocityScaler(lim, "I").run(np.array([0.1, 0.2]), np.array([[2.0, 0.0, 1.0]] * 2))
    assert run.nu_s.shape == (2, 3)
    assert run.amp_mask.dtype == np.uint8
    with pytest.raises(
        ValidationError, match=r"^nubar_c must have shape \(\.\.\., 3\) \[vx, vy, wz\]"
    ):
        VelocityScaler(lim, "I").run(np.array([0.1, 0.2]), np.zeros((2, 4)))
