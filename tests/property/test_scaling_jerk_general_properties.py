"""Hypothesis properties of "I-jerk" with issue 8's limits: an asymmetric box [nu_min, nu_max] (a side
may be closed at 0), a deceleration limit a_decel and a deadband, over sequences with a varying
interval. The guarantees are those of the symmetric box (docstring of `velscale.scaling.jerk`) with the
walls nu_min,i and ν_im and the rate bound a_i = min(a_im, a_decel,i)
(`velscale.scaling._jerk_support.block_limits`). Tolerance about 1e-9 relative (style guide).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_scaling_jerk_properties import _run, approaches_once_turned

from velscale.scaling import ScalingLimits, scale_jerk

REL = 1e-9
PROFILE = settings(max_examples=200, deadline=None, derandomize=True)

positive = st.floats(min_value=0.05, max_value=20.0)
four = st.lists(st.floats(min_value=0.0, max_value=1.0), min_size=4, max_size=4)


@st.composite
def general_limits(draw):  # type: ignore[no-untyped-def]
    """ScalingLimits with j_max and random nu_min (some sides closed at 0), a_decel, deadband."""
    hi = np.array(draw(st.lists(positive, min_size=4, max_size=4)))
    frac = np.array(draw(st.lists(st.sampled_from([0.0, 0.3, 1.0, 1.7]), min_size=4, max_size=4)))
    lo = -frac * hi
    a = np.array(draw(st.lists(positive, min_size=4, max_size=4)))
    d = np.array(draw(st.lists(positive, min_size=4, max_size=4)))
    j = np.array(draw(st.lists(st.floats(min_value=0.05, max_value=200.0), min_size=4, max_size=4)))
    side = np.where(lo < 0.0, np.minimum(hi, -lo), hi)
    db = 0.4 * np.array(draw(four)) * side * draw(st.sampled_from([0.0, 1.0]))
    return ScalingLimits(hi, a, nu_min=lo, a_decel=d, deadband=db, j_max=j)


def _rate_bound(lim):  # type: ignore[no-untyped-def]
    return np.minimum(lim.a_max, lim.a_decel)


def _memory(lim, u_nu, u_rate):  # type: ignore[no-untyped-def]
    """A memory (ν, a) the law accepts: ν in the box, a in the rate box and stoppable at its wall."""
    u = np.asarray(u_nu)
    nu = np.where(u >= 0.0, u * lim.nu_max, -u * lim.nu_min)
    r = np.asarray(u_rate)
    room = np.where(r < 0.0, nu - lim.nu_min, lim.nu_max - nu)
    cap = np.minimum(_rate_bound(lim), np.sqrt(2.0 * lim.j_max * room))
    return nu, 0.999 * r * cap


def _target(lim, c):  # type: ignore[no-untyped-def]
    """ν̄*_c: the deadband, then the prescale of eq. (14)-(15) on the asymmetric box (one factor)."""
    x = np.where(np.abs(c) <= lim.deadband, 0.0, c)
    wall = np.where(x >= 0.0, lim.nu_max, -lim.nu_min)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(x == 0.0, 0.0, np.abs(x) / wall)
    return x / max(1.0, float(np.max(ratio)))


@st.composite
def sequences(draw):  # type: ignore[no-untyped-def]
    """(limits, memory (ν0, a0), times (n,), commands (n, 4))."""
    lim = draw(general_limits())
    n = draw(st.integers(min_value=1, max_value=60))
    dts = np.array(draw(st.lists(st.floats(min_value=1e-4, max_value=0.3), min_size=n, max_size=n)))
    unit4 = st.lists(st.floats(min_value=-1.0, max_value=1.0), min_size=4, max_size=4)
    cmds = np.array(draw(st.lists(
        st.lists(st.floats(min_value=-3.0, max_value=3.0), min_size=4, max_size=4),
        min_size=n, max_size=n,
    ))) * lim.nu_max  # fmt: skip
    hold = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    for k in range(1, n):
        if hold[k]:
            cmds[k] = cmds[k - 1]
    nu0, a0 = _memory(lim, draw(unit4), draw(unit4))
    return lim, nu0, a0, np.cumsum(dts), cmds


@PROFILE
@given(sequences())
def test_box_rate_and_jerk_limits_hold_at_every_sample(case) -> None:  # type: ignore[no-untyped-def]
    lim, nu0, a0, t, c = case
    r, nu, a = _run(lim, nu0, a0, t, c)
    dt = r.dt[:, None]
    eps = 4 * np.finfo(float).eps * lim.nu_max
    assert np.all((nu >= lim.nu_min) & (nu <= lim.nu_max))  # eq. (9), the asymmetric box
    bound = _rate_bound(lim)
    assert np.all(np.abs(a) <= bound * (1 + REL))
    assert np.all(np.abs(np.diff(a, axis=0)) <= lim.j_max * dt * (1 + REL) + REL * np.abs(a[1:]))
    step = np.diff(nu, axis=0)
    assert np.all(np.abs(step - a[1:] * dt) <= eps)  # the memory is the output's actual rate
    # eq. (10) with a_decel: growing |ν| at most a_max, shrinking at most a_decel
    assert np.all(np.abs(step) <= lim.a_max * dt * (1 + REL) + eps)
    assert np.all(np.abs(step) <= lim.a_decel * dt * (1 + REL) + eps)
    # the pure law on the block's own memory: the same numbers
    batch = scale_jerk(c, nu[:-1], a[:-1], lim, r.dt)
    assert np.array_equal(batch.nu_s, r.nu_s)
    assert np.array_equal(batch.a_s, a[1:])


@PROFILE
@given(sequences(), st.integers(min_value=20, max_value=120), st.booleans())
def test_constant_target_no_overshoot_once_turned(case, n_const, to_zero) -> None:  # type: ignore[no-untyped-def]
    """After any prefix, a constant target (also 0: no backing up, ros_controllers #359): each axis,
    once its rate points to the target (or is 0) and can still stop there, approaches it
    monotonically and never passes it."""
    lim, nu0, a0, t, c = case
    target = np.zeros(4) if to_zero else c[-1]
    dts = np.diff(np.concatenate(([0.0], t)))
    t2 = np.concatenate((t, t[-1] + np.cumsum(np.resize(dts, n_const))))
    c2 = np.vstack([c, np.tile(target, (n_const, 1))])
    _, nu, a = _run(lim, nu0, a0, t2, c2)
    approaches_once_turned(lim, _target(lim, target), nu[len(t) :], a[len(t) :])


@PROFILE
@given(general_limits(), st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4),
       st.lists(st.floats(-3.0, 3.0), min_size=4, max_size=4),
       st.lists(st.floats(1e-4, 0.2), min_size=30, max_size=120))  # fmt: skip
def test_from_rest_the_output_stays_on_the_segment(lim, u0, u_c, dts) -> None:  # type: ignore[no-untyped-def]
    """From rest (a_s = 0, any ν̄_s in the box) toward a constant command: ν̄_s stays on the segment
    from the start to ν̄*_c (method I's direction, eq. 19) and the progress along it is monotone."""
    nu0, _ = _memory(lim, u0, np.zeros(4))
    c = np.asarray(u_c) * lim.nu_max
    t = np.cumsum(dts)
    _, nu, _ = _run(lim, nu0, np.zeros(4), t, np.tile(c, (len(t), 1)))
    d = _target(lim, c) - nu0
    scale = lim.nu_max
    dn = d / scale
    if not np.any(dn):
        assert np.all(nu == nu0)
        return
    x = (nu - nu0) / scale
    sigma = x @ dn / (dn @ dn)
    assert np.all(np.abs(x - np.outer(sigma, dn)) <= 1e-9 * (1 + np.abs(dn).max()))
    assert np.all(np.diff(sigma) >= -1e-9)
    assert np.all(sigma <= 1 + 1e-9)
