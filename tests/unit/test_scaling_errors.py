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


def test_tiny_dt_that_underflows_the_rate_bound_is_rejected() -> None:
    with pytest.raises(ValidationError, match=r"dt = 5e-324 must be finite and > 0"):
        scale_method_one(np.ones(4), Z4, ScalingLimits(1.0, 0.1), 5e-324)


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


def test_dt_whose_rate_bound_underflows_is_rejected_with_a_hint() -> None:
    with pytest.raises(
        ValidationError, match=r"dt = 1e-310 must be finite and > 0 \(s\); a_max \* dt underflows"
    ):
        scale_method_two(np.ones(4), Z4, LIM, 1e-310)
