"""The general form of the laws (issue 8; not in the paper): n axes, an asymmetric box, a deceleration
limit with the exact zero crossing, a deadband and norm groups (split from `velscale.scaling._kernels`).

`_general` is saturation, method I and method II on such limits, `rate_interval` the per-axis rule of
a step, `_project_group` the exact projection of method II onto one group's box ∩ balls.
"""

from __future__ import annotations

import math

import numpy as np

from velscale._jit import njit, refresh_stale_cache
from velscale.scaling._kernel_base import _NONE, _ONE, _SAT, _TWO

_kernel = njit(inline="always", error_model="numpy")
_cold = njit(error_model="numpy")  # not inlined: the rare branch stays out of vectorised loops


@_kernel
def rate_interval(p, a, d, dt):
    """[lo, hi]: the values n reachable from p within dt, rising at most at a, shrinking at most at d.

    A step p → n is admissible iff (p·n ≥ 0, |n| ≥ |p|) |n − p| ≤ a·dt; (p·n ≥ 0, |n| < |p|)
    |p − n| ≤ d·dt; (p·n < 0) |p|/d + |n|/a ≤ dt: decelerate to 0, then accelerate. For p ≥ 0 that is
    n ≤ p + a·dt and n ≥ p − d·dt while that is ≥ 0, else n ≥ −a·(dt − p/d); mirrored for p < 0.
    """
    q = abs(p)
    far = q + a * dt  # growing away from 0
    near = q - d * dt if q >= d * dt else -a * max(dt - q / d, 0.0)  # shrinking, maybe through 0
    return (near, far) if p >= 0.0 else (-far, -near)


@_kernel
def _clip(v, lo, hi):
    return min(max(v, lo), hi)


@_kernel
def _group_eval(c, p, lo, hi, idx, m, mu1, mu2, x):
    """x_J = clip((c_J + μ2 p_J)/(1 + μ1 + μ2), lo_J, hi_J) on the m axes J = idx[:m] (the minimiser
    of the Lagrangian of `_project_group` over the box); returns (‖x_J‖², ‖x_J − p_J‖²)."""
    inv = 1.0 / (1.0 + mu1 + mu2)
    s1 = 0.0
    s2 = 0.0
    for k in range(m):
        j = idx[k]
        v = _clip((c[j] + mu2 * p[j]) * inv, lo[j], hi[j])
        x[j] = v
        s1 += v * v
        s2 += (v - p[j]) * (v - p[j])
    return s1, s2


#: Bisection steps of `_project_group` per bracket (the bracket is [0, 1] or [h/2, h]: 2^-60 of it).
_BISECT = 60
#: Doublings of a bracket before a multiplier is taken as unbounded (a ball that only touches).
_DOUBLE = 200


@_kernel
def _fits_amplitude(c, p, lo, hi, idx, m, mu1, mu2, r1sq, r2sq, x):
    """‖x(μ1, μ2)‖ ≤ R1 (μ2 fixed): the inner test of `_project_group`."""
    s1, _ = _group_eval(c, p, lo, hi, idx, m, mu1, mu2, x)
    return s1 <= r1sq


@_kernel
def _fits_rate(c, p, lo, hi, idx, m, mu2, _unused, r1sq, r2sq, x):
    """‖x(μ1*(μ2), μ2) − p‖ ≤ R2 with μ1*(μ2) the inner root: the outer test of `_project_group`."""
    mu1 = _root(_fits_amplitude, c, p, lo, hi, idx, m, mu2, r1sq, r2sq, x)
    _, s2 = _group_eval(c, p, lo, hi, idx, m, mu1, mu2, x)
    return s2 <= r2sq


@_kernel
def _root(fits, c, p, lo, hi, idx, m, fixed, r1sq, r2sq, x):
    """The smallest multiplier μ ≥ 0 with ``fits(μ, fixed)`` (a monotone test of the dual's
    derivative): 0 when it fits at 0, else bracketed by doubling and bisected; the feasible side."""
    if fits(c, p, lo, hi, idx, m, 0.0, fixed, r1sq, r2sq, x):
        return 0.0
    a, b = 0.0, 1.0
    for _k in range(_DOUBLE):
        if fits(c, p, lo, hi, idx, m, b, fixed, r1sq, r2sq, x):
            break
        a, b = b, 2.0 * b
    for _k in range(_BISECT):
        mid = 0.5 * (a + b)
        if mid <= a or mid >= b:
            break
        if fits(c, p, lo, hi, idx, m, mid, fixed, r1sq, r2sq, x):
            b = mid
        else:
            a = mid
    return b


@_kernel
def _project_group(c, p, lo, hi, idx, m, r1, r2, out):
    """out_J = argmin ‖x − c_J‖ over the box [lo_J, hi_J] ∩ {‖x‖ ≤ r1} ∩ {‖x − p_J‖ ≤ r2} (one group of
    method II; p_J lies in all three sets, so the set is not empty). Derivation: `_general`."""
    r1sq, r2sq = r1 * r1, r2 * r2
    s1, s2 = _group_eval(c, p, lo, hi, idx, m, 0.0, 0.0, out)  # no ball active: the clip
    if s1 <= r1sq and s2 <= r2sq:
        return
    # the outer multiplier μ2 of the rate ball, then the inner μ1*(μ2) of the amplitude ball
    mu2 = _root(_fits_rate, c, p, lo, hi, idx, m, 0.0, r1sq, r2sq, out)
    mu1 = _root(_fits_amplitude, c, p, lo, hi, idx, m, mu2, r1sq, r2sq, out)
    _group_eval(c, p, lo, hi, idx, m, mu1, mu2, out)
    # feasibility to round-off: pull toward p (feasible) by the largest θ ∈ [0, 1] that keeps
    # ‖θd‖ ≤ R2 and ‖p + θd‖ ≤ R1, d = x − p (both sets convex and containing p)
    dd, pd, pp = 0.0, 0.0, 0.0
    for k in range(m):
        j = idx[k]
        d = out[j] - p[j]
        dd += d * d
        pd += p[j] * d
        pp += p[j] * p[j]
    if dd == 0.0:
        return
    theta = 1.0
    if dd > r2sq:
        theta = r2 / math.sqrt(dd)
    xx = pp + 2.0 * theta * pd + theta * theta * dd
    if xx > r1sq:
        cst = min(pp - r1sq, 0.0)
        disc = max(pd * pd - dd * cst, 0.0)
        theta = min(theta, max((-pd + math.sqrt(disc)) / dd, 0.0))
    if theta < 1.0:
        for k in range(m):
            j = idx[k]
            out[j] = _clip(p[j] + theta * (out[j] - p[j]), lo[j], hi[j])


@_cold
def _general(code, c, prev, lim, dt, out):
    """Saturation, method I and method II on n axes with nu_min, a_decel, the deadband and norm
    groups (issue 8; not in the paper). n = len(lim.nu_max); `lim.group` names each axis's group.

    Deadband: |ν_ic| ≤ deadband_i → 0 first. Amplitude: the box [nu_min, nu_max] and per group g the
    ball ‖x_g‖ ≤ ν_g. Saturation clips per axis, then scales each group onto its ball (toward 0,
    which the box contains). s_v is the largest factor in (0, 1] that puts s_v ν̄_c in the box and in
    every ball (eq. 14: s_v ≤ ν_g/‖ν̄_c,g‖); the direction is kept.

    Method I: one s_a, the largest in (0, 1] with prev + s_a Δ* in every axis's `rate_interval`
    (eq. 17 with the exact zero crossing) and in every rate ball, s_a ≤ a_g τ/‖Δ*_g‖ (eq. 18-19).

    Method II: the Euclidean projection of ν̄*_c onto the admissible set: per axis the interval
    B_i = [nu_min_i, nu_max_i] ∩ `rate_interval` (widened to prev), per group the amplitude ball and
    the rate ball ‖x_g − p_g‖ ≤ a_g τ. Groups are disjoint and the cost separable: one clip per
    ungrouped axis, one problem min ½‖x − c‖² over B ∩ {‖x‖ ≤ R1} ∩ {‖x − p‖ ≤ R2} per group
    (`_project_group`). Its Lagrangian with multipliers μ1, μ2 ≥ 0, minimised over the box, is
    x(μ) = clip((c + μ2 p)/(1 + μ1 + μ2), B); the dual is concave with ∂g/∂μ1 = ½(‖x(μ)‖² − R1²),
    ∂g/∂μ2 = ½(‖x(μ) − p‖² − R2²), both monotone after maximising over μ1 for fixed μ2: μ1*(μ2) and
    μ2 are roots found by nested bisection (`_root`), and x(μ) at the dual optimum is the unique
    projection (KKT). A ball that only touches the rest has an unbounded multiplier: the bracket
    stops after `_DOUBLE` doublings and the result is pulled toward p (feasible) to round-off.

    From a previous output outside the box or a ball (set_limits lowered them) the box is widened to
    it, as in `_into_box`, and the ball to its norm, R1 = max(ν_g, ‖p_g‖): the output moves toward
    the limits at the rate limits. Exact while the ratios stay in the float range; beyond, the
    limits still hold.
    """
    n = len(lim.nu_max)
    x = np.empty(n)
    # per group id: 0 ‖x_g‖², 1 ν_g, 2 a_g, 5 ‖p_g‖², 6 ‖Δ*_g‖²; per axis: 3 lo, 4 hi
    w = np.zeros((8, n))
    idx = np.empty(n, dtype=np.int64)
    amp = np.int64(0)
    s_v = 1.0
    ng = 0
    for i in range(n):
        x[i] = 0.0 if abs(c[i]) <= lim.deadband[i] else c[i]
        hi, lo = lim.nu_max[i], lim.nu_min[i]
        amp |= np.int64((x[i] > hi) | (x[i] < lo)) << i
        if x[i] > hi:
            s_v = min(s_v, hi / x[i])
        elif x[i] < lo:
            s_v = min(s_v, lo / x[i])
        g = int(lim.group[i])
        if g >= 0:
            ng = max(ng, g + 1)
            w[1, g] = lim.g_nu_max[i]
            w[2, g] = lim.g_a_max[i]
    if code == _NONE:
        for i in range(n):
            out[i] = c[i]
    if ng > 0:  # the balls: norms of the box-prescaled command (no overflow), then s_v ≤ ν_g/‖x_g‖
        src = c if code == _NONE else x
        f = 1.0 if code == _NONE or code == _SAT else s_v  # noqa: SIM109 (Numba)
        for i in range(n):
            g = int(lim.group[i])
            if g >= 0:
                w[0, g] += (f * src[i]) * (f * src[i])
        r = 1.0
        for g in range(ng):
            norm = math.sqrt(w[0, g])
            if norm > f * w[1, g]:
                for i in range(n):
                    if int(lim.group[i]) == g:
                        amp |= np.int64(1) << i
                if code != _NONE and code != _SAT:
                    r = min(r, w[1, g] / norm)
        s_v *= r
    if code == _NONE:
        return 1.0, 1.0, amp, np.int64(0)
    if code == _SAT:
        for i in range(n):
            out[i] = min(max(x[i], lim.nu_min[i]), lim.nu_max[i])
        for i in range(n):
            g = int(lim.group[i])
            if g >= 0:
                w[5, g] += out[i] * out[i]
        for i in range(n):
            g = int(lim.group[i])
            if g >= 0 and w[5, g] > w[1, g] * w[1, g]:
                out[i] *= w[1, g] / math.sqrt(w[5, g])
        return 1.0, 1.0, amp, np.int64(0)
    rate = np.int64(0)
    s_a = 1.0
    for i in range(n):
        p = prev[i]
        lo, hi = rate_interval(p, lim.a_max[i], lim.a_decel[i], dt)
        star = min(max(s_v * x[i], lim.nu_min[i]), lim.nu_max[i])  # (15), round-off only
        x[i] = star
        rate |= np.int64((star > hi) | (star < lo)) << i
        if code == _TWO:  # nearest admissible point, per axis (a grouped axis: see below)
            out[i] = min(max(min(max(star, lo), hi), min(lim.nu_min[i], p)), max(lim.nu_max[i], p))
            w[3, i] = max(lo, min(lim.nu_min[i], p))
            w[4, i] = min(hi, max(lim.nu_max[i], p))
        elif star > hi:
            s_a = min(s_a, (hi - p) / (star - p))
        elif star < lo:
            s_a = min(s_a, (lo - p) / (star - p))
    if ng > 0:
        for g in range(ng):
            w[0, g] = 0.0
            w[5, g] = 0.0
            w[6, g] = 0.0
        for i in range(n):
            g = int(lim.group[i])
            if g >= 0:
                w[0, g] += x[i] * x[i]  # ‖ν̄*_c,g‖² (round-off beyond the ball: scaled below)
                w[5, g] += prev[i] * prev[i]
                w[6, g] += (x[i] - prev[i]) * (x[i] - prev[i])  # ‖Δ*_g‖²
        for g in range(ng):
            norm = math.sqrt(w[0, g])
            if norm > w[1, g]:  # round-off of s_v: onto the ball (toward 0, inside the box)
                k = w[1, g] / norm
                w[6, g] = 0.0
                for i in range(n):
                    if int(lim.group[i]) == g:
                        x[i] *= k
                        w[6, g] += (x[i] - prev[i]) * (x[i] - prev[i])
            r2 = w[2, g] * dt
            dn = math.sqrt(w[6, g])
            if dn > r2:
                for i in range(n):
                    if int(lim.group[i]) == g:
                        rate |= np.int64(1) << i
                if code == _ONE:
                    s_a = min(s_a, r2 / dn)
        if code == _TWO:
            for g in range(ng):
                m = 0
                for i in range(n):
                    if int(lim.group[i]) == g:
                        idx[m] = i
                        m += 1
                r1 = max(w[1, g], math.sqrt(w[5, g]))
                _project_group(x, prev, w[3], w[4], idx, m, r1, w[2, g] * dt, out)
    if code == _ONE:
        for i in range(n):
            v = prev[i] + s_a * (x[i] - prev[i])  # (18)-(19)
            lo, hi = rate_interval(prev[i], lim.a_max[i], lim.a_decel[i], dt)
            v = min(max(v, lo), hi)  # round-off only
            out[i] = min(max(v, min(lim.nu_min[i], prev[i])), max(lim.nu_max[i], prev[i]))
        return s_v, s_a, amp, rate
    return s_v, 1.0, amp, rate


# `_general` is cached on disk and inlines constants of `_kernel_base`: keep its cache in step.
refresh_stale_cache([_general], ("velscale.scaling._kernel_base", "velscale._jit"))
