"""Hypothesis properties of the scaling laws over sequences with a varying sampling interval.

Tolerance: about 1e-9 relative (spec and style guide); float round-off reaches ~1e-15 here. When the
rate bound ν̃ is tiny against |ν| the stored step is exact only to an ulp of |ν|, which the rate checks
allow for.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from velscale.scaling import (
    ScalingLimits,
    VelocityScaler,
    scale_method_one,
    scale_method_two,
    scale_saturation,
)

REL = 1e-9
PROFILE = settings(max_examples=300, deadline=None, derandomize=True)

positive = st.floats(min_value=0.05, max_value=20.0)
limits_st = st.builds(
    lambda nu, a: ScalingLimits(nu, a),
    st.lists(positive, min_size=4, max_size=4),
    st.lists(positive, min_size=4, max_size=4),
)
command = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False, allow_infinity=False)
dt_st = st.floats(min_value=1e-4, max_value=0.5)


@st.composite
def sequences(draw):  # type: ignore[no-untyped-def]
    """(limits, dts (n,), commands (n, 4), initial output inside D_ν)."""
    lim = draw(limits_st)
    n = draw(st.integers(min_value=1, max_value=25))
    dts = np.array(draw(st.lists(dt_st, min_size=n, max_size=n)))
    cmds = draw(hnp.arrays(np.float64, (n, 4), elements=command))
    frac = draw(hnp.arrays(np.float64, 4, elements=st.floats(-1.0, 1.0)))
    return lim, dts, cmds, frac * lim.nu_max


LAWS = {"I": scale_method_one, "II": scale_method_two}


def _rollout(law, lim, dts, cmds, prev):  # type: ignore[no-untyped-def]
    out = []
    for k in range(len(dts)):
        step = law(cmds[k], prev, lim, float(dts[k]))
        out.append((prev, step))
        prev = step.nu_s
    return out


@PROFILE
@given(sequences(), st.sampled_from(sorted(LAWS)))
def test_limits_hold_and_factors_in_unit_interval(seq, name) -> None:  # type: ignore[no-untyped-def]
    lim, dts, cmds, prev0 = seq
    for (prev, step), dt in zip(_rollout(LAWS[name], lim, dts, cmds, prev0), dts, strict=True):
        nu = step.nu_s
        assert np.all(np.abs(nu) <= lim.nu_max)  # (9), exact thanks to the final clamp
        bound = lim.a_max * dt
        assert np.all(np.abs(nu - prev) <= bound * (1 + REL) + 1e-300)  # (12)
        assert 0.0 < step.s_v <= 1.0
        assert 0.0 < step.s_a <= 1.0


@PROFILE
@given(sequences())
def test_saturation_keeps_amplitude_only(seq) -> None:  # type: ignore[no-untyped-def]
    lim, _dts, cmds, _prev = seq
    st_ = scale_saturation(cmds, None, lim)
    np.testing.assert_array_equal(st_.nu_s, np.clip(cmds, -lim.nu_max, lim.nu_max))


@PROFILE
@given(
    limits_st,
    dt_st,
    hnp.arrays(np.float64, 4, elements=st.floats(-0.99, 0.99)),
    hnp.arrays(np.float64, 4, elements=st.floats(-0.99, 0.99)),
    st.sampled_from(sorted(LAWS)),
)
def test_feasible_commands_pass_unchanged(lim, dt, a, b, name) -> None:  # type: ignore[no-untyped-def]
    prev = 0.5 * a * lim.nu_max
    # strictly inside D_ν and prev + D_a (at the very boundary round-off may make s_a = 1 − 1e-16)
    c = np.clip(prev + b * lim.a_max * dt, -0.99 * lim.nu_max, 0.99 * lim.nu_max)
    step = LAWS[name](c, prev, lim, dt)
    np.testing.assert_allclose(step.nu_s, c, rtol=REL, atol=1e-15)
    assert step.s_v == 1.0
    assert step.s_a == 1.0


@PROFILE
@given(sequences())
def test_method_one_lies_on_the_segment_of_eq_19(seq) -> None:  # type: ignore[no-untyped-def]
    lim, dts, cmds, prev0 = seq
    for (prev, step), c in zip(
        _rollout(scale_method_one, lim, dts, cmds, prev0), cmds, strict=True
    ):
        star = step.s_v * c
        assert np.all(np.abs(star) <= lim.nu_max * (1 + REL))  # ν̄*_c ∈ D_ν (15)
        d = star - prev
        scale = float(np.max(lim.nu_max))
        if np.linalg.norm(d) <= 1e-9 * scale:  # already at ν̄*_c: the segment is a point
            np.testing.assert_allclose(step.nu_s, star, rtol=0, atol=1e-9 * scale)
            continue
        lam = float(d @ (step.nu_s - prev) / (d @ d))
        assert -REL <= lam <= 1 + REL
        np.testing.assert_allclose(
            step.nu_s, prev + lam * d, rtol=REL, atol=REL * np.max(lim.nu_max)
        )
        np.testing.assert_allclose(lam, step.s_a, rtol=1e-7, atol=1e-9 * scale / np.linalg.norm(d))


@PROFILE
@given(sequences())
def test_method_two_never_farther_from_target_than_method_one(seq) -> None:  # type: ignore[no-untyped-def]
    lim, dts, cmds, prev0 = seq
    prev = prev0
    for k in range(len(dts)):
        one = scale_method_one(cmds[k], prev, lim, float(dts[k]))
        two = scale_method_two(cmds[k], prev, lim, float(dts[k]))
        star = one.s_v * cmds[k]
        assert two.s_v == one.s_v
        tol = REL * lim.nu_max
        assert np.all(np.abs(two.nu_s - star) <= np.abs(one.nu_s - star) + tol)
        prev = one.nu_s if k % 2 else two.nu_s  # follow both trajectories in turn


@PROFILE
@given(sequences(), st.sampled_from(["I", "II", "saturation"]))
def test_batch_equals_row_by_row(seq, name) -> None:  # type: ignore[no-untyped-def]
    lim, dts, cmds, prev0 = seq
    law = {"I": scale_method_one, "II": scale_method_two, "saturation": scale_saturation}[name]
    prevs = np.clip(cmds[::-1] * 0.01, -lim.nu_max, lim.nu_max)
    prevs[0] = prev0
    batch = law(cmds, prevs, lim, dts)
    for k in range(len(dts)):
        row = law(cmds[k], prevs[k], lim, float(dts[k]))
        np.testing.assert_array_equal(batch.nu_s[k], row.nu_s)
        assert batch.s_v[k] == row.s_v
        assert batch.s_a[k] == row.s_a
        assert batch.amp_mask[k] == row.amp_mask
        assert batch.rate_mask[k] == row.rate_mask
    # one dt for all rows: methods I and II take the flat, vectorised loop (`_flat.law_batch_flat`)
    one = law(cmds, prevs, lim, float(dts[0]))
    for k in range(len(dts)):
        row = law(cmds[k], prevs[k], lim, float(dts[0]))
        np.testing.assert_array_equal(one.nu_s[k], row.nu_s)
        assert (one.s_v[k], one.s_a[k]) == (row.s_v, row.s_a)
        assert (one.amp_mask[k], one.rate_mask[k]) == (row.amp_mask, row.rate_mask)
    # a shared previous output and a scalar dt broadcast without changing anything
    shared = law(cmds, prev0, lim, float(dts[0]))
    for k in range(len(dts)):
        np.testing.assert_array_equal(shared.nu_s[k], law(cmds[k], prev0, lim, float(dts[0])).nu_s)


@PROFILE
@given(sequences(), st.sampled_from(["I", "II", "saturation"]), st.floats(-100.0, 100.0))
def test_class_equals_pure_law(seq, name, t0) -> None:  # type: ignore[no-untyped-def]
    lim, dts, cmds, prev0 = seq
    law = {"I": scale_method_one, "II": scale_method_two, "saturation": scale_saturation}[name]
    block = VelocityScaler(lim, name, t0=t0, nubar_s0=prev0)
    t, prev = t0, prev0
    for k in range(len(dts)):
        t_new = t + float(dts[k])
        if not t_new > t:
            continue
        got = block.step(t_new, cmds[k])
        ref = law(cmds[k], prev, lim, t_new - t)  # the block derives dt = t − t_prev itself
        np.testing.assert_array_equal(got.nu_s, ref.nu_s)
        assert (got.s_v, got.s_a, got.rate_mask) == (ref.s_v, ref.s_a, ref.rate_mask)
        t, prev = t_new, got.nu_s


@PROFILE
@given(
    st.lists(st.floats(1e-3, 1e3), min_size=4, max_size=4),
    st.lists(st.floats(1e-3, 1e3), min_size=4, max_size=4),
    st.lists(
        hnp.arrays(np.float64, 4, elements=st.floats(allow_nan=False, allow_infinity=False)),
        min_size=1,
        max_size=8,
    ),
    st.lists(st.floats(1e-9, 1e3), min_size=8, max_size=8),
    st.sampled_from(sorted(LAWS)),
)
def test_any_finite_command_even_near_the_float_range(nu, a, cmds, dts, name) -> None:  # type: ignore[no-untyped-def]
    lim = ScalingLimits(nu, a)
    prev = np.zeros(4)
    for c, dt in zip(cmds, dts, strict=False):
        step = LAWS[name](c, prev, lim, dt)
        assert np.all(np.isfinite(step.nu_s))
        assert np.all(np.abs(step.nu_s) <= lim.nu_max)
        # a step of ν̃ on top of |ν| can only be stored to within an ulp of |ν|
        ulps = 4 * np.finfo(float).eps * np.maximum(np.abs(prev), np.abs(step.nu_s))
        assert np.all(np.abs(step.nu_s - prev) <= lim.a_max * dt * (1 + REL) + ulps)
        assert 0.0 < step.s_v <= 1.0
        assert 0.0 < step.s_a <= 1.0
        prev = step.nu_s


# ------------------------------------------------------------------------------------------------
# the float range: limits and commands near 1e308, intervals down to the smallest normal float
# ------------------------------------------------------------------------------------------------

huge = st.floats(min_value=1e300, max_value=1.7976931348623157e308)
any_limit = st.one_of(huge, st.floats(min_value=2.3e-308, max_value=1e308))
extreme = st.one_of(huge, huge.map(lambda v: -v), st.floats(allow_nan=False, allow_infinity=False))
tiny_dt = st.one_of(
    st.floats(min_value=2.2250738585072014e-308, max_value=1e-300),
    st.floats(min_value=1e-12, max_value=1e-6),
    st.floats(min_value=1.0, max_value=1e300),
)


@PROFILE
@given(
    st.lists(any_limit, min_size=4, max_size=4),
    st.lists(any_limit, min_size=4, max_size=4),
    st.lists(hnp.arrays(np.float64, 4, elements=extreme), min_size=1, max_size=6),
    st.lists(tiny_dt, min_size=6, max_size=6),
    hnp.arrays(np.float64, 4, elements=st.floats(-1.0, 1.0)),
    st.sampled_from(sorted(LAWS)),
)
def test_limits_hold_exactly_near_the_float_range(nu, a, cmds, dts, frac, name) -> None:  # type: ignore[no-untyped-def]
    lim = ScalingLimits(nu, a)
    prev = frac * lim.nu_max
    for c, dt in zip(cmds, dts, strict=False):
        with np.errstate(over="ignore"):
            if not np.all(lim.a_max * dt >= np.finfo(float).tiny):
                continue  # the dt rule rejects it (tested elsewhere)
        step = LAWS[name](c, prev, lim, dt)
        nu_s = step.nu_s
        assert np.all(np.isfinite(nu_s))
        assert np.all(np.abs(nu_s) <= lim.nu_max)  # (9)
        with np.errstate(over="ignore"):
            bound = lim.a_max * dt * (1 + REL)  # may overflow to inf: then (12) cannot bind
            change = np.abs(nu_s - prev)  # may overflow only when bound is inf as well
        ulps = 4 * np.finfo(float).eps * np.maximum(np.abs(prev), np.abs(nu_s))
        assert np.all(change <= bound + ulps)  # (12)
        assert 0.0 < step.s_v <= 1.0
        assert 0.0 < step.s_a <= 1.0
        # the batch takes the same rows through the same kernels
        batch = LAWS[name](c[None], prev[None], lim, np.array([dt]))
        np.testing.assert_array_equal(batch.nu_s[0], nu_s)
        assert (batch.s_v[0], batch.s_a[0]) == (step.s_v, step.s_a)
        prev = nu_s
