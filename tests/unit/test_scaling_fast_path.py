"""The lean call of `VelocityScaler.step` (one workspace vector; Numba's dispatch tests the types).

Every input the fast path refuses must take the general path with the same result, and the state the
workspace holds must follow `reset`, `set_limits` and `run`.
"""

from __future__ import annotations

import numpy as np
import pytest

from velscale.errors import ValidationError
from velscale.scaling import (
    ScalingLimits,
    VelocityScaler,
    scale_method_one,
    scale_method_two,
    scale_method_two_qp,
)

LIM = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=[1.0, 2.0, 2.0, 2.0])
CMD = np.array([2.0, -0.3, 0.7, 0.1])


def _pair(method: str = "I", **kw):  # type: ignore[no-untyped-def]
    return VelocityScaler(LIM, method, **kw), VelocityScaler(LIM, method, **kw)


def _same(a, b) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_array_equal(a.nu_s, b.nu_s)
    assert (a.s_v, a.s_a, a.amp_mask, a.rate_mask, a.held, a.faults, a.timed_out) == (
        b.s_v, b.s_a, b.amp_mask, b.rate_mask, b.held, b.faults, b.timed_out,
    )  # fmt: skip
    assert a.dt == b.dt or (np.isnan(a.dt) and np.isnan(b.dt))


@pytest.mark.parametrize("method", ["I", "II", "saturation", "none"])
@pytest.mark.parametrize(
    "variant",
    [
        lambda c: c.astype(np.float32),  # another dtype
        lambda c: np.repeat(c, 2)[::2],  # strided
        lambda c: c.tolist(),  # a list
        lambda c: np.insert(c, 1, [0.0, 0.0]),  # a 6-vector [u, v, w, p, q, r]
    ],
)
def test_refused_inputs_take_the_general_path_with_the_same_result(method, variant) -> None:  # type: ignore[no-untyped-def]
    fast, other = _pair(method)
    for k in range(1, 6):
        given = variant(CMD * k / 3)
        c = np.array(given, dtype=np.float64)  # what the general path reads
        a = fast.step(0.01 * k, c[[0, 3, 4, 5]] if c.shape == (6,) else c)
        b = other.step(0.01 * k, given)
        np.testing.assert_array_equal(
            a.nu_s, b.nu_s[[0, 3, 4, 5]] if b.nu_s.shape == (6,) else b.nu_s
        )
        assert (a.s_v, a.s_a, a.amp_mask, a.rate_mask, a.dt) == (
            b.s_v,
            b.s_a,
            b.amp_mask,
            b.rate_mask,
            b.dt,
        )
    np.testing.assert_array_equal(fast.nubar_s, other.nubar_s)


def test_times_of_other_real_types_are_read_as_floats_and_bools_are_refused() -> None:
    fast, other = _pair()
    for k, t in enumerate([1, np.float32(2.0), np.int64(3)], start=1):
        _same(fast.step(t, CMD), other.step(float(t), CMD.copy()))
        assert fast.t == float(k)
    for bad in (True, np.True_):
        with pytest.raises(ValidationError, match=r"t = .*True_? is not a number \(s\)"):
            fast.step(bad, CMD)
    held = VelocityScaler(LIM, "I", on_invalid="hold").step(True, CMD)
    assert held.held
    assert held.faults == 1
    assert np.isnan(held.dt)


def test_a_stored_result_never_changes_and_each_step_has_a_new_array() -> None:
    block = VelocityScaler(LIM, "I")
    first = block.step(0.01, CMD)
    kept = first.nu_s.copy()
    second = block.step(0.02, CMD)
    assert first.nu_s is not second.nu_s
    np.testing.assert_array_equal(first.nu_s, kept)
    assert not np.shares_memory(first.nu_s, second.nu_s)


def test_the_workspace_follows_reset_set_limits_and_run() -> None:
    fast, other = _pair("II")
    for block in (fast, other):
        block.step(0.01, CMD)
        block.reset(1.0, [0.2, 0.1, 0.0, -0.1])
        block.set_limits(ScalingLimits(nu_max=0.3, a_max=0.5))
        block.run([1.01, 1.02], np.stack([CMD, CMD]))
    a = fast.step(1.03, CMD)
    b = other.step(1.03, CMD.tolist())  # the general path reads the same state and limits
    _same(a, b)
    assert fast.t == 1.03
    np.testing.assert_array_equal(a.nu_s, fast.nubar_s)


def test_invalid_samples_on_the_fast_path_raise_or_hold_as_before() -> None:
    block = VelocityScaler(LIM, "I")
    block.step(0.01, CMD)
    with pytest.raises(ValidationError, match=r"nubar_c\[2\] = nan must be finite"):
        block.step(0.02, np.array([0.0, 0.0, np.nan, 0.0]))
    with pytest.raises(ValidationError, match="must be later than the previous sample"):
        block.step(0.01, CMD)
    hold = VelocityScaler(LIM, "I", on_invalid="hold")
    ok = hold.step(0.01, CMD)
    bad = hold.step(0.02, np.array([np.inf, 0.0, 0.0, 0.0]))
    assert bad.held
    assert bad.faults == 1
    assert bad.dt == pytest.approx(0.01)
    np.testing.assert_array_equal(bad.nu_s, ok.nu_s)
    assert hold.t == 0.02  # a valid time advances the clock of a held sample


@pytest.mark.parametrize("law", [scale_method_one, scale_method_two])
def test_a_batch_equals_its_rows_and_names_the_first_bad_row(law) -> None:  # type: ignore[no-untyped-def]
    n = 20_005
    rng = np.random.default_rng(3)
    c = rng.normal(scale=1.2, size=(n, 4)) * LIM.nu_max
    p = rng.uniform(-1.0, 1.0, size=(n, 4)) * LIM.nu_max
    c[7] = [1e308, -1e-300, 5e307, 0.0]  # the rare branch
    dt = rng.uniform(0.008, 0.012, n)
    whole = law(c, p, LIM, dt)
    for k in (0, 7, 8191, 8192, n // 2, n - 1):
        row = law(c[k], p[k], LIM, float(dt[k]))
        np.testing.assert_array_equal(whole.nu_s[k], row.nu_s)
        assert (whole.s_v[k], whole.s_a[k], whole.amp_mask[k], whole.rate_mask[k]) == (
            row.s_v, row.s_a, row.amp_mask, row.rate_mask,
        )  # fmt: skip
    c[n - 2, 1] = np.nan  # two bad rows: the first is named
    c[8195, 2] = np.inf
    with pytest.raises(ValidationError, match=r"nubar_c\[8195, 2\] = inf"):
        law(c, p, LIM, dt)


def test_the_lean_qp_row_equals_the_general_path() -> None:
    pytest.importorskip("daqp")
    rng = np.random.default_rng(4)
    for _ in range(50):
        c = rng.normal(scale=1.2, size=4) * LIM.nu_max
        p = rng.uniform(-1.0, 1.0, size=4) * LIM.nu_max
        a = scale_method_two_qp(c, p, LIM, 0.01)
        b = scale_method_two_qp(c.tolist(), p.tolist(), LIM, 0.01)  # not the lean path
        np.testing.assert_array_equal(a.nu_s, b.nu_s)
        assert (a.s_v, a.s_a, a.amp_mask, a.rate_mask, a.dt) == (
            b.s_v, b.s_a, b.amp_mask, b.rate_mask, b.dt,
        )  # fmt: skip
    with pytest.raises(ValidationError, match=r"nubar_s_prev\[0\] = 2.0 must lie in the amplitude"):
        scale_method_two_qp(np.zeros(4), np.array([2.0, 0.0, 0.0, 0.0]), LIM, 0.01)


@pytest.mark.parametrize("length", [2, 4, 6])
def test_a_command_of_another_length_than_the_named_axes_is_refused_and_changes_nothing(
    length: int,
) -> None:
    """A 3-axis block given a float64 vector of another length: an error naming the axes, and the
    state untouched (the paper's 4-entry fast path once read such a command past the 3-entry state)."""
    lim = ScalingLimits([1.0, 0.5, 2.0], [0.5, 0.5, 1.0], axes=("vx", "vy", "wz"))
    block = VelocityScaler(lim, "I")
    with pytest.raises(ValidationError, match=r"shape \(3,\) \[vx, vy, wz\]"):
        block.step(0.1, np.ones(length))
    assert block.t == 0.0
    assert block.nubar_s.tolist() == [0.0, 0.0, 0.0]
    np.testing.assert_array_equal(block.step(0.1, np.ones(3)).nu_s, [0.05, 0.05, 0.05])
