"""Every bad input to the pure laws is rejected with a message naming what, where, value and unit."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from velscale.errors import MissingExtraError, ValidationError
from velscale.scaling import (
    ScalingLimits,
    scale_method_one,
    scale_method_two,
    scale_method_two_qp,
    scale_saturation,
)

LIM = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=1.0)
Z4 = np.zeros(4)
LAWS = [scale_method_one, scale_method_two, scale_method_two_qp]


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize(
    ("c", "prev", "dt", "message"),
    [
        ([0, 0, np.nan, 0], Z4, 0.1, r"nubar_c\[2\] = nan must be finite"),
        ([np.inf, 0, 0, 0], Z4, 0.1, r"nubar_c\[0\] = inf must be finite"),
        ([[0, 0, 0, 0], [0, 0, 0, -np.inf]], Z4, 0.1, r"nubar_c\[1, 3\] = -inf must be finite"),
        (Z4, [0, np.nan, 0, 0], 0.1, r"nubar_s_prev\[1\] = nan must be finite"),
        (
            Z4,
            [0, 0.7, 0, 0],
            0.1,
            r"nubar_s_prev\[1\] = 0.7 must lie in the amplitude box \[-0.5, 0.5\] \(p, rad/s",
        ),
        (Z4, Z4, 0.0, r"dt = 0.0 must be finite and > 0 \(s\)"),
        (Z4, Z4, -0.1, r"dt = -0.1 must be finite and > 0 \(s\)"),
        (Z4, Z4, np.nan, r"dt = nan must be finite and > 0 \(s\)"),
        (Z4, Z4, np.inf, r"dt = inf must be finite and > 0 \(s\)"),
        (np.zeros((3, 4)), Z4, [0.1, 0.0, 0.1], r"dt\[1\] = 0.0 must be finite and > 0 \(s\)"),
        (Z4, Z4, "soon", r"dt = 'soon' is not numeric \(s\)"),
        (
            np.zeros(5),
            Z4,
            0.1,
            r"nubar_c must have shape \(\.\.\., 4\) \[u, p, q, r\] or \(\.\.\., 6\)",
        ),
        (Z4, np.zeros((2, 3)), 0.1, r"nubar_s_prev must have shape \(\.\.\., 4\)"),
        (3.0, Z4, 0.1, r"nubar_c must have shape .* got a scalar 3.0"),
        (
            np.zeros((3, 4)),
            np.zeros((2, 4)),
            0.1,
            r"cannot broadcast nubar_c \(3,\), nubar_s_prev \(2,\)",
        ),
        (np.zeros((3, 4)), Z4, [0.1, 0.1], r"cannot broadcast .* dt \(2,\)"),
        (["a", 0, 0, 0], Z4, 0.1, r"nubar_c = \['a', 0, 0, 0\] is not numeric"),
        ([0, 0, 0, 0, np.nan, 0], Z4, 0.1, r"nubar_c\[4\] = nan must be finite"),
        ([0, np.nan, 0, 0, 0, 0], Z4, 0.1, r"nubar_c\[1\] = nan must be finite"),
    ],
)
def test_bad_input_is_rejected(law, c, prev, dt, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValidationError, match=message):
        law(c, prev, LIM, dt)


def test_error_is_a_value_error_with_the_unit() -> None:
    with pytest.raises(ValueError, match=r"nubar_c\[0\] = nan must be finite \(u, m/s\)"):
        scale_method_one(np.array([np.nan, 0, 0, 0]), Z4, LIM, 0.1)


def test_subnormal_dt_is_rejected_with_the_rule() -> None:
    with pytest.raises(
        ValidationError,
        match=r"dt = 5e-324 must be >= 2.2250738585072014e-308 \(s; a normal float\)",
    ):
        scale_method_one(np.ones(4), Z4, ScalingLimits(1.0, 0.1), 5e-324)
    # a_max * dt is a normal float here, but 1/dt would overflow: dt itself must be normal too
    with pytest.raises(ValidationError, match=r"dt = 5e-324 must be >= 2.2250738585072014e-308"):
        scale_method_one(np.ones(4), Z4, ScalingLimits(1.0, 1e300), 5e-324)


def test_broadcast_error_points_into_the_original_input() -> None:
    prev = np.zeros((1, 4))
    prev[0, 3] = np.nan
    with pytest.raises(ValidationError, match=r"nubar_s_prev\[0, 3\] = nan"):
        scale_method_two(np.zeros((5, 4)), prev, LIM, 0.1)


@pytest.mark.parametrize("law", [*LAWS, scale_saturation])
def test_limits_must_be_scaling_limits(law) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(
        ValidationError, match=r"limits must be a velscale\.scaling\.ScalingLimits, got dict"
    ):
        law(Z4, Z4, {"nu_max": 1.0}, 0.1)


def test_saturation_rejects_non_finite_commands_only() -> None:
    with pytest.raises(ValidationError, match=r"nubar_c\[3\] = nan must be finite \(r, rad/s\)"):
        scale_saturation(np.array([0, 0, 0, np.nan]), None, LIM)


def test_qp_without_daqp_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "daqp", None)  # makes `import daqp` raise ImportError
    with pytest.raises(
        MissingExtraError, match=r"install the 'qp' extra: pip install 'velscale\[qp\]'"
    ):
        scale_method_two_qp(Z4, Z4, LIM, 0.1)
    with pytest.raises(ImportError):
        scale_method_two_qp(Z4, Z4, LIM, 0.1)


def test_subnormal_limits_are_rejected() -> None:
    with pytest.raises(
        ValidationError, match=r"a_max\[1\] = 1e-310 must be >= 2.2250738585072014e-308"
    ):
        ScalingLimits(1.0, [1.0, 1e-310, 1.0, 1.0])


def test_dt_whose_rate_bound_underflows_is_rejected_with_the_rule() -> None:
    with pytest.raises(
        ValidationError,
        match=r"dt = 1e-310 must be >= 2.2250738585072014e-308 \(s; a normal float\)",
    ):
        scale_method_two(np.ones(4), Z4, LIM, 1e-310)
    lim = ScalingLimits(1.0, [1.0, 1e-300, 1.0, 1.0])
    message = (
        r"dt\[1\] = 1e-10 s: a_max\[1\]\*dt = 1e-310 must be >= 2.2250738585072014e-308 "
        r"\(rad/s; a normal float, the rate bound of eq. 13\)"
    )
    for law in LAWS:
        with pytest.raises(ValidationError, match=message):
            law(np.ones((2, 4)), Z4, lim, [0.1, 1e-10])
    with pytest.raises(ValidationError, match=message):
        lim.rate_bound([0.1, 1e-10])


@pytest.mark.parametrize("law", LAWS)
def test_dt_never_enlarges_the_batch(law) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(
        ValidationError,
        match=r"cannot broadcast nubar_c \(3,\), nubar_s_prev \(\) and dt \(3, 1\) to one batch "
        r"shape: dt must be a scalar or broadcast to the batch shape \(3,\)",
    ):
        law(np.zeros((3, 4)), Z4, LIM, np.full((3, 1), 0.1))
    with pytest.raises(ValidationError, match=r"and dt \(2,\) to one batch shape"):
        law(Z4, Z4, LIM, [0.1, 0.2])  # one row, two intervals


def test_qp_validates_like_the_closed_form() -> None:
    pytest.importorskip("daqp")
    cases = [
        (Z4, Z4, 1e-320),
        (np.zeros((2, 4)), Z4, [0.1, 5e-324]),
        (np.zeros((2, 4)), [[0, 0, 0, 0], [0, 0.7, 0, 0]], 0.1),
        ([0, 1, 0, np.nan, 0, 0], Z4, 0.1),
        (Z4, Z4, np.full((1, 1), 0.1)),
    ]
    for c, prev, dt in cases:
        with pytest.raises(ValidationError) as closed:
            scale_method_two(c, prev, LIM, dt)
        with pytest.raises(ValidationError) as qp:
            scale_method_two_qp(c, prev, LIM, dt)
        assert str(qp.value) == str(closed.value)
    # the record's dt: a float for a scalar dt, the batch shape otherwise, in both laws
    c = np.ones((3, 4))
    assert type(scale_method_two_qp(c, Z4, LIM, 0.1).dt) is float
    assert type(scale_method_two(c, Z4, LIM, 0.1).dt) is float
    assert scale_method_two_qp(c, Z4, LIM, np.full(3, 0.1)).dt.shape == (3,)


@pytest.mark.parametrize(
    ("nu_max", "message"),
    [
        (True, r"nu_max = True must be a real number, not a bool"),
        ([1.0, True, 1.0, 1.0], r"nu_max\[1\] = True must be a real number, not a bool \(rad/s\)"),
        (np.ones(4, dtype=bool), r"nu_max\[0\] = True must be a real number, not a bool"),
        (1 + 0j, r"nu_max = \(1\+0j\) must be a real number, not complex"),
        (np.array([1, 1j, 1, 1]), r"nu_max\[1\] = 1j must be a real number, not complex"),
    ],
)
def test_limits_reject_bools_and_complex_numbers(nu_max, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValidationError, match=message):
        ScalingLimits(nu_max, 1.0)


@pytest.mark.parametrize("law", [*LAWS, scale_saturation])
def test_complex_commands_are_rejected_not_made_real(law) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(
        ValidationError, match=r"nubar_c\[2\] = 2j must be a real number, not complex"
    ):
        law(np.array([1.0, 0, 2j, 0]), Z4, LIM, 0.1)
    if law is not scale_saturation:
        with pytest.raises(ValidationError, match=r"dt = \(0.1\+0j\) must be a real number"):
            law(Z4, Z4, LIM, np.complex128(0.1))


# ------------------------------------------------------------------------------------------------
# issue 12: inputs that used to pass silently
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("nu_max", ["0.5", ["0.5", "1", "1", "1"], np.array(["0.5"] * 4)])
def test_limits_given_as_strings_are_rejected(nu_max) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValidationError, match=r"nu_max = .* is not numeric \(m/s, rad/s\): a str"):
        ScalingLimits(nu_max, "1")
    with pytest.raises(ValidationError, match=r"a_max = '1' is not numeric"):
        ScalingLimits(0.5, "1")


@pytest.mark.parametrize("prev", [[0, np.nan, 0, 0], np.array([[0, 0, 0, 0], [0, 0, 0, np.inf]])])
def test_saturation_rejects_a_nan_previous_output(prev) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValidationError, match=r"nubar_s_prev\[.*\] = (nan|inf) must be finite"):
        scale_saturation(np.zeros((2, 4)), prev, LIM, 0.1)
    with pytest.raises(ValidationError, match=r"nubar_s_prev\[.*\] = (nan|inf) must be finite"):
        scale_saturation(np.zeros((2, 4)), prev, LIM)  # also without a dt


@pytest.mark.parametrize("dt", [-1.0, np.array([0.1, -1.0]), 0.0, np.nan])
def test_saturation_rejects_dt_minus_one_and_never_echoes_it(dt) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(
        ValidationError, match=r"dt(\[1\])? = (-1.0|0.0|nan) must be finite and > 0 \(s\)"
    ):
        scale_saturation(np.zeros((2, 4)), Z4, LIM, dt)
    with pytest.raises(ValidationError, match=r"must be finite and > 0 \(s\)"):
        scale_saturation(np.zeros((2, 4)), None, LIM, dt)  # without a previous output


def test_saturation_records_a_valid_dt_and_none_stays_none() -> None:
    assert scale_saturation(np.ones(4), None, LIM).dt is None
    assert scale_saturation(np.ones(4), Z4, LIM, 0.25).dt == 0.25
    assert scale_saturation(np.ones((2, 4)), None, LIM, 0.25).dt == 0.25
