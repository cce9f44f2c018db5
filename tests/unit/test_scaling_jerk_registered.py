""" "I-jerk" as a registered law: `VelocityScaler(method="I-jerk")` equals `scale_jerk` bit for bit,
its memory (ν̄_s, a_s), reset and bumpless start, hold, the j_max field and the registry entry."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import velscale.scaling as vs
from velscale.errors import ValidationError
from velscale.scaling import (
    ScalingLimits,
    VelocityScaler,
    canonical_method,
    get_law,
    law_names,
    limits_from_mapping,
    scale_jerk,
    scale_law,
)
from velscale.scaling.jerk import JerkLimits
from velscale.scaling.registry import unregister_law

NU = [1.0, 0.5, 0.5, 0.5]
A = [1.0, 2.0, 2.0, 2.0]
LIM = ScalingLimits(NU, A, j_max=[20.0, 30.0, 30.0, 40.0])
JLIM = JerkLimits(NU, A, [20.0, 30.0, 30.0, 40.0])
C = np.array([0.8, 0.3, -0.2, 0.0])


def _same(x, y) -> bool:  # type: ignore[no-untyped-def]
    """Bit-for-bit equality of float arrays (NaN-free here)."""
    return np.array_equal(np.asarray(x).view(np.int64), np.asarray(y).view(np.int64))


def _law_by_rows(lim, t, c, t0=0.0, nu0=None, a0=None):  # type: ignore[no-untyped-def]
    """`scale_jerk` applied row by row with its own memory: the reference for the block."""
    nu = np.zeros(4) if nu0 is None else np.asarray(nu0, float)
    a = np.zeros(4) if a0 is None else np.asarray(a0, float)
    rows, t_prev = [], t0
    for k in range(len(t)):
        s = scale_jerk(c[k], nu, a, lim, float(t[k] - t_prev))
        rows.append(s)
        nu, a, t_prev = s.nu_s, s.a_s, t[k]
    return rows


# ------------------------------------------------------------------------------------------------
# the registry
# ------------------------------------------------------------------------------------------------


def test_registry_entry_names_aliases_and_memory() -> None:
    assert "I-jerk" in law_names()
    assert law_names()[:4] == ("I", "II", "saturation", "none")
    for alias in ("I-jerk", "i-jerk", " JERK ", "jerk"):
        assert canonical_method(alias) == "I-jerk"
        assert VelocityScaler(LIM, alias).method == "I-jerk"  # type: ignore[arg-type]
    law = get_law("jerk")
    assert law.memory_fields == ("nu_s", "a_s")
    assert law.state_size == 9
    assert law.code is None  # the cascade's apply_law does not know it
    assert law.block is not None
    assert "j_max" in law.limit_fields
    assert get_law("I").memory_fields == ("nu_s",)
    assert get_law("I").state_size == 5
    assert get_law("I").block is None
    with pytest.raises(ValidationError, match="built-in law 'I-jerk' cannot be removed"):
        unregister_law("jerk")


def test_package_exports_the_batch_form() -> None:
    assert vs.scale_jerk is scale_jerk
    assert vs.JerkLimits is JerkLimits


def test_pure_law_api_rejects_the_rate_memory_law_clearly() -> None:
    with pytest.raises(
        ValidationError, match=r"method = 'I-jerk' keeps the memory \('nu_s', 'a_s'\)"
    ):
        scale_law("I-jerk", C, np.zeros(4), LIM, 0.01)
    with pytest.raises(ValidationError, match=r"velscale\.scaling\.scale_jerk"):
        scale_law("jerk", [C, C], np.zeros((2, 4)), LIM, 0.01)


# ------------------------------------------------------------------------------------------------
# the j_max field
# ------------------------------------------------------------------------------------------------


def test_j_max_field_broadcast_repr_and_packing() -> None:
    lim = ScalingLimits(1.0, 2.0, j_max=5.0)
    assert lim.j_max is not None
    assert lim.j_max.tolist() == [5.0] * 4
    assert not lim.j_max.flags.writeable
    assert lim.jerk_packed is not None
    assert lim.jerk_packed.tolist() == [[1.0] * 4, [2.0] * 4, [5.0] * 4]
    assert "j_max=[5.0, 5.0, 5.0, 5.0]" in repr(lim)
    plain = ScalingLimits(1.0, 2.0)
    assert plain.j_max is None
    assert plain.jerk_packed is None
    assert "j_max" not in repr(plain)
    assert _same(plain.packed, lim.packed)  # the other laws' limits are untouched by j_max


@pytest.mark.parametrize(
    ("j_max", "message"),
    [
        ([1.0, -2.0, 1.0, 1.0], r"j_max\[1\] = -2\.0 must be finite and > 0 \(rad/s\^3\)"),
        ([0.0, 1.0, 1.0, 1.0], r"j_max\[0\] = 0\.0 must be finite and > 0 \(m/s\^3\)"),
        ([1.0, 1.0, float("nan"), 1.0], r"j_max\[2\] = nan must be finite and > 0 \(rad/s\^3\)"),
        ([1.0, 1.0, 1.0, float("inf")], r"j_max\[3\] = inf must be finite and > 0 \(rad/s\^3\)"),
        ([1.0, 1.0, 1.0, 1e-310], r"j_max\[3\] = 1e-310 must be >= 2\.2250738585072014e-308"),
        ([1.0, True, 1.0, 1.0], r"j_max\[1\] = True must be a real number, not a bool"),
        ([1.0, 2.0], r"j_max must be a scalar or have length 4, got shape \(2,\)"),
        ("fast", r"j_max = 'fast' is not numeric"),
    ],
)
def test_j_max_validation_names_field_index_value_unit(j_max, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValidationError, match=message):
        ScalingLimits(1.0, 1.0, j_max=j_max)


def test_i_jerk_needs_j_max_and_takes_issue_8_fields() -> None:
    with pytest.raises(
        ValidationError, match=r"method = 'I-jerk' needs a jerk bound: ScalingLimits"
    ):
        VelocityScaler(ScalingLimits(NU, A), "I-jerk")
    n, dt = 400, 0.01
    t = dt * np.arange(1, n + 1)
    # the lower wall nu_min: a command far below it ends on the wall, never beyond
    lim = ScalingLimits(NU, A, j_max=10.0, nu_min=[-0.2, -0.5, -0.5, -0.5])
    r = VelocityScaler(lim, "I-jerk").run(t, np.tile([-3.0, 0.0, 0.0, 0.0], (n, 1)))
    assert r.nu_s[:, 0].min() == -0.2
    assert r.nu_s[-1, 0] == -0.2
    # a_decel below a_max bounds the rate in both directions (min(a_max, a_decel), conservative)
    lim = ScalingLimits(NU, A, j_max=10.0, a_decel=0.25)
    r = VelocityScaler(lim, "I-jerk").run(t, np.tile([0.9, 0.0, 0.0, 0.0], (n, 1)))
    assert np.max(np.abs(np.diff(r.nu_s[:, 0]))) <= 0.25 * dt * (1 + 1e-12)
    # the deadband: a command inside it is 0
    lim = ScalingLimits(NU, A, j_max=10.0, deadband=0.01)
    assert not VelocityScaler(lim, "I-jerk").run(t, np.full((n, 4), 0.009)).nu_s.any()
    with pytest.raises(ValidationError, match=r"JerkLimits keeps the symmetric box"):
        JerkLimits.from_scaling(lim)
    # the pure law takes the same limits, bit for bit the block's first row
    one = scale_jerk(C, np.zeros(4), np.zeros(4), lim, dt)
    assert np.array_equal(one.nu_s, VelocityScaler(lim, "I-jerk").step(dt, C).nu_s)
    # the defaults spelled out are the paper's box: accepted
    lim = ScalingLimits(NU, A, j_max=10.0, nu_min=[-1.0, -0.5, -0.5, -0.5], a_decel=A)
    VelocityScaler(lim, "I-jerk")
    # the other laws do not read j_max (a limits file shared by a comparison)
    assert VelocityScaler(LIM, "I").step(0.01, C).nu_s.tolist() == pytest.approx(
        [0.01, 0.00375, -0.0025, 0.0]
    )


def test_limits_table_reads_j_max() -> None:
    lim = limits_from_mapping({"nu_max": NU, "a_max": A, "j_max": 7.0})
    assert lim.j_max is not None
    assert lim.j_max.tolist() == [7.0] * 4
    with pytest.raises(ValidationError, match=r"limits\.j_max\[0\] = -1\.0 must be finite and > 0"):
        limits_from_mapping({"nu_max": NU, "a_max": A, "j_max": [-1.0, 1.0, 1.0, 1.0]})


# ------------------------------------------------------------------------------------------------
# class = law, bit for bit
# ------------------------------------------------------------------------------------------------


def test_step_and_run_equal_scale_jerk_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    n = 200
    t = np.cumsum(rng.uniform(0.002, 0.03, n))
    c = rng.uniform(-2.0, 2.0, (n, 4)) * np.array(NU)
    c[50:120] = c[50]  # a constant stretch: the law brakes onto the target
    ref = _law_by_rows(JLIM, t, c)
    block = VelocityScaler(LIM, "I-jerk")
    for k in range(n):
        s = block.step(float(t[k]), c[k])
        r = ref[k]
        assert _same(s.nu_s, r.nu_s)
        assert _same(block.rate_s, r.a_s)
        assert (s.s_v, s.s_a, s.amp_mask, s.rate_mask, s.dt) == (
            r.s_v,
            r.s_a,
            r.amp_mask,
            r.rate_mask,
            r.dt,
        )
        assert not s.held
    other = VelocityScaler(LIM, "I-jerk")
    rec = other.run(t, c)
    assert _same(rec.nu_s, np.stack([r.nu_s for r in ref]))
    assert _same(rec.s_a, np.array([r.s_a for r in ref]))
    assert rec.rate_mask.tolist() == [r.rate_mask for r in ref]
    assert _same(other.rate_s, ref[-1].a_s)
    assert other.t == t[-1]


def test_scale_jerk_takes_scaling_limits_with_j_max() -> None:
    a = scale_jerk(C, np.zeros(4), np.zeros(4), LIM, 0.01)
    b = scale_jerk(C, np.zeros(4), np.zeros(4), JLIM, 0.01)
    assert _same(a.nu_s, b.nu_s)
    assert _same(a.a_s, b.a_s)
    assert JerkLimits.from_scaling(LIM).j_max.tolist() == JLIM.j_max.tolist()


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.lists(st.floats(min_value=1e-4, max_value=0.2), min_size=1, max_size=40),
    st.lists(
        st.lists(st.floats(min_value=-3.0, max_value=3.0), min_size=4, max_size=4),
        min_size=40,
        max_size=40,
    ),
    st.lists(st.floats(min_value=-0.9, max_value=0.9), min_size=4, max_size=4),
)
def test_block_equals_the_law_row_by_row_for_any_sequence(dts, cmds, u0) -> None:  # type: ignore[no-untyped-def]
    n = len(dts)
    t = 1.0 + np.cumsum(dts)
    c = np.array(cmds[:n]) * np.array(NU)
    nu0 = np.array(u0) * np.array(NU)
    ref = _law_by_rows(JLIM, t, c, t0=1.0, nu0=nu0)
    block = VelocityScaler(LIM, "jerk", t0=1.0, nubar_s0=nu0)
    for k in range(n):
        s = block.step(float(t[k]), c[k])
        assert _same(s.nu_s, ref[k].nu_s)
        assert _same(block.rate_s, ref[k].a_s)


# ------------------------------------------------------------------------------------------------
# reset, bumpless start, set_limits
# ------------------------------------------------------------------------------------------------


def test_reset_clears_the_rate_and_a_bumpless_start_sets_it() -> None:
    block = VelocityScaler(LIM, "I-jerk")
    for k in range(1, 6):
        block.step(0.01 * k, C)
    assert np.any(block.rate_s != 0.0)
    block.reset(2.0)
    assert block.t == 2.0
    assert block.nubar_s.tolist() == [0.0] * 4
    assert block.rate_s.tolist() == [0.0] * 4
    assert block.faults == 0
    nu0, a0 = np.array([0.2, 0.1, 0.0, 0.0]), np.array([0.5, -0.3, 0.0, 0.1])
    block.reset(5.0, nu0, a0)
    assert block.rate_s.tolist() == a0.tolist()
    s = block.step(5.01, C)
    r = scale_jerk(C, nu0, a0, JLIM, 5.01 - 5.0)
    assert _same(s.nu_s, r.nu_s)
    assert _same(block.rate_s, r.a_s)
    assert np.all(np.abs(block.rate_s - a0) <= JLIM.j_max * s.dt * (1 + 1e-12))  # no jerk step
    # the constructor takes the same memory
    b2 = VelocityScaler(LIM, "I-jerk", t0=5.0, nubar_s0=nu0, rate0=a0)
    assert _same(b2.step(5.01, C).nu_s, r.nu_s)
    # 6-vectors [u, v, w, p, q, r]: v and w are not commanded
    block.reset(0.0, [0.2, 0.0, 0.0, 0.1, 0.0, 0.0], [0.5, 0.0, 0.0, -0.3, 0.0, 0.1])
    assert block.rate_s.tolist() == [0.5, -0.3, 0.0, 0.1]


@pytest.mark.parametrize(
    ("nu0", "a0", "message"),
    [
        (
            None,
            [2.0, 0.0, 0.0, 0.0],
            r"rate0\[0\] = 2\.0 must lie in \[-1\.0, 1\.0\] \(u, m/s\^2; eq\. 10\)",
        ),
        (
            [0.99, 0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
            r"rate0\[0\] = 1\.0 cannot stop before the amplitude limit: rate\^2 must be <= 2 j_max",
        ),
        (None, [0.0, float("nan"), 0.0, 0.0], r"rate0\[1\] = nan must be finite \(p, rad/s\^2\)"),
        (None, [0.0, 0.0], r"rate0 must have shape .*got \(2,\)"),
        (
            [0.0, 0.0, 0.6, 0.0],
            None,
            r"nubar_s0\[2\] = 0\.6 must lie in the amplitude box \[-0\.5, 0\.5\]",
        ),
    ],
)
def test_reset_rejects_a_memory_the_law_cannot_continue_from(nu0, a0, message) -> None:  # type: ignore[no-untyped-def]
    block = VelocityScaler(LIM, "I-jerk")
    block.step(0.01, C)
    before = (block.t, block.nubar_s, block.rate_s)
    with pytest.raises(ValidationError, match=message):
        block.reset(1.0, nu0, a0)
    assert block.t == before[0]
    assert _same(block.nubar_s, before[1])
    assert _same(block.rate_s, before[2])


def test_rate0_is_an_error_for_a_law_without_a_rate_memory() -> None:
    with pytest.raises(ValidationError, match=r"method = 'I' keeps no rate \(memory \('nu_s',\)"):
        VelocityScaler(LIM, "I").reset(0.0, None, [0.1, 0.0, 0.0, 0.0])
    assert VelocityScaler(LIM, "I").rate_s is None


def test_set_limits_keeps_the_memory_or_refuses() -> None:
    block = VelocityScaler(LIM, "I-jerk")
    for k in range(1, 30):
        block.step(0.01 * k, C)
    nu, a = block.nubar_s, block.rate_s
    softer = ScalingLimits(NU, A, j_max=5.0)
    block.set_limits(softer)
    assert block.limits is softer
    assert _same(block.nubar_s, nu)
    assert _same(block.rate_s, a)
    s = block.step(0.30, C)
    assert _same(s.nu_s, scale_jerk(C, nu, a, softer, s.dt).nu_s)
    with pytest.raises(ValidationError, match=r"needs a jerk bound"):
        block.set_limits(ScalingLimits(NU, A))
    with pytest.raises(ValidationError, match=r"nubar_s\[0\] = .* must lie in the amplitude box"):
        block.set_limits(ScalingLimits([0.01, 0.5, 0.5, 0.5], A, j_max=5.0))
    assert block.limits is softer


# ------------------------------------------------------------------------------------------------
# invalid samples: raise and hold
# ------------------------------------------------------------------------------------------------


def test_invalid_samples_raise_with_the_usual_messages_and_keep_the_memory() -> None:
    block = VelocityScaler(LIM, "I-jerk")
    block.step(0.01, C)
    before = (block.t, block.nubar_s, block.rate_s)
    bad = [
        (0.02, np.array([np.nan, 0.0, 0.0, 0.0]), r"nubar_c\[0\] = nan must be finite \(u, m/s\)"),
        (0.01, C, r"t = 0\.01 must be later than the previous sample t = 0\.01"),
        (float("inf"), C, r"t = inf must be finite \(s\)"),
        (0.02, [1.0, 2.0], r"nubar_c must have shape \(4,\)"),
    ]
    for t, c, message in bad:
        with pytest.raises(ValidationError, match=message):
            block.step(t, c)
        assert block.t == before[0]
        assert _same(block.nubar_s, before[1])
        assert _same(block.rate_s, before[2])
    tiny = VelocityScaler(ScalingLimits(NU, A, j_max=1e-10), "I-jerk")
    with pytest.raises(ValidationError, match=r"dt = t - t_prev = 1e-309 must be >= 2\.225"):
        tiny.step(1e-309, C)
    with pytest.raises(ValidationError, match=r"j_max\[0\]\*dt = .* must be >= 2\.225.*\(m/s\^2"):
        tiny.step(1e-300, C)  # the jerk bound of one interval, j_im dt, must be a normal float
    with pytest.raises(ValidationError, match=r"sample 1: nubar_c\[2\] = nan must be finite"):
        block.run(np.array([0.02, 0.03]), np.array([C, [0.0, 0.0, np.nan, 0.0]]))
    assert block.t == before[0]
    assert _same(block.rate_s, before[2])


def test_hold_returns_the_last_output_and_keeps_the_memory() -> None:
    block = VelocityScaler(LIM, "I-jerk", on_invalid="hold")
    for k in range(1, 11):
        block.step(0.01 * k, C)
    nu, a = block.nubar_s, block.rate_s
    s = block.step(0.11, np.array([0.0, np.inf, 0.0, 0.0]))
    assert s.held
    assert s.faults == 1
    assert _same(s.nu_s, nu)
    assert _same(block.nubar_s, nu)
    assert _same(block.rate_s, a)
    assert block.t == 0.11  # a valid time still advances the clock, as for the other laws
    s = block.step(0.10, C)  # a time that is not later: held, clock kept
    assert s.held
    assert s.faults == 2
    assert np.isnan(s.dt)
    assert block.t == 0.11
    # the next valid sample continues from (ν̄_s, a_s) over the interval from the held time
    s = block.step(0.12, C)
    assert not s.held
    assert _same(s.nu_s, scale_jerk(C, nu, a, JLIM, s.dt).nu_s)
    assert s.dt == pytest.approx(0.01)


def test_hold_in_run_matches_step() -> None:
    t = np.array([0.01, 0.02, 0.03, 0.04])
    c = np.array([C, [np.nan, 0.0, 0.0, 0.0], C, C])
    a = VelocityScaler(LIM, "I-jerk", on_invalid="hold")
    b = VelocityScaler(LIM, "I-jerk", on_invalid="hold")
    rec = a.run(t, c)
    steps = [b.step(float(t[k]), c[k]) for k in range(4)]
    assert rec.held.tolist() == [s.held for s in steps] == [False, True, False, False]
    assert _same(rec.nu_s, np.stack([s.nu_s for s in steps]))
    assert _same(rec.nu_s[1], rec.nu_s[0])
    assert a.faults == b.faults == 1
    assert _same(a.rate_s, b.rate_s)


def test_tick_brakes_to_zero_without_backing_up() -> None:
    block = VelocityScaler(LIM, "I-jerk", timeout=0.05)
    t = 0.0
    for _ in range(40):
        t += 0.01
        block.step(t, C)
    sign = np.sign(block.nubar_s)
    for _ in range(300):
        t += 0.01
        s = block.tick(t)
    assert s.timed_out
    assert np.all(np.sign(block.nubar_s) * sign >= 0.0)  # no sign change (ros_controllers #359)
    assert np.abs(block.nubar_s).max() < 1e-12
