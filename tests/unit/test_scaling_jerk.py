"""Hand-computed cases, regressions and errors of the jerk-limited law "I-jerk"."""

from __future__ import annotations

import math

import numpy as np
import pytest

from velscale.errors import ValidationError
from velscale.scaling import ScalingLimits, VelocityScaler, scale_method_one
from velscale.scaling._jerk import brake_rate
from velscale.scaling.jerk import JerkLimits, JerkStep, scale_jerk

LIM = JerkLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=[1.0, 2.0, 2.0, 2.0], j_max=10.0)
U = np.array([1.0, 0.0, 0.0, 0.0])


def _block(lim, **kw):  # type: ignore[no-untyped-def]
    """The block of the law: `VelocityScaler(method="I-jerk")` on the limits of `lim`."""
    return VelocityScaler(ScalingLimits(lim.nu_max, lim.a_max, j_max=lim.j_max), "I-jerk", **kw)


def _steps(block, t, c):  # type: ignore[no-untyped-def]
    """`block.step` over the samples (t, c), stacked, with the rate memory a_s after each."""
    s, a = [], []
    for tk, ck in zip(t, c, strict=True):
        s.append(block.step(float(tk), np.ascontiguousarray(ck, dtype=float)))
        a.append(block.rate_s)
    col = [np.array([getattr(x, f) for x in s]) for f in ("s_v", "s_a", "amp_mask", "rate_mask")]
    return JerkStep(np.array([x.nu_s for x in s]), np.array(a), *col, np.array([x.dt for x in s]))


def _run(lim, c, dt, n, nu0=None, a0=None):  # type: ignore[no-untyped-def]
    t = np.cumsum(np.full(n, dt))
    return _steps(_block(lim, nubar_s0=nu0, rate0=a0), t, np.tile(c, (n, 1)))


# ------------------------------------------------------------------------------------------------
# (J1) the braking rate
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("e", "j", "dt"), [(1.0, 2.0, 0.1), (1e-6, 10.0, 0.01), (3.0, 0.5, 1.0)])
def test_brake_rate_is_the_root_of_the_discrete_braking_condition(e, j, dt) -> None:  # type: ignore[no-untyped-def]
    v = brake_rate(e, j, dt)
    assert v**2 == pytest.approx(2 * j * (e - v * dt), rel=1e-12)  # v² = 2 j (e − v τ)
    assert 0 < v * dt <= e  # never passes the point


def test_brake_rate_of_zero_distance_is_zero() -> None:
    assert brake_rate(0.0, 3.0, 0.01) == 0.0


# ------------------------------------------------------------------------------------------------
# worked steps
# ------------------------------------------------------------------------------------------------


def test_first_two_steps_from_rest_by_hand() -> None:
    """u: j dt = 0.1 per step: a = 0.1 then 0.2 m/s², ν = 0.001 then 0.003 m/s (braking far away)."""
    s1 = scale_jerk(U, np.zeros(4), np.zeros(4), LIM, 0.01)
    assert s1.a_s == pytest.approx([0.1, 0, 0, 0], abs=1e-15)
    assert s1.nu_s == pytest.approx([0.001, 0, 0, 0], abs=1e-15)
    assert s1.s_v == 1.0
    assert s1.amp_mask == 0
    assert s1.rate_mask == 1
    assert s1.s_a == pytest.approx(0.001)  # ν = prev + s_a Δ*, Δ* = 1
    s2 = scale_jerk(U, s1.nu_s, s1.a_s, LIM, 0.01)
    assert s2.a_s[0] == pytest.approx(0.2)
    assert s2.nu_s[0] == pytest.approx(0.003)


def test_single_axis_s_curve_reaches_the_target_exactly_without_overshoot() -> None:
    """Δν = 1, a = 1, j = 10: A²/J = 0.1 < 1, so T = 1/1 + 1/10 = 1.1 s (continuous time)."""
    r = _run(LIM, U, 1e-3, 1500)
    u = r.nu_s[:, 0]
    assert np.all(np.diff(u) >= 0)
    assert u.max() <= 1.0
    assert np.max(r.a_s[:, 0]) == pytest.approx(1.0)  # the rate limit is reached
    k = int(np.argmax(np.abs(u - 1.0) <= 1e-9))
    assert 1.1 - 1e-3 <= (k + 1) * 1e-3 <= 1.1 + 4e-3
    assert u[-1] == 1.0
    assert r.a_s[-1, 0] == 0.0


def test_command_outside_the_box_is_prescaled_like_method_one() -> None:
    """ν̄_c = [2, 1, 0, 0] → ν̄*_c = [1, 0.5, 0, 0] (s_v = 1/2, eq. 14-15); direction kept."""
    c = np.array([2.0, 1.0, 0.0, 0.0])
    r = _run(LIM, c, 0.01, 400)
    assert r.s_v[0] == 0.5
    assert r.amp_mask[0] == 0b0011
    assert np.allclose(r.nu_s[:, 1], 0.5 * r.nu_s[:, 0], rtol=0, atol=1e-15)
    assert r.nu_s[-1] == pytest.approx([1.0, 0.5, 0.0, 0.0], abs=1e-12)


def test_target_on_the_amplitude_wall_is_reached_and_never_passed() -> None:
    r = _run(LIM, np.array([5.0, -2.5, 0.0, 0.0]), 0.02, 300)  # s_v = 1/5
    assert np.all(np.abs(r.nu_s) <= LIM.nu_max)
    assert r.nu_s[-1] == pytest.approx([1.0, -0.5, 0, 0], abs=1e-12)


def test_segment_from_rest_matches_method_one_direction() -> None:
    """From rest the output lies on the segment method I's step would follow (eq. 19)."""
    nu0 = np.array([0.2, -0.1, 0.3, 0.0])
    c = np.array([0.9, 0.4, -0.2, 0.1])
    r = _run(LIM, c, 0.005, 600, nu0=nu0)
    m1 = scale_method_one(c, nu0, ScalingLimits(LIM.nu_max, LIM.a_max), 0.005)
    d = m1.nu_s - nu0  # method I's first step, along Δ*
    for row in r.nu_s:
        x = row - nu0
        assert np.linalg.norm(x - (x @ d / (d @ d)) * d) <= 1e-12


# ------------------------------------------------------------------------------------------------
# regressions named after the peers' failures
# ------------------------------------------------------------------------------------------------


def test_ros_controllers_359_stopping_never_drives_backwards() -> None:
    """Cruising at u = 0.8 m/s (and still accelerating at 0.5 m/s²), then the command 0: u falls
    to exactly 0 and never becomes negative (the ROS jerk limiter backed up here)."""
    lim = JerkLimits(nu_max=1.0, a_max=1.0, j_max=2.0)
    r = _run(lim, np.zeros(4), 0.01, 600, nu0=[0.8, 0, 0, 0], a0=[0.5, 0, 0, 0])
    u = r.nu_s[:, 0]
    assert u.min() >= 0.0
    assert u[-1] == 0.0
    k = int(np.argmax(r.a_s[:, 0] < 0))  # once turned toward 0, monotone
    assert np.all(np.diff(u[k:]) <= 0)


def test_control_toolbox_240_noisy_command_does_not_oscillate() -> None:
    """A constant 0.5 m/s with white noise (σ = 0.01 m/s) at 100 Hz: the output stays inside the
    band of the command, and varies from sample to sample far less than the command does."""
    rng = np.random.default_rng(240)
    lim = JerkLimits(nu_max=1.0, a_max=1.0, j_max=2.0)
    n = 2000
    c = np.zeros((n, 4))
    c[:, 0] = 0.5 + 0.01 * rng.standard_normal(n)
    r = _steps(_block(lim, nubar_s0=[0.5, 0, 0, 0]), np.cumsum(np.full(n, 0.01)), c)
    u = r.nu_s[:, 0]
    assert c[:, 0].min() <= u.min()
    assert u.max() <= c[:, 0].max()
    assert np.std(np.diff(u)) < 0.05 * np.std(np.diff(c[:, 0]))
    # no sustained oscillation: the rate changes sign far less often than the noise does
    flips = np.count_nonzero(np.diff(np.sign(r.a_s[:, 0])) != 0)
    noise_flips = np.count_nonzero(np.diff(np.sign(np.diff(c[:, 0]))) != 0)
    assert flips < 0.2 * noise_flips


def test_command_change_mid_motion_keeps_the_jerk_bound() -> None:
    """Accelerating toward u, then the command turns to p and back: |Δa| ≤ j dt throughout."""
    n = 300
    c = np.zeros((n, 4))
    c[:100, 0] = 1.0
    c[100:200, 1] = -0.5
    c[200:, :2] = [0.3, 0.4]
    r = _steps(_block(LIM), np.cumsum(np.full(n, 0.01)), c)
    a = np.vstack([np.zeros(4), r.a_s])
    assert np.all(np.abs(np.diff(a, axis=0)) <= LIM.j_max * 0.01 * (1 + 1e-12))
    assert np.all(np.abs(r.a_s) <= LIM.a_max)
    assert np.all(np.abs(r.nu_s) <= LIM.nu_max)


def test_rate_across_the_step_is_braked_and_the_limits_hold() -> None:
    """A rate orthogonal to the new step (guarantee (d)): p is braked to rest and returns to its
    target 0, u approaches monotonically, every limit holds."""
    r = _run(LIM, U, 0.01, 500, nu0=[0, 0.2, 0, 0], a0=[0, 1.0, 0, 0])
    assert np.all(np.abs(r.nu_s) <= LIM.nu_max)
    assert np.all(np.diff(r.nu_s[:, 0]) >= 0)
    assert r.nu_s[-1] == pytest.approx(U, abs=1e-12)


# ------------------------------------------------------------------------------------------------
# state, reset, batch, class = law
# ------------------------------------------------------------------------------------------------


def test_block_steps_equal_the_law_chained_by_hand() -> None:
    rng = np.random.default_rng(1)
    block = _block(LIM, t0=1.0)
    nu, a, t = np.zeros(4), np.zeros(4), 1.0
    for _ in range(50):
        dt = float(rng.uniform(0.001, 0.05))
        t += dt
        c = rng.uniform(-1.5, 1.5, 4)
        got = block.step(t, c)
        want = scale_jerk(c, nu, a, LIM, got.dt)  # dt = t − t_prev as the block forms it
        assert np.array_equal(got.nu_s, want.nu_s)
        assert np.array_equal(block.rate_s, want.a_s)
        assert got.dt == pytest.approx(dt)
        nu, a = want.nu_s, want.a_s
    assert np.array_equal(block.nubar_s, nu)
    assert np.array_equal(block.rate_s, a)


def test_run_equals_steps() -> None:
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.001, 0.05, 40))
    c = rng.uniform(-1.5, 1.5, (40, 4))
    one, many = _block(LIM), _block(LIM)
    r = many.run(t, c)
    for k in range(40):
        s = one.step(float(t[k]), c[k])
        assert np.array_equal(s.nu_s, r.nu_s[k])
        assert s.rate_mask == r.rate_mask[k]
    assert many.t == one.t
    assert np.array_equal(many.rate_s, one.rate_s)


def test_batch_broadcasts_and_equals_rows() -> None:
    rng = np.random.default_rng(3)
    c = rng.uniform(-2, 2, (2, 3, 4))
    prev = rng.uniform(-0.4, 0.4, (3, 4))
    out = scale_jerk(c, prev, np.zeros(4), LIM, 0.02)
    assert out.nu_s.shape == (2, 3, 4)
    assert out.s_v.shape == (2, 3)
    for i in range(2):
        for k in range(3):
            row = scale_jerk(c[i, k], prev[k], np.zeros(4), LIM, 0.02)
            assert np.array_equal(row.nu_s, out.nu_s[i, k])


def test_bumpless_start_continues_from_the_estimated_rate() -> None:
    block = _block(LIM)
    block.reset(2.0, nubar_s0=[0.5, 0, 0, 0], rate0=[0.8, 0, 0, 0])
    block.step(2.01, np.array([1.0, 0, 0, 0]))
    a = block.rate_s
    assert abs(a[0] - 0.8) <= 10.0 * 0.01 + 1e-15
    assert a[0] > 0.5  # no dip to zero rate at the start


def test_jerk_limits_from_scaling_limits() -> None:
    lim = JerkLimits.from_scaling(ScalingLimits([1, 2, 3, 4], 0.5), 7.0)
    assert lim.nu_max.tolist() == [1, 2, 3, 4]
    assert lim.j_max.tolist() == [7.0] * 4
    assert lim.scaling.a_max.tolist() == [0.5] * 4
    assert not lim.j_max.flags.writeable


# ------------------------------------------------------------------------------------------------
# bad input
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"j_max": [1.0, -2.0, 1.0, 1.0]},
            r"j_max\[1\] = -2.0 must be finite and > 0 \(rad/s\^3\)",
        ),
        ({"j_max": math.nan}, r"j_max\[0\] = nan must be finite and > 0 \(m/s\^3\)"),
        ({"a_max": [1.0, 1.0, 0.0, 1.0]}, r"a_max\[2\] = 0.0 must be finite and > 0 \(rad/s\^2\)"),
        ({"j_max": True}, r"j_max = True must be a real number"),
        ({"nu_max": [1.0, 1.0]}, r"nu_max must be a scalar or have length 4"),
    ],
)
def test_bad_limits_name_field_index_value_and_unit(kwargs, match) -> None:  # type: ignore[no-untyped-def]
    args = {"nu_max": 1.0, "a_max": 1.0, "j_max": 1.0, **kwargs}
    with pytest.raises(ValidationError, match=match):
        JerkLimits(**args)


@pytest.mark.parametrize(
    ("prev", "rate", "dt", "match"),
    [
        (
            [0, 0.6, 0, 0],
            [0, 0, 0, 0],
            0.01,
            r"nubar_s_prev\[1\] = 0.6 must lie in the amplitude box",
        ),
        ([0, 0, 0, 0], [0, 0, 2.5, 0], 0.01, r"rate_prev\[2\] = 2.5 must lie in \[-2.0, 2.0\] \(q"),
        ([0.99, 0, 0, 0], [0.9, 0, 0, 0], 0.01, r"rate_prev\[0\] = 0.9 cannot stop before"),
        ([0, 0, 0, 0], [0, 0, 0, math.inf], 0.01, r"rate_prev\[3\] = inf must be finite"),
        ([0, 0, 0, 0], [0, 0, 0, 0], 0.0, r"dt = 0.0 must be finite and > 0 \(s\)"),
        ([0, 0, 0, 0], [0, 0, 0, 0], [0.01, -1.0], r"dt\[1\] = -1.0 must be finite and > 0"),
    ],
)
@pytest.mark.parametrize("as_array", [False, True])  # lists: general path; float64 rows: fast path
def test_bad_law_input(prev, rate, dt, match, as_array) -> None:  # type: ignore[no-untyped-def]
    if as_array:
        prev, rate = np.array(prev, dtype=float), np.array(rate, dtype=float)
        dt = dt if isinstance(dt, list) else float(dt)
    with pytest.raises(ValidationError, match=match):
        scale_jerk(U, prev, rate, LIM, dt)


def test_bad_command_shape_and_value() -> None:
    with pytest.raises(ValidationError, match=r"nubar_c must have shape \(\.\.\., 4\)"):
        scale_jerk([1.0, 2.0], np.zeros(4), np.zeros(4), LIM, 0.01)
    with pytest.raises(ValidationError, match=r"nubar_c\[2\] = nan must be finite"):
        scale_jerk([0, 0, math.nan, 0], np.zeros(4), np.zeros(4), LIM, 0.01)
    with pytest.raises(
        ValidationError, match=r"limits must be a velscale\.scaling\.jerk\.JerkLimits"
    ):
        scale_jerk(U, np.zeros(4), np.zeros(4), ScalingLimits(1.0, 1.0), 0.01)


def test_block_errors_leave_the_state_untouched() -> None:
    block = _block(LIM)
    block.step(0.1, U)
    before = (block.t, block.nubar_s, block.rate_s)
    with pytest.raises(ValidationError, match=r"t = 0.1 must be later than the previous sample"):
        block.step(0.1, U)
    with pytest.raises(ValidationError, match=r"nubar_c\[1\] = nan must be finite \(p, rad/s\)"):
        block.step(0.2, np.array([0, math.nan, 0, 0]))
    with pytest.raises(ValidationError, match=r"t = nan must be finite"):
        block.step(math.nan, U)
    with pytest.raises(ValidationError, match=r"sample 1: t = 0.15 must be later"):
        block.run([0.2, 0.15], np.zeros((2, 4)))
    with pytest.raises(ValidationError, match=r"rate0\[0\] = 1.5 must lie in"):
        block.reset(0.0, rate0=[1.5, 0, 0, 0])
    assert (block.t, *block.nubar_s, *block.rate_s) == (before[0], *before[1], *before[2])
