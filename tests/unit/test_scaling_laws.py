"""Hand-worked cases of the scaling laws (paper eq. 14-22) and of `ScalingLimits` / `ScalingStep`."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from velscale.errors import ValidationError
from velscale.scaling import (
    ScalingLimits,
    ScalingStep,
    scale_method_one,
    scale_method_two,
    scale_saturation,
)
from velscale.scaling import _kernels as K
from velscale.scaling.registry import get_law

LIM = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=1.0)
Z4 = np.zeros(4)


def test_method_one_worked_by_hand() -> None:
    # ν̄_c = [2, 0.5, 0, 0], ν_m = [1, .5, .5, .5]: ratios [2, 1, 0, 0] → s_v = 1/2           (14)
    # ν̄*_c = [1, 0.25, 0, 0]; Δ* = ν̄*_c − 0; ν̃ = a_m τ_s = 0.1 → |Δ*|/ν̃ = [10, 2.5, 0, 0]   (13, 17)
    # s_a = 1/10, ν̄_s = 0 + 0.1 Δ* = [0.1, 0.025, 0, 0]                                      (19)
    st = scale_method_one(np.array([2.0, 0.5, 0.0, 0.0]), Z4, LIM, 0.1)
    assert st.s_v == 0.5
    assert st.s_a == pytest.approx(0.1, rel=1e-15)
    np.testing.assert_allclose(st.nu_s, [0.1, 0.025, 0.0, 0.0], rtol=1e-15)
    assert st.amp_mask == 0b0001  # only u exceeded its amplitude (p is exactly at the limit)
    assert st.rate_mask == 0b0011  # u and p exceeded ν̃
    np.testing.assert_array_equal(st.amp_active, [True, False, False, False])
    np.testing.assert_array_equal(st.rate_active, [True, True, False, False])
    assert st.dt == 0.1
    assert st.held is False
    assert st.faults == 0
    assert st.limited is True


def test_method_one_from_nonzero_prev_keeps_the_step_direction() -> None:
    prev = np.array([0.5, -0.2, 0.1, 0.0])
    c = np.array([0.8, 0.4, 0.1, -0.3])  # feasible in D_ν: s_v = 1
    st = scale_method_one(c, prev, LIM, 0.2)  # ν̃ = 0.2; Δ* = [.3, .6, 0, -.3] → s_a = 1/3
    assert st.s_v == 1.0
    assert st.s_a == pytest.approx(1 / 3, rel=1e-15)
    np.testing.assert_allclose(st.nu_s, prev + (c - prev) / 3, rtol=1e-15, atol=1e-16)


def test_method_two_worked_by_hand() -> None:
    # same data: box per axis [max(−ν_m, −ν̃), min(ν_m, ν̃)] = [−0.1, 0.1] → clip([1, 0.25, 0, 0])
    st = scale_method_two(np.array([2.0, 0.5, 0.0, 0.0]), Z4, LIM, 0.1)
    np.testing.assert_array_equal(st.nu_s, [0.1, 0.1, 0.0, 0.0])
    assert st.s_v == 0.5
    assert st.s_a == 1.0
    assert st.amp_mask == 0b0001
    assert st.rate_mask == 0b0011


def test_method_two_rate_box_is_centred_on_the_previous_output() -> None:
    """Pins the correction of eq. 22 (spec §5.3): the box is centred on ν_s(t−τ_s), not ν*_c(t−τ_s).

    With the printed box the second sample after a jump of the command could move by the whole jump.
    """
    c = np.array([1.0, 0.0, 0.0, 0.0])
    first = scale_method_two(c, Z4, LIM, 0.1)
    second = scale_method_two(c, first.nu_s, LIM, 0.1)
    np.testing.assert_allclose(second.nu_s, [0.2, 0, 0, 0], rtol=1e-15)


def test_saturation_clips_each_axis_and_ignores_rate() -> None:
    st = scale_saturation(np.array([2.0, -0.7, 0.3, 0.5]), None, LIM)
    np.testing.assert_array_equal(st.nu_s, [1.0, -0.5, 0.3, 0.5])
    assert st.amp_mask == 0b0011
    assert st.rate_mask == 0
    assert st.s_v == 1.0
    assert st.s_a == 1.0
    # prev and dt are not used (a finite prev outside D_ν included); dt = -1 is rejected since
    # issue 12 (test_saturation_rejects_dt_minus_one_and_never_echoes_it)
    st2 = scale_saturation([2.0, -0.7, 0.3, 0.5], np.full(4, 99.0), LIM, 0.5)
    np.testing.assert_array_equal(st2.nu_s, st.nu_s)


@pytest.mark.parametrize("law", [scale_method_one, scale_method_two, scale_saturation])
def test_feasible_command_passes_unchanged(law) -> None:  # type: ignore[no-untyped-def]
    prev = np.array([0.2, 0.1, -0.1, 0.0])
    c = prev + np.array([0.05, -0.05, 0.02, 0.0])  # inside D_ν and inside prev + D_a (ν̃ = 0.1)
    st = law(c, prev, LIM, 0.1)
    np.testing.assert_allclose(st.nu_s, c, rtol=0, atol=1e-16)
    assert st.amp_mask == 0
    assert st.rate_mask == 0
    assert not st.limited


def test_six_vector_in_six_vector_out() -> None:
    c6 = np.array([2.0, 0.0, 0.0, 0.5, 0.0, 0.0])  # [u, v, w, p, q, r]
    st = scale_method_one(c6, Z4, LIM, 0.1)
    np.testing.assert_allclose(st.nu_s, [0.1, 0, 0, 0.025, 0, 0], rtol=1e-15)
    # v and w are not commanded: they come back as 0 whatever they were
    st = scale_method_two(np.array([0.0, 3.0, -3.0, 0.0, 0.0, 0.0]), np.zeros(6), LIM, 0.1)
    np.testing.assert_array_equal(st.nu_s, np.zeros(6))


def test_batch_with_broadcast_prev_and_dt() -> None:
    c = np.array([[2.0, 0.5, 0.0, 0.0], [0.05, 0.0, 0.0, 0.0], [-3.0, 0.0, 1.0, 0.0]])
    dt = np.array([0.1, 0.1, 0.2])
    st = scale_method_one(c, Z4, LIM, dt)
    assert st.nu_s.shape == (3, 4)
    assert st.s_v.shape == (3,)
    assert st.amp_mask.dtype == np.uint8
    for k in range(3):
        row = scale_method_one(c[k], Z4, LIM, float(dt[k]))
        np.testing.assert_array_equal(st.nu_s[k], row.nu_s)
        assert (st.s_v[k], st.s_a[k], st.amp_mask[k], st.rate_mask[k]) == (
            row.s_v,
            row.s_a,
            row.amp_mask,
            row.rate_mask,
        )
    assert st.amp_active.shape == (3, 4)
    np.testing.assert_array_equal(st.limited, [True, False, True])


def test_batch_of_higher_rank() -> None:
    rng = np.random.default_rng(1)
    c = rng.normal(size=(2, 3, 4))
    dt = np.array([0.05, 0.1, 0.2])  # broadcast along the last batch axis
    st = scale_method_two(c, Z4, LIM, dt)
    assert st.nu_s.shape == (2, 3, 4)
    for i in range(2):
        for j in range(3):
            np.testing.assert_array_equal(
                st.nu_s[i, j], scale_method_two(c[i, j], Z4, LIM, float(dt[j])).nu_s
            )


def test_lists_and_ints_are_accepted() -> None:
    st = scale_method_one([2, 0, 0, 0], [0, 0, 0, 0], LIM, 1)
    np.testing.assert_array_equal(st.nu_s, [1.0, 0, 0, 0])


# ---------------------------------------------------------------------------------------------------
def test_limits_broadcast_copy_and_freeze() -> None:
    src = np.array([1.0, 2.0, 3.0, 4.0])
    lim = ScalingLimits(src, 0.5)
    src[0] = 100.0
    assert lim.nu_max[0] == 1.0
    np.testing.assert_array_equal(lim.a_max, [0.5] * 4)
    with pytest.raises(ValueError, match="read-only"):
        lim.nu_max[0] = 3.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        lim.nu_max = np.ones(4)  # type: ignore[misc]
    np.testing.assert_allclose(lim.rate_bound(0.1), [0.05] * 4)
    assert lim.rate_bound([0.1, 0.2]).shape == (2, 4)
    assert lim.contains([1.0, -2.0, 0, 4.0])
    assert not lim.contains([1.1, 0, 0, 0])
    assert "nu_max=[1.0, 2.0, 3.0, 4.0]" in repr(lim)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"nu_max": 1.0, "a_max": [1, 1, -0.4, 1]},
            r"a_max\[2\] = -0.4 must be finite and > 0 \(rad/s\^2\)",
        ),
        (
            {"nu_max": [0, 1, 1, 1], "a_max": 1.0},
            r"nu_max\[0\] = 0.0 must be finite and > 0 \(m/s\)",
        ),
        ({"nu_max": [1, np.nan, 1, 1], "a_max": 1.0}, r"nu_max\[1\] = nan .*\(rad/s\)"),
        ({"nu_max": 1.0, "a_max": [np.inf, 1, 1, 1]}, r"a_max\[0\] = inf .*\(m/s\^2\)"),
        ({"nu_max": [1, 1, 1], "a_max": 1.0}, r"nu_max must be a scalar or have length 4"),
        ({"nu_max": "fast", "a_max": 1.0}, r"nu_max = 'fast' is not numeric"),
    ],
)
def test_limits_reject_bad_values(kwargs, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValidationError, match=message):
        ScalingLimits(**kwargs)


def test_step_record_is_immutable_and_compared_by_identity() -> None:
    st = scale_method_one(np.ones(4), Z4, LIM, 0.1)
    assert isinstance(st, ScalingStep)
    with pytest.raises(AttributeError):
        st.s_v = 2.0  # type: ignore[misc]
    again = scale_method_one(np.ones(4), Z4, LIM, 0.1)
    assert st == st
    assert st != again
    assert hash(st) != hash(again)
    # the returned array is a new object each call: never a reused buffer
    assert st.nu_s is not again.nu_s


@pytest.mark.parametrize("module", ["laws", "limits", "scaler"])
def test_docstring_examples_run(module: str) -> None:
    import doctest
    import importlib

    mod = importlib.import_module(f"velscale.scaling.{module}")
    extra = {"np": np, "ScalingLimits": ScalingLimits}
    result = doctest.testmod(mod, extraglobs=extra, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0
    assert result.failed == 0


# ------------------------------------------------------------------------------------------------
# extreme inputs: the rare branch of the kernels (ratios beyond 2^1000, an overflowed Δ*)
# ------------------------------------------------------------------------------------------------


def test_method_one_keeps_the_rate_limit_when_the_ratio_overflows() -> None:
    # |Δ*_0| / ν̃_0 = 1e308 / 1e-8 = 1e316 is beyond the float range: s_a = 1e-316 (subnormal)
    lim = ScalingLimits(1e308, 1.0)
    st = scale_method_one(np.array([1e308, 0.0, 0.0, 0.0]), Z4, lim, 1e-8)
    np.testing.assert_allclose(st.nu_s, [1e-8, 0, 0, 0], rtol=1e-15)
    assert st.s_a == pytest.approx(1e-316, rel=1e-6)  # a subnormal s_a has fewer digits
    assert st.rate_mask == 0b0001
    # Δ*_0 = 1e308 − (−1e308) overflows: the step is still at most ν̃ = 1 (here 0: an ulp of 1e308)
    prev = np.array([-1e308, 0.0, 0.0, 0.0])
    st = scale_method_one(np.array([1e308, 0.0, 0.0, 0.0]), prev, lim, 1.0)
    assert np.all(np.isfinite(st.nu_s))
    assert abs(st.nu_s[0] - prev[0]) <= 1.0
    assert 0.0 < st.s_a < 1e-300


def test_method_one_true_factor_below_the_float_range_is_reported_as_the_smallest_float() -> None:
    lim = ScalingLimits(1.7e308, 2.3e-308)
    st = scale_method_one(np.array([1.7e308, 0.0, 0.0, 0.0]), Z4, lim, 1.0)  # s_a ≈ 1e-616
    assert st.s_a == 5e-324
    np.testing.assert_allclose(st.nu_s, [2.3e-308, 0, 0, 0], rtol=1e-14)


@pytest.mark.parametrize("law", [scale_method_one, scale_method_two])
def test_prescale_keeps_the_direction_when_the_ratio_overflows(law) -> None:  # type: ignore[no-untyped-def]
    # |ν_ic| / ν_im = 1.7e308 / 1e-300: s_v = 5.9e-609 is not a float, ν̄*_c still is
    lim = ScalingLimits(1e-300, 1e300)
    c = np.array([1.7e308, 1e308, 0.0, -1.7e307])
    st = law(c, Z4, lim, 1.0)
    np.testing.assert_allclose(st.nu_s, c / 1.7e308 * 1e-300, rtol=1e-15)
    assert st.s_v == 5e-324  # the true factor underflows
    assert st.amp_mask == 0b1011


def test_wide_kernels_equal_the_common_path_on_ordinary_inputs() -> None:
    """The rare branch is a second implementation of each law: pin it to the first."""
    rng = np.random.default_rng(11)
    for _ in range(500):
        nu = rng.uniform(0.1, 3.0, 4)
        a = rng.uniform(0.1, 5.0, 4)
        c = rng.normal(scale=rng.choice([0.5, 2.0, 20.0]), size=4) * nu
        prev = rng.uniform(-1.0, 1.0, 4) * nu
        dt = float(rng.uniform(1e-3, 0.5))
        lim = ScalingLimits(nu, a).kernel
        for name, row in (("I", K.method_one), ("II", K.method_two)):
            out = np.empty(4)
            ref = row(c, prev, lim, dt, out)
            wide_out = np.empty(4)
            wide = K._wide(get_law(name).code, c, prev, lim, dt, wide_out)
            np.testing.assert_allclose(wide_out, out, rtol=1e-14, atol=1e-15)
            np.testing.assert_allclose(wide[:2], ref[:2], rtol=1e-14)
            assert wide[2:4] == ref[2:4]


def test_batch_with_wide_rows_equals_row_by_row() -> None:
    lim = ScalingLimits(1e308, [1.0, 1e300, 1.0, 1.0])
    c = np.array([[1e308, 0, 0, 0], [0.5, 0.1, 0, 0], [-1e308, 1e308, 0, 0], [2.0, 0, 0, 0]])
    prev = np.array([[0, 0, 0, 0], [0, 0, 0, 0], [1e308, 0, 0, 0], [0, 0, 0, 0.0]])
    for law in (scale_method_one, scale_method_two):
        batch = law(c, prev, lim, 0.5)
        for k in range(4):
            row = law(c[k], prev[k], lim, 0.5)
            np.testing.assert_array_equal(batch.nu_s[k], row.nu_s)
            assert (batch.s_v[k], batch.s_a[k]) == (row.s_v, row.s_a)
            assert (batch.amp_mask[k], batch.rate_mask[k]) == (row.amp_mask, row.rate_mask)


def test_dt_of_the_record_is_a_float_for_a_scalar_dt_and_the_batch_shape_otherwise() -> None:
    c = np.ones((3, 2, 4))
    assert type(scale_method_one(c, Z4, LIM, 0.1).dt) is float
    st = scale_method_two(c, Z4, LIM, np.array([0.1, 0.2]))  # broadcasts along the last batch axis
    assert st.dt.shape == (3, 2)
    np.testing.assert_array_equal(st.dt[:, 1], 0.2)


@pytest.mark.parametrize("law", [scale_method_one, scale_method_two])
def test_wide_prescale_stays_inside_the_amplitude_box(law) -> None:  # type: ignore[no-untyped-def]
    # the wide prescale with no rate limit acting returns ν̄*_c itself, so it must be clamped to D_ν
    # (the float-range property found a sequence an ulp outside; this exercises the same path)
    lim = ScalingLimits([1e300, 1e300, 1.964574423515453e-132, 1e300], 1e300)
    for prev in (
        Z4,
        np.array([3.16721803e-140, 3.16721803e-140, 1.96457442e-132, 3.16721803e-140]),
    ):
        st = law(np.array([1e300, 1e300, 6.20283923e307, 1e300]), prev, lim, 1e-12)
        assert np.all(np.abs(st.nu_s) <= lim.nu_max)
