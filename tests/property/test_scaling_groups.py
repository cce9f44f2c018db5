"""Properties of the laws on n named axes with norm groups (issue 8 items 1 and 4).

Random limits (n in {1, 3, 4, 6}, asymmetric box, deceleration limit, deadband, 0-2 disjoint norm
groups) and random sequences with varying dt: the limits hold to 1e-9 at every sample (the amplitude
limits from the moment a ramp after `set_limits` reaches them, the distance never growing before),
method I's step stays on the segment to the prescaled command, method II is the exact projection
(checked against Clarabel, an independent conic solver, to 1e-8) and never farther than method I,
feasible commands pass unchanged, a batch equals its rows and the block equals the pure law.

The reference quantities (prescale, rate intervals, the admissible set) are recomputed here in plain
Python from the issue's rules, not with the kernels under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from velscale.scaling import (
    NormGroup,
    ScalingLimits,
    VelocityScaler,
    scale_method_one,
    scale_method_two,
    scale_saturation,
)

clarabel = pytest.importorskip("clarabel")
sparse = pytest.importorskip("scipy.sparse")

TOL = 1e-9
FAST = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
SEEDS = st.integers(0, 2**32 - 1)


# ------------------------------------------------------------------ random limits and references
def random_limits(
    rng: np.random.Generator,
    n: int | None = None,
    *,
    deadband: bool = True,
    scale: float = 1.0,
    like: ScalingLimits | None = None,
) -> ScalingLimits:
    n = int(rng.choice([1, 3, 4, 6])) if n is None else n
    nu = rng.uniform(0.2, 3.0, n) * scale
    lo = -rng.uniform(0.0, 3.0, n) * scale
    lo[rng.random(n) < 0.15] = 0.0
    sym = rng.random(n) < 0.3
    lo[sym] = -nu[sym]
    a = rng.uniform(0.2, 5.0, n)
    d = a if rng.random() < 0.3 else rng.uniform(0.2, 5.0, n)
    db = np.zeros(n)
    if deadband and rng.random() < 0.5:
        wall = np.where(lo == 0.0, nu, np.minimum(nu, -lo))
        db = rng.uniform(0.0, 0.3, n) * wall
    groups = []
    perm = list(rng.permutation(n))
    while len(perm) >= 2 and len(groups) < 2 and rng.random() < 0.85:
        k = int(rng.integers(2, len(perm) + 1))
        members, perm = perm[:k], perm[k:]
        groups.append(
            NormGroup(
                tuple(int(i) for i in members), rng.uniform(0.1, 3.0) * scale, rng.uniform(0.1, 5.0)
            )
        )
    axes = None if (n == 4 and rng.random() < 0.3) else tuple(f"x{i}" for i in range(n))
    if like is not None:
        axes = like.axes if like.custom else None
    return ScalingLimits(nu, a, nu_min=lo, a_decel=d, deadband=db, groups=groups, axes=axes)


def rate_iv(p: float, a: float, d: float, dt: float) -> tuple[float, float]:
    """The issue's zero-crossing rule as an interval of reachable values from p within dt."""
    q = abs(p)
    far = q + a * dt
    near = q - d * dt if q >= d * dt else -a * (dt - q / d)
    return (near, far) if p >= 0.0 else (-far, -near)


def step_ok(p: float, x: float, a: float, d: float, dt: float) -> bool:
    """The admissibility rule of issue 8 item 3, to `TOL`."""
    if p * x >= 0.0:
        lim = a if abs(x) >= abs(p) else d
        return abs(x - p) <= lim * dt + TOL
    return abs(p) / d + abs(x) / a <= dt + TOL / min(a, d)


def prescaled(lim: ScalingLimits, c: np.ndarray) -> tuple[np.ndarray, float]:
    """(s_v ν̄_c after the deadband, s_v): the largest factor in (0, 1] into the box and the balls."""
    x = np.where(np.abs(c) <= lim.deadband, 0.0, c)
    s = 1.0
    for i in range(lim.n):
        if x[i] > lim.nu_max[i]:
            s = min(s, lim.nu_max[i] / x[i])
        elif x[i] < lim.nu_min[i]:
            s = min(s, lim.nu_min[i] / x[i])
    for g in lim.groups:
        norm = float(np.linalg.norm(x[list(g.index)]))
        if norm > g.nu_max:
            s = min(s, g.nu_max / norm)
    return s * x, s


def admissible_bounds(lim: ScalingLimits, p: np.ndarray, dt: float):
    """Per axis [L, U] = widened box ∩ rate interval; per group (index, R1, R2)."""
    lo = np.empty(lim.n)
    hi = np.empty(lim.n)
    for i in range(lim.n):
        rl, rh = rate_iv(p[i], lim.a_max[i], lim.a_decel[i], dt)
        lo[i] = max(rl, min(lim.nu_min[i], p[i]))
        hi[i] = min(rh, max(lim.nu_max[i], p[i]))
    balls = [
        (list(g.index), max(g.nu_max, float(np.linalg.norm(p[list(g.index)]))), g.a_max * dt)
        for g in lim.groups
    ]
    return lo, hi, balls


def clarabel_projection(c, p, lo, hi, balls) -> np.ndarray:
    """argmin ½‖x − c‖² over [lo, hi] ∩ balls, by Clarabel (interior point, tight tolerances)."""
    n = len(c)
    P = sparse.identity(n, format="csc")
    rows, b, cones = [], [], []
    eye = np.eye(n)
    rows += [eye, -eye]
    b += [hi, -lo]
    cones.append(clarabel.NonnegativeConeT(2 * n))
    for idx, r1, r2 in balls:
        for centre, radius in ((np.zeros(n), r1), (p, r2)):
            block = np.zeros((len(idx) + 1, n))
            for k, j in enumerate(idx):
                block[k + 1, j] = -1.0
            rows.append(block)
            b.append(np.r_[radius, -centre[idx]])
            cones.append(clarabel.SecondOrderConeT(len(idx) + 1))
    A = sparse.csc_matrix(np.vstack(rows))
    settings_ = clarabel.DefaultSettings()
    settings_.verbose = False
    settings_.tol_gap_abs = settings_.tol_gap_rel = 1e-12
    settings_.tol_feas = 1e-12
    settings_.tol_ktratio = 1e-10
    solver = clarabel.DefaultSolver(P, -np.asarray(c), A, np.concatenate(b), cones, settings_)
    sol = solver.solve()
    assert str(sol.status) in ("Solved", "AlmostSolved"), sol.status
    return np.asarray(sol.x)


def polished(c, p, lo, hi, balls, x0) -> np.ndarray:
    """Clarabel's solution made exact: an interior-point method stops at a duality gap of ~1e-12,
    i.e. ~1e-6 in x, so its active set (clipped coordinates, balls on their sphere) is read off at a
    tolerance and the KKT equations on it, x_F = (c_F + μ2 p_F)/(1 + μ1 + μ2), ‖x‖ = R1 and/or
    ‖x − p‖ = R2, are solved by Newton's method (scipy.optimize.root) from the least-squares
    multipliers at Clarabel's x. The result is accepted only when it satisfies every KKT condition
    (feasible, μ ≥ 0, clipped coordinates pushed against their bound): a certificate of optimality.
    Ungrouped axes: the clip (a separable box)."""
    x = np.clip(c, lo, hi)
    for idx_, r1, r2 in balls:
        idx = np.array(idx_)
        for tol in (1e-7, 1e-5, 1e-3, 3e-2):
            y = _kkt_point(c[idx], p[idx], lo[idx], hi[idx], x0[idx], r1, r2, tol)
            if y is not None:
                x[idx] = y
                break
        else:
            raise AssertionError("no KKT point near Clarabel's solution")
    return x


def _kkt_point(cg, pg, lg, ug, xg, r1, r2, tol):
    """The KKT point on the active set read off `xg` at `tol`, or None if it is not one."""
    from scipy.optimize import root

    a1 = abs(np.linalg.norm(xg) - r1) < tol
    a2 = abs(np.linalg.norm(xg - pg) - r2) < tol
    at_lo, at_hi = xg <= lg + tol, xg >= ug - tol
    at_hi &= ~at_lo
    free = ~(at_lo | at_hi)

    def raw(mu):
        m1 = mu[0] if a1 else 0.0
        m2 = mu[-1] if a2 else 0.0
        return (cg + m2 * pg) / (1.0 + m1 + m2)

    def point(mu):
        return np.where(at_lo, lg, np.where(at_hi, ug, raw(mu)))

    def eqs(mu):
        y = point(mu)
        out = ([y @ y - r1 * r1] if a1 else []) + ([(y - pg) @ (y - pg) - r2 * r2] if a2 else [])
        return np.array(out)

    mu = np.zeros(1)
    cols = ([xg] if a1 else []) + ([xg - pg] if a2 else [])
    if cols:
        M = np.stack(cols, axis=1)[free]
        mu0 = (
            np.linalg.lstsq(M, (cg - xg)[free], rcond=None)[0] if free.any() else np.ones(len(cols))
        )
        mu = root(eqs, np.maximum(mu0, 0.0), method="hybr", tol=1e-15).x
        if not np.all(np.abs(eqs(mu)) <= 1e-13) or np.any(mu < -1e-12):
            return None
    y, v = point(mu), raw(mu)
    ok = np.all(y >= lg - 1e-12) and np.all(y <= ug + 1e-12)
    ok &= np.all(v[at_lo] <= lg[at_lo] + 1e-12) and np.all(v[at_hi] >= ug[at_hi] - 1e-12)
    ok &= np.linalg.norm(y) <= r1 + 1e-12 and np.linalg.norm(y - pg) <= r2 + 1e-12
    return y if ok else None


def feasible_point(rng, lim: ScalingLimits, *, interior: float = 1.0) -> np.ndarray:
    """A random point of the box and of every ball (scaled by `interior` toward 0)."""
    x = rng.uniform(lim.nu_min, lim.nu_max)
    for g in lim.groups:
        idx = list(g.index)
        norm = float(np.linalg.norm(x[idx]))
        if norm > g.nu_max:
            x[idx] *= g.nu_max / norm * rng.uniform(0.5, 1.0)
    return x * interior


def check_sample(lim, p, x, dt, excess_prev, method) -> np.ndarray:
    """The limits at one sample; returns the amplitude excess per axis and per group."""
    ex = np.r_[
        np.maximum(0.0, np.maximum(x - lim.nu_max, lim.nu_min - x)),
        [max(0.0, float(np.linalg.norm(x[list(g.index)])) - g.nu_max) for g in lim.groups],
    ]
    if method == "saturation":
        assert np.all(ex <= TOL), ex
        return ex
    for i in range(lim.n):
        assert step_ok(p[i], x[i], lim.a_max[i], lim.a_decel[i], dt), (i, p[i], x[i], dt)
    for g in lim.groups:
        idx = list(g.index)
        assert np.linalg.norm(x[idx] - p[idx]) <= g.a_max * dt + TOL
    # the distance to the amplitude limits never grows (0 once a ramp reached them)
    assert np.all(ex <= excess_prev + 1e-12), (ex, excess_prev)
    return ex


# ------------------------------------------------------------------ properties
@FAST
@given(seed=SEEDS, method=st.sampled_from(["I", "II", "saturation"]))
def test_limits_hold_over_random_sequences_with_set_limits(seed, method):
    rng = np.random.default_rng(seed)
    lim = random_limits(rng)
    block = VelocityScaler(lim, method)
    t = 0.0
    p = block.nubar_s
    ex = np.zeros(lim.n + len(lim.groups))
    for k in range(40):
        if k and rng.random() < 0.1:  # new limits in flight, often lower (same axes)
            new = random_limits(rng, lim.n, scale=rng.uniform(0.2, 1.2), like=lim)
            block.set_limits(new)
            lim = new
            ex = np.r_[
                np.maximum(0.0, np.maximum(p - lim.nu_max, lim.nu_min - p)),
                [max(0.0, float(np.linalg.norm(p[list(g.index)])) - g.nu_max) for g in lim.groups],
            ]
        dt = float(rng.choice([1e-3, 0.01, 0.05, 0.2])) * rng.uniform(0.5, 1.5)
        t += dt
        c = rng.normal(0.0, 2.0, lim.n) * (rng.random(lim.n) < 0.8)
        x = block.step(t, c).nu_s
        ex = check_sample(lim, p, x, dt, ex, method)
        p = x


@FAST
@given(seed=SEEDS)
def test_method_one_steps_along_the_segment_to_the_prescaled_command(seed):
    rng = np.random.default_rng(seed)
    lim = random_limits(rng)
    p = feasible_point(rng, lim)
    c = rng.normal(0.0, 3.0, lim.n)
    dt = float(rng.uniform(1e-3, 0.3))
    st_ = scale_method_one(c, p, lim, dt)
    star, s_v = prescaled(lim, c)
    assert st_.s_v == pytest.approx(s_v, rel=1e-12, abs=0.0)
    assert 0.0 <= st_.s_a <= 1.0
    np.testing.assert_allclose(st_.nu_s, p + st_.s_a * (star - p), rtol=0.0, atol=TOL)
    # s_a is the largest admissible factor: a little more breaks a limit (unless s_a = 1)
    if st_.s_a < 1.0:
        x = p + min(1.0, st_.s_a * (1 + 1e-6) + 1e-9) * (star - p)
        lo, hi, balls = admissible_bounds(lim, p, dt)
        broken = np.any(x > hi + 1e-12) or np.any(x < lo - 1e-12)
        broken |= any(np.linalg.norm(x[i] - p[i]) > r2 + 1e-12 for i, _, r2 in balls)
        assert broken


@FAST
@given(seed=SEEDS)
def test_method_two_is_the_exact_projection_and_never_farther_than_method_one(seed):
    rng = np.random.default_rng(seed)
    lim = random_limits(rng, deadband=False)
    p = feasible_point(rng, lim)
    c = rng.normal(0.0, 3.0, lim.n)
    dt = float(rng.choice([0.01, 0.1, 0.5])) * rng.uniform(0.5, 1.5)
    two = scale_method_two(c, p, lim, dt).nu_s
    one = scale_method_one(c, p, lim, dt).nu_s
    star, _ = prescaled(lim, c)
    lo, hi, balls = admissible_bounds(lim, p, dt)
    # feasible to 1e-12
    assert np.all(two <= hi + 1e-12)
    assert np.all(two >= lo - 1e-12)
    for idx, r1, r2 in balls:
        assert np.linalg.norm(two[idx]) <= r1 * (1 + 1e-12) + 1e-12
        assert np.linalg.norm(two[idx] - p[idx]) <= r2 * (1 + 1e-12) + 1e-12
    rough = clarabel_projection(star, p, lo, hi, balls)
    np.testing.assert_allclose(two, rough, rtol=0.0, atol=1e-4)  # Clarabel's own accuracy
    cost = 0.5 * np.sum((two - star) ** 2)
    assert cost <= 0.5 * np.sum((rough - star) ** 2) + 1e-12  # never worse than the solver
    np.testing.assert_allclose(two, polished(star, p, lo, hi, balls, rough), rtol=0.0, atol=1e-8)
    assert np.linalg.norm(two - star) <= np.linalg.norm(one - star) + 1e-12


@FAST
@given(seed=SEEDS, method=st.sampled_from(["I", "II"]))
def test_feasible_commands_pass_unchanged(seed, method):
    rng = np.random.default_rng(seed)
    lim = random_limits(rng, deadband=False)
    p = feasible_point(rng, lim, interior=0.9)
    q = feasible_point(rng, lim, interior=0.9)
    dt = 0.05
    # a command a short way from p toward q: inside the box, the balls and every rate limit
    reach = (
        min([float(lim.a_max.min()), float(lim.a_decel.min())] + [g.a_max for g in lim.groups]) * dt
    )
    dist = float(np.abs(q - p).max()) + float(np.linalg.norm(q - p))
    c = p + min(1.0, 0.4 * reach / max(dist, 1e-300)) * (q - p)
    law = scale_method_one if method == "I" else scale_method_two
    st_ = law(c, p, lim, dt)
    np.testing.assert_allclose(st_.nu_s, c, rtol=0.0, atol=1e-12)
    assert st_.s_v == 1.0
    assert st_.amp_mask == 0
    assert st_.rate_mask == 0


@FAST
@given(seed=SEEDS, method=st.sampled_from(["I", "II", "saturation", "none"]))
def test_a_batch_equals_its_rows_and_the_block_equals_the_law(seed, method):
    rng = np.random.default_rng(seed)
    lim = random_limits(rng)
    rows = 6
    c = rng.normal(0.0, 2.0, (rows, lim.n))
    p = np.stack([feasible_point(rng, lim) for _ in range(rows)])
    dt = rng.uniform(1e-3, 0.2, rows)
    from velscale.scaling import scale_law

    batch = scale_law(method, c, p, lim, dt)
    for k in range(rows):
        one = scale_law(method, c[k], p[k], lim, float(dt[k]))
        np.testing.assert_array_equal(batch.nu_s[k], one.nu_s)
        assert (batch.s_v[k], batch.s_a[k]) == (one.s_v, one.s_a)
        assert (int(batch.amp_mask[k]), int(batch.rate_mask[k])) == (one.amp_mask, one.rate_mask)
    # the block, sample by sample, is the pure law fed its own previous output
    block = VelocityScaler(lim, method)
    times = np.cumsum(dt)
    run = VelocityScaler(lim, method).run(times, c)
    prev = np.zeros(lim.n)
    for k in range(rows):
        got = block.step(float(times[k]), c[k])
        tau = float(times[k] - (times[k - 1] if k else 0.0))  # the block's own τ_s = t − t_prev
        want = scale_law(method, c[k], prev, lim, tau, ramp=True)
        np.testing.assert_array_equal(got.nu_s, want.nu_s)
        np.testing.assert_array_equal(run.nu_s[k], want.nu_s)
        prev = want.nu_s


def test_saturation_scales_each_group_onto_its_ball():
    lim = ScalingLimits(
        [1.0, 1.0, 2.0], 1.0, axes=("vx", "vy", "wz"), groups=[NormGroup(("vx", "vy"), 1.0, 1.0)]
    )
    st_ = scale_saturation(np.array([3.0, 3.0, 3.0]), None, lim)
    np.testing.assert_allclose(st_.nu_s, [math.sqrt(0.5), math.sqrt(0.5), 2.0], rtol=1e-15)
    assert st_.amp_mask == 0b111
