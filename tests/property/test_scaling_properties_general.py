"""Hypothesis properties of the laws with an asymmetric box, a deceleration limit and a deadband
(issue 8), over random sequences with varying dt, through the stateful block."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from velscale.scaling import ScalingLimits, VelocityScaler, scale_method_one, scale_method_two

TOL = 1e-9


def admissible(p: np.ndarray, n: np.ndarray, a: np.ndarray, d: np.ndarray, tau: float) -> bool:
    """The issue's per-axis rule for a step from p to n within tau (accelerate a, decelerate d)."""
    for pi, ni, ai, di in zip(p, n, a, d, strict=True):
        if pi * ni >= 0 and abs(ni) >= abs(pi):
            ok = abs(ni - pi) <= ai * tau * (1 + TOL) + 1e-15
        elif pi * ni >= 0:
            ok = abs(pi - ni) <= di * tau * (1 + TOL) + 1e-15
        else:
            ok = abs(pi) / di + abs(ni) / ai <= tau * (1 + TOL) + 1e-15
        if not ok:
            return False
    return True


@settings(max_examples=80, deadline=None, derandomize=True)
@given(
    method=st.sampled_from(["I", "II", "saturation"]),
    seed=st.integers(0, 2**32 - 1),
    deadband=st.booleans(),
)
def test_limits_hold_at_every_sample(method: str, seed: int, deadband: bool) -> None:
    rng = np.random.default_rng(seed)
    hi = rng.uniform(0.2, 3.0, 4)
    lo = -rng.uniform(0.2, 3.0, 4)
    a, d = rng.uniform(0.2, 5.0, 4), rng.uniform(0.2, 5.0, 4)
    db = rng.uniform(0.0, 0.5, 4) * np.minimum(hi, -lo) if deadband else None
    lim = ScalingLimits(hi, a, nu_min=lo, a_decel=d, deadband=db)
    block = VelocityScaler(lim, method)
    t, prev = 0.0, np.zeros(4)
    for _ in range(60):
        tau = float(rng.uniform(0.002, 0.2))
        t += tau
        c = rng.normal(scale=2.0, size=4) * hi
        s = block.step(t, c)
        nu = s.nu_s
        assert np.all(nu <= hi * (1 + TOL))
        assert np.all(nu >= lo * (1 + TOL))
        if method == "saturation":
            prev = nu
            continue
        assert admissible(prev, nu, a, d, s.dt)  # (12) with a_decel and the zero crossing
        cd = np.where(np.abs(c) <= (db if db is not None else 0.0), 0.0, c)
        star = np.clip(s.s_v * cd, lo, hi)
        if method == "I":  # on the segment from prev to the prescaled command (direction kept)
            np.testing.assert_allclose(nu - prev, s.s_a * (star - prev), rtol=1e-9, atol=1e-12)
        else:  # never farther from the prescaled command than method I, per axis
            m1 = scale_method_one(c, prev, lim, s.dt).nu_s
            assert np.all(np.abs(nu - star) <= np.abs(m1 - star) + 1e-12)
        if admissible(prev, star, a, d, s.dt):  # a feasible command passes unchanged
            np.testing.assert_allclose(nu, star, rtol=1e-12, atol=1e-15)
        prev = nu


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1))
def test_batch_equals_rows_and_class_equals_law(seed: int) -> None:
    rng = np.random.default_rng(seed)
    lim = ScalingLimits(
        rng.uniform(0.2, 3.0, 4), rng.uniform(0.2, 5.0, 4), nu_min=-rng.uniform(0.2, 3.0, 4),
        a_decel=rng.uniform(0.2, 5.0, 4), deadband=0.01,
    )  # fmt: skip
    c = rng.normal(scale=2.0, size=(30, 4))
    t = np.cumsum(rng.uniform(0.002, 0.2, 30))
    for method, law in (("I", scale_method_one), ("II", scale_method_two)):
        run = VelocityScaler(lim, method).run(t, c)
        prevs = np.vstack([np.zeros(4), run.nu_s[:-1]])
        batch = law(c, prevs, lim, np.diff(t, prepend=0.0))
        np.testing.assert_array_equal(batch.nu_s, run.nu_s)
        np.testing.assert_array_equal(batch.rate_mask, run.rate_mask)
