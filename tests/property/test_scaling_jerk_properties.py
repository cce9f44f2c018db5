"""Hypothesis properties of the jerk-limited law "I-jerk" over sequences with a varying interval.

Tolerance about 1e-9 relative (style guide); the stored output is exact only to an ulp of |ν|, which
the checks on output increments allow for. The guarantees tested are (a)-(d) of the docstring of
`velscale.scaling.jerk`.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from velscale.scaling import ScalingLimits, VelocityScaler
from velscale.scaling.jerk import JerkLimits, scale_jerk

REL = 1e-9
PROFILE = settings(max_examples=200, deadline=None, derandomize=True)

positive = st.floats(min_value=0.05, max_value=20.0)
limits_st = st.builds(
    JerkLimits,
    st.lists(positive, min_size=4, max_size=4),
    st.lists(positive, min_size=4, max_size=4),
    st.lists(st.floats(min_value=0.05, max_value=200.0), min_size=4, max_size=4),
)
dt_st = st.floats(min_value=1e-4, max_value=0.3)
unit = st.floats(min_value=-1.0, max_value=1.0)


def _memory(lim, u_nu, u_rate):  # type: ignore[no-untyped-def]
    """A memory (ν, a) the law accepts: ν inside D_ν, a inside the rate box and stoppable."""
    nu = np.asarray(u_nu) * lim.nu_max
    room = lim.nu_max - np.sign(u_rate) * nu
    cap = np.minimum(lim.a_max, np.sqrt(2.0 * lim.j_max * room))
    return nu, 0.999 * np.asarray(u_rate) * cap


@st.composite
def sequences(draw, constant_from=None):  # type: ignore[no-untyped-def]
    """(limits, memory (ν0, a0), times (n,), commands (n, 4))."""
    lim = draw(limits_st)
    n = draw(st.integers(min_value=1, max_value=60))
    dts = np.array(draw(st.lists(dt_st, min_size=n, max_size=n)))
    cmds = (
        np.array(
            draw(
                st.lists(
                    st.lists(st.floats(min_value=-3.0, max_value=3.0), min_size=4, max_size=4),
                    min_size=n,
                    max_size=n,
                )
            )
        )
        * lim.nu_max
    )
    # piecewise-constant stretches as well as jumps at every sample
    hold = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    for k in range(1, n):
        if hold[k]:
            cmds[k] = cmds[k - 1]
    nu0, a0 = _memory(
        lim,
        draw(st.lists(unit, min_size=4, max_size=4)),
        draw(st.lists(unit, min_size=4, max_size=4)),
    )
    return lim, nu0, a0, np.cumsum(dts), cmds


def _run(lim, nu0, a0, t, c):  # type: ignore[no-untyped-def]
    """The block `VelocityScaler(method="I-jerk")` from the memory (nu0, a0) over (t, c): its
    `run` record, and ν̄_s, a_s with the memory's rows first (a_s read after each `step` of a twin
    block; `run` and `step` are the same kernel, `tests/unit/test_scaling_jerk_registered.py`)."""
    lim_s = (
        lim
        if isinstance(lim, ScalingLimits)
        else ScalingLimits(lim.nu_max, lim.a_max, j_max=lim.j_max)
    )
    r = VelocityScaler(lim_s, "I-jerk", nubar_s0=nu0, rate0=a0).run(t, c)
    twin = VelocityScaler(lim_s, "I-jerk", nubar_s0=nu0, rate0=a0)
    a = [a0]
    for tk, ck in zip(t, c, strict=True):
        twin.step(float(tk), np.ascontiguousarray(ck))
        a.append(twin.rate_s)
    return r, np.vstack([nu0, r.nu_s]), np.array(a)


def approaches_once_turned(lim, star, nu, a):  # type: ignore[no-untyped-def]
    """Each axis of (ν̄_s, a_s) toward the constant target `star`: once its rate points to the target
    (or is 0) and can still stop there, it approaches monotonically and never passes it."""
    tol = 1e-12 * lim.nu_max
    for i in range(4):
        e = star[i] - nu[:, i]
        rate = a[:, i]
        ok = (np.sign(e) * rate >= 0) & (rate**2 <= 2 * lim.j_max[i] * np.abs(e) * (1 - 1e-6))
        ok |= (e == 0) & (rate == 0)
        if not ok.any():
            continue
        k = int(np.argmax(ok))
        s = np.sign(e[k])
        assert np.all(s * e[k:] >= -tol[i]), "passed the target"
        assert np.all(np.diff(np.abs(e[k:])) <= tol[i]), "moved away from the target"


@PROFILE
@given(sequences())
def test_amplitude_rate_and_jerk_limits_hold_at_every_sample(case) -> None:  # type: ignore[no-untyped-def]
    lim, nu0, a0, t, c = case
    r, nu, a = _run(lim, nu0, a0, t, c)
    dt = r.dt[:, None]
    eps = 4 * np.finfo(float).eps * lim.nu_max
    assert np.all(np.abs(nu) <= lim.nu_max)  # eq. (9), exactly (final clamp)
    assert np.all(np.abs(a) <= lim.a_max * (1 + REL))  # eq. (10)
    jd = lim.j_max * dt
    assert np.all(np.abs(np.diff(a, axis=0)) <= jd * (1 + REL) + REL * np.abs(a[1:]))
    # the memory is the actual rate of the output: Δν = a τ to round-off
    assert np.all(np.abs(np.diff(nu, axis=0) - a[1:] * dt) <= eps)
    assert np.all(np.abs(np.diff(nu, axis=0)) <= lim.a_max * dt * (1 + REL) + eps)
    assert np.all((r.s_v > 0) & (r.s_v <= 1))


@PROFILE
@given(sequences(), st.integers(min_value=20, max_value=120))
def test_constant_target_no_overshoot_once_turned(case, n_const) -> None:  # type: ignore[no-untyped-def]
    """After any prefix, a constant target: each axis, once its rate points to the target (or is 0)
    and can still stop there, approaches monotonically and never passes it."""
    lim, nu0, a0, t, c = case
    target = c[-1]
    dts = np.diff(np.concatenate(([0.0], t)))
    t2 = np.concatenate((t, t[-1] + np.cumsum(np.resize(dts, n_const))))
    c2 = np.vstack([c, np.tile(target, (n_const, 1))])
    _, nu, a = _run(lim, nu0, a0, t2, c2)
    star = target / max(1.0, float(np.max(np.abs(target) / lim.nu_max)))  # eq. (14)-(15)
    approaches_once_turned(lim, star, nu[len(t) :], a[len(t) :])  # from the first constant sample


@PROFILE
@given(limits_st, st.lists(unit, min_size=4, max_size=4), st.lists(unit, min_size=4, max_size=4),
       st.lists(dt_st, min_size=5, max_size=150))  # fmt: skip
def test_stopping_at_zero_never_backs_up(lim, u_nu, u_rate, dts) -> None:  # type: ignore[no-untyped-def]
    """Target 0 from a moving memory that can still stop (ros_controllers #359): no sign change."""
    nu0 = np.asarray(u_nu) * lim.nu_max
    cap = np.minimum(lim.a_max, np.sqrt(2.0 * lim.j_max * np.abs(nu0)))
    a0 = -np.sign(nu0) * 0.999 * np.abs(np.asarray(u_rate)) * cap  # toward 0
    t = np.cumsum(dts)
    _, nu, _ = _run(lim, nu0, a0, t, np.zeros((len(t), 4)))
    assert np.all(nu * np.sign(nu0) >= 0.0)
    assert np.all(np.diff(np.abs(nu), axis=0) <= 0.0)


@PROFILE
@given(limits_st, st.lists(unit, min_size=4, max_size=4),
       st.lists(st.floats(min_value=-3.0, max_value=3.0), min_size=4, max_size=4),
       st.lists(dt_st, min_size=5, max_size=150))  # fmt: skip
def test_from_rest_the_output_stays_on_the_segment(lim, u_nu, u_c, dts) -> None:  # type: ignore[no-untyped-def]
    """From rest toward a constant command: ν̄_s = ν̄_0 + σ_k Δ*, σ_k nondecreasing in [0, 1]."""
    nu0 = np.asarray(u_nu) * lim.nu_max
    c = np.asarray(u_c) * lim.nu_max
    t = np.cumsum(dts)
    _r, nu, _ = _run(lim, nu0, np.zeros(4), t, np.tile(c, (len(t), 1)))
    star = c / max(1.0, float(np.max(np.abs(c) / lim.nu_max)))
    d = (star - nu0) / lim.nu_max  # unit-free
    x = (nu[1:] - nu0) / lim.nu_max
    if np.max(np.abs(d)) < 1e-9:
        assert np.allclose(x, 0.0, atol=1e-12)
        return
    sigma = x @ d / (d @ d)
    resid = x - sigma[:, None] * d
    assert np.max(np.abs(resid)) <= REL
    assert np.all(np.diff(sigma) >= -REL)
    assert np.all((sigma >= -REL) & (sigma <= 1 + REL))


@PROFILE
@given(limits_st, st.lists(unit, min_size=4, max_size=4),
       st.lists(st.floats(min_value=-0.05, max_value=0.05), min_size=40, max_size=160),
       st.lists(dt_st, min_size=40, max_size=160))  # fmt: skip
def test_noisy_command_stays_in_the_noise_band(lim, u_c, noise, dts) -> None:  # type: ignore[no-untyped-def]
    """A noisy constant command (control_toolbox #240): from the command's own level, the output
    never leaves the band of the command samples (no limit cycle, no amplification)."""
    n = min(len(noise), len(dts))
    base = 0.8 * np.asarray(u_c) * lim.nu_max
    c = base + np.outer(noise[:n], lim.nu_max)
    t = np.cumsum(dts[:n])
    _, nu, _ = _run(lim, base, np.zeros(4), t, c)
    lo = np.minimum(base, c.min(axis=0)) - 1e-12 * lim.nu_max
    hi = np.maximum(base, c.max(axis=0)) + 1e-12 * lim.nu_max
    assert np.all((nu >= lo) & (nu <= hi))


@PROFILE
@given(sequences())
def test_batch_equals_rows_and_block_equals_law(case) -> None:  # type: ignore[no-untyped-def]
    lim, nu0, a0, t, c = case
    r, nu, a = _run(lim, nu0, a0, t, c)
    dts = r.dt
    batch = scale_jerk(c, nu[:-1], a[:-1], lim, dts)  # the law on the block's own memory
    assert np.array_equal(batch.nu_s, r.nu_s)
    assert np.array_equal(batch.a_s, a[1:])
    assert np.array_equal(batch.s_a, r.s_a)
    for k in (0, len(t) - 1):
        row = scale_jerk(c[k], nu[k], a[k], lim, float(dts[k]))
        assert np.array_equal(row.nu_s, r.nu_s[k])
        assert np.array_equal(row.a_s, a[k + 1])
        assert row.amp_mask == r.amp_mask[k]
        assert row.rate_mask == r.rate_mask[k]
