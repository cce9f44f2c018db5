"""`VelocityScaler`: absolute time, varying dt, reset, hold mode, 6-vectors, `run`."""

from __future__ import annotations

import numpy as np
import pytest

from velscale.errors import ValidationError
from velscale.scaling import ScalingLimits, VelocityScaler, scale_method_one, scale_method_two

LIM = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=[1.0, 2.0, 2.0, 2.0])
C = np.array([2.0, 0.5, -0.3, 0.1])


def test_dt_is_derived_from_absolute_time() -> None:
    block = VelocityScaler(LIM, "I", t0=10.0)
    a = block.step(10.1, C)
    b = block.step(10.35, C)  # τ_s = 0.25 s this time
    assert a.dt == pytest.approx(0.1)
    assert b.dt == pytest.approx(0.25)
    ref_a = scale_method_one(C, np.zeros(4), LIM, 10.1 - 10.0)
    ref_b = scale_method_one(C, ref_a.nu_s, LIM, 10.35 - 10.1)
    np.testing.assert_array_equal(a.nu_s, ref_a.nu_s)
    np.testing.assert_array_equal(b.nu_s, ref_b.nu_s)
    assert block.t == 10.35
    np.testing.assert_array_equal(block.nubar_s, b.nu_s)


def test_records_do_not_alias_the_state() -> None:
    block = VelocityScaler(LIM, "II")
    a = block.step(0.1, C)
    a.nu_s[:] = 123.0  # the caller owns the record's array
    b = block.step(0.2, C)
    assert np.all(np.abs(b.nu_s) <= LIM.nu_max)
    np.testing.assert_allclose(b.nu_s[0], 0.2)


@pytest.mark.parametrize(
    ("name", "code"),
    [
        ("I", "I"),
        ("1", "I"),
        ("ii", "II"),
        ("sat", "saturation"),
        ("SATURATION", "saturation"),
        ("none", "none"),
    ],
)
def test_method_names(name: str, code: str) -> None:
    assert VelocityScaler(LIM, name).method == code


def test_unknown_method_and_option() -> None:
    with pytest.raises(
        ValidationError,
        match=r"method = 'III' must be one of 'I', 'II', 'saturation', 'none', 'I-jerk' "
        r"\(case-insensitive; aliases: 1, one, method-i, 2, two, method-ii, sat, jerk\)",
    ):
        VelocityScaler(LIM, "III")
    with pytest.raises(ValidationError, match=r"on_invalid = 'ignore' must be 'raise' or 'hold'"):
        VelocityScaler(LIM, on_invalid="ignore")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match=r"limits must be a velscale\.scaling\.ScalingLimits"):
        VelocityScaler({"nu_max": 1}, "I")  # type: ignore[arg-type]


def test_none_and_saturation_methods() -> None:
    np.testing.assert_array_equal(VelocityScaler(LIM, "none").step(0.1, C).nu_s, C)
    np.testing.assert_array_equal(
        VelocityScaler(LIM, "saturation").step(0.1, C).nu_s, [1.0, 0.5, -0.3, 0.1]
    )


def test_reset_validates_the_initial_output() -> None:
    block = VelocityScaler(LIM, "I")
    block.reset(5.0, [0.5, 0.1, 0.0, 0.0])
    assert block.t == 5.0
    np.testing.assert_array_equal(block.nubar_s, [0.5, 0.1, 0, 0])
    with pytest.raises(
        ValidationError,
        match=r"nubar_s0\[1\] = 0.6 must lie in the amplitude box \[-0.5, 0.5\] \(p, rad/s",
    ):
        block.reset(0.0, [0.0, 0.6, 0.0, 0.0])
    with pytest.raises(ValidationError, match=r"nubar_s0\[4\] = nan must be finite"):
        block.reset(0.0, [0.0, 0, 0, 0.1, np.nan, 0])  # 6-vector: index 4 is q
    with pytest.raises(ValidationError, match=r"t0 = inf must be finite \(s\)"):
        block.reset(np.inf)
    with pytest.raises(ValidationError, match=r"nubar_s0 must have shape \(4,\) or \(6,\)"):
        block.reset(0.0, np.zeros((2, 4)))
    # a 6-vector initial output: v and w are dropped
    block.reset(0.0, [0.2, 9.0, 9.0, 0.1, 0.0, 0.0])
    np.testing.assert_array_equal(block.nubar_s, [0.2, 0.1, 0.0, 0.0])


def test_time_must_increase_and_state_is_kept_on_error() -> None:
    block = VelocityScaler(LIM, "I")
    first = block.step(0.1, C)
    for t in (0.1, 0.05):
        with pytest.raises(
            ValidationError, match=rf"t = {t} must be later than the previous sample t = 0.1"
        ):
            block.step(t, C)
    with pytest.raises(ValidationError, match=r"t = nan must be finite \(s\)"):
        block.step(float("nan"), C)
    with pytest.raises(ValidationError, match=r"nubar_c\[2\] = nan must be finite \(q, rad/s\)"):
        block.step(0.2, np.array([0.0, 0.0, np.nan, 0.0]))
    with pytest.raises(ValidationError, match=r"nubar_c\[1\] = inf must be finite \(v, m/s\)"):
        block.step(0.2, [0.0, np.inf, 0.0, 0.0, 0.0, 0.0])  # v of a 6-vector
    with pytest.raises(ValidationError, match=r"nubar_c must have shape \(4,\) .* got \(5,\)"):
        block.step(0.2, np.zeros(5))
    with pytest.raises(ValidationError, match=r"t = 'soon' is not a number"):
        block.step("soon", C)  # type: ignore[arg-type]
    assert block.t == 0.1
    assert block.faults == 0
    np.testing.assert_array_equal(block.nubar_s, first.nu_s)


def test_hold_returns_the_last_valid_output_and_counts_faults() -> None:
    block = VelocityScaler(LIM, "II", on_invalid="hold")
    good = block.step(0.1, C)
    held = block.step(0.2, np.array([np.nan, 0, 0, 0]))  # bad command, good time: clock advances
    np.testing.assert_array_equal(held.nu_s, good.nu_s)
    assert held.held is True
    assert held.faults == 1
    assert held.dt == pytest.approx(0.1)
    assert block.t == 0.2
    late = block.step(0.15, C)  # time went back: held, clock kept
    assert late.held
    assert late.faults == 2
    assert np.isnan(late.dt)
    assert block.t == 0.2
    junk = block.step(0.3, np.zeros(3))  # unreadable sample
    assert junk.held
    assert junk.faults == 3
    np.testing.assert_array_equal(junk.nu_s, good.nu_s)
    nxt = block.step(0.3, C)
    assert not nxt.held
    assert nxt.faults == 3
    assert nxt.dt == pytest.approx(0.1)
    assert block.faults == 3
    block.reset(0.0)
    assert block.faults == 0


def test_six_vectors_through_the_block() -> None:
    block = VelocityScaler(LIM, "I")
    st = block.step(0.1, [2.0, 1.0, 1.0, 0.5, -0.3, 0.1])
    assert st.nu_s.shape == (6,)
    assert st.nu_s[1] == 0.0
    assert st.nu_s[2] == 0.0
    ref = scale_method_one(C, np.zeros(4), LIM, 0.1)
    np.testing.assert_array_equal(st.nu_s[[0, 3, 4, 5]], ref.nu_s)


def test_run_equals_step_by_step_and_continues_the_state() -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.01, 0.2, 50))
    c = rng.normal(scale=2.0, size=(50, 4))
    for method in ("I", "II", "saturation", "none"):
        a = VelocityScaler(LIM, method)
        b = VelocityScaler(LIM, method)
        whole = a.run(t[:30], c[:30])
        rest = a.run(t[30:], c[30:])
        steps = [b.step(float(t[k]), c[k]) for k in range(50)]
        np.testing.assert_array_equal(np.vstack([whole.nu_s, rest.nu_s]), [s.nu_s for s in steps])
        np.testing.assert_array_equal(np.concatenate([whole.s_a, rest.s_a]), [s.s_a for s in steps])
        np.testing.assert_array_equal(
            np.concatenate([whole.rate_mask, rest.rate_mask]), [s.rate_mask for s in steps]
        )
        np.testing.assert_array_equal(np.concatenate([whole.dt, rest.dt]), [s.dt for s in steps])


def test_run_is_atomic_on_error_and_holds_in_hold_mode() -> None:
    t = np.array([0.1, 0.2, 0.2, 0.3])
    c = np.ones((4, 4)) * 0.3
    block = VelocityScaler(LIM, "I")
    with pytest.raises(
        ValidationError, match=r"sample 2: t = 0.2 must be later than the previous sample t = 0.2"
    ):
        block.run(t, c)
    assert block.t == 0.0
    np.testing.assert_array_equal(block.nubar_s, np.zeros(4))
    with pytest.raises(ValidationError, match=r"nubar_c must have shape \(4, 4\) or \(4, 6\)"):
        block.run(t, np.ones((3, 4)))
    with pytest.raises(ValidationError, match=r"t must have shape \(n,\)"):
        block.run(np.ones((2, 2)), np.ones((2, 4)))
    hold = VelocityScaler(LIM, "I", on_invalid="hold")
    out = hold.run(t, c)
    np.testing.assert_array_equal(out.held, [False, False, True, False])
    np.testing.assert_array_equal(out.nu_s[2], out.nu_s[1])
    assert out.faults == 1
    assert np.isnan(out.dt[2])
    six = VelocityScaler(LIM, "II").run([0.1, 0.2], np.zeros((2, 6)))
    assert six.nu_s.shape == (2, 6)


def test_repr_and_properties() -> None:
    block = VelocityScaler(LIM, "II", on_invalid="hold", t0=1.0)
    assert block.limits is LIM
    assert block.on_invalid == "hold"
    assert "method='II'" in repr(block)
    assert "t=1.0" in repr(block)
    r = scale_method_two(C, np.zeros(4), LIM, 0.5)
    np.testing.assert_array_equal(block.step(1.5, C).nu_s, r.nu_s)


def test_run_holds_a_bad_v_or_w_like_step() -> None:
    c = np.array([[1.0, np.nan, 0, 0, 0, 0], [1.0, 0, 0, 0, 0, 0], [1, 0, np.inf, 0, 0, 0]])
    t = [1.0, 2.0, 3.0]
    a = VelocityScaler(LIM, "II", on_invalid="hold")
    b = VelocityScaler(LIM, "II", on_invalid="hold")
    whole = a.run(t, c)
    steps = [b.step(t[k], c[k]) for k in range(3)]
    np.testing.assert_array_equal(whole.held, [True, False, True])
    np.testing.assert_array_equal(whole.nu_s, [s.nu_s for s in steps])
    np.testing.assert_array_equal(whole.dt, [s.dt for s in steps])  # the clock advanced
    assert whole.faults == 2 == steps[-1].faults
    assert a.t == b.t == 3.0
    with pytest.raises(
        ValidationError, match=r"sample 0: nubar_c\[1\] = nan must be finite \(v, m/s\)"
    ):
        VelocityScaler(LIM, "II").run(t, c)


def test_interval_that_breaks_the_dt_rule_names_the_rule() -> None:
    block = VelocityScaler(ScalingLimits(1.0, [1.0, 1e-300, 1.0, 1.0]), "I")
    with pytest.raises(
        ValidationError,
        match=r"t = 1e-10 \(previous sample t = 0.0\): dt = t - t_prev = 1e-10 s: a_max\[1\]\*dt = "
        r"1e-310 must be >= 2.2250738585072014e-308",
    ):
        block.step(1e-10, np.zeros(4))
    with pytest.raises(ValidationError, match=r"dt = t - t_prev = 5e-324 must be >= 2.22"):
        VelocityScaler(LIM, "II").step(5e-324, np.zeros(4))
    with pytest.raises(ValidationError, match=r"sample 1: t = 5e-324 .*must be >= 2.22"):
        VelocityScaler(LIM, "II", t0=-1.0).run([0.0, 5e-324], np.zeros((2, 4)))
    held = VelocityScaler(LIM, "II", on_invalid="hold").step(5e-324, np.zeros(4))
    assert held.held
    assert np.isnan(held.dt)


def test_canonical_method_is_the_one_alias_table() -> None:
    from velscale.scaling import canonical_method

    cases: list[tuple[object, str]] = [
        ("I", "I"), (" one ", "I"), ("Method-I", "I"), (1, "I"), ("2", "II"), ("TWO", "II"),
        ("method-ii", "II"), ("Sat", "saturation"), ("SATURATION", "saturation"), ("None", "none"),
    ]  # fmt: skip
    for alias, name in cases:
        assert canonical_method(alias) == name
        assert VelocityScaler(LIM, alias).method == name  # type: ignore[arg-type]
    for bad in ("III", True, 1.0, None, 3):
        with pytest.raises(
            ValidationError, match=r"must be one of 'I', 'II', 'saturation', 'none'"
        ):
            canonical_method(bad)
