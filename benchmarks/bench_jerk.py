"""Benchmark of the jerk-limited law "I-jerk" (issue 11), side by side with method I and Ruckig.

1. Per call (seeded samples, each call timed on its own, contenders interleaved in ten rounds, as in
   `bench_scaling.py`): `VelocityScaler.step` with method "I-jerk" (the registered law, the one
   block of the law) against `VelocityScaler.step` (method I), `scale_jerk`
   against `scale_method_one`, and Ruckig's velocity-interface `update` with the same jerk limits for
   context. Target: a step ≤ 2× method I's step.
2. Time to reach a constant target from rest: seeded random limits and targets, the block sampled at
   1 ms (and with ±50 % jitter) against Ruckig's phase-synchronised duration from ν = 0 (where the
   community edition phase-synchronises), and, from ν0 ≠ 0 (where it falls back to time
   synchronisation, ruckig #73/#245), against the closed-form phase optimum and Ruckig's bound.
   Target: ≤ 1.1× Ruckig's time.

Run: ``.venv/bin/python benchmarks/bench_jerk.py`` (``make bench``); ``--quick`` for a smoke run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_scaling import machine, timed_interleaved
from velscale.scaling import ScalingLimits, VelocityScaler, scale_method_one
from velscale.scaling.jerk import JerkLimits, scale_jerk

LIMITS = JerkLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=[1.0, 2.0, 2.0, 2.0], j_max=20.0)
REACHED = 1e-6


def _optional(name: str) -> Any:
    try:
        return __import__(name)
    except ImportError:
        return None


def per_call(n: int) -> dict[str, dict[str, float]]:
    rng = np.random.default_rng(0)
    m = LIMITS.nu_max
    dt = rng.uniform(0.008, 0.012, n)
    t = [float(v) for v in np.cumsum(dt)]
    # piecewise-constant commands (a new one every 50 samples): the block is mostly mid-motion
    hold = rng.normal(scale=1.2, size=(n // 50 + 1, 4)) * m
    c = [np.ascontiguousarray(hold[k // 50]) for k in range(n)]
    prev = [np.ascontiguousarray(v) for v in rng.uniform(-1.0, 1.0, (n, 4)) * m]
    zero = np.zeros(4)
    cl, pl, zl = [x.tolist() for x in c], [x.tolist() for x in prev], zero.tolist()
    lim1 = ScalingLimits(LIMITS.nu_max, LIMITS.a_max)
    dts = [float(d) for d in dt]
    b1 = VelocityScaler(lim1, "I")
    bv = VelocityScaler(ScalingLimits(LIMITS.nu_max, LIMITS.a_max, j_max=LIMITS.j_max), "I-jerk")
    cases: dict[str, Any] = {
        "VelocityScaler.step, method I": (lambda k: b1.step(t[k], c[k]), lambda: b1.reset(0.0)),
        "VelocityScaler.step, method I-jerk": (
            lambda k: bv.step(t[k], c[k]),
            lambda: bv.reset(0.0),
        ),
        "scale_method_one (pure law)": (
            lambda k: scale_method_one(c[k], prev[k], lim1, dts[k]),
            None,
        ),
        "scale_jerk (pure law, rest memory)": (
            lambda k: scale_jerk(c[k], prev[k], zero, LIMITS, dts[k]),
            None,
        ),
        # the same rows as lists: not `scale_jerk`'s one-row fast path (its benefit, measured)
        "scale_jerk, lists in (the general path)": (
            lambda k: scale_jerk(cl[k], pl[k], zl, LIMITS, dts[k]),
            None,
        ),
    }
    ruckig = _optional("ruckig")
    if ruckig is not None:
        otg = ruckig.Ruckig(4, 0.01)
        inp = ruckig.InputParameter(4)
        inp.control_interface = ruckig.ControlInterface.Velocity
        inp.synchronization = ruckig.Synchronization.Phase
        inp.max_velocity = [1e9] * 4
        inp.max_acceleration = list(LIMITS.a_max)
        inp.max_jerk = list(LIMITS.j_max)
        out = ruckig.OutputParameter(4)
        star = [x / max(1.0, float(np.max(np.abs(x) / m))) for x in c]

        def rk(k: int) -> None:
            inp.target_velocity = star[k]
            otg.update(inp, out)
            out.pass_to_input(inp)

        cases["Ruckig velocity update + pass_to_input (jerk-limited)"] = (rk, None)
    times = timed_interleaved(cases, n)
    return {
        name: {
            "mean": float(us.mean()),
            "std": float(us.std()),
            "median": float(np.median(us)),
            "p99": float(np.percentile(us, 99)),
            "max": float(us.max()),
        }
        for name, us in times.items()
    }


def _ruckig_trajectory(ruckig: Any, nu0: Any, target: Any, lim: JerkLimits) -> Any:
    """Ruckig's velocity-interface trajectory from `nu0` (zero acceleration) to `target`, with
    phase synchronisation requested and the limits of `lim`."""
    inp = ruckig.InputParameter(4)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.synchronization = ruckig.Synchronization.Phase
    inp.current_velocity = list(nu0)
    inp.current_acceleration = [0.0] * 4
    inp.target_velocity = list(target)
    inp.target_acceleration = [0.0] * 4
    inp.max_velocity = list(lim.nu_max)
    inp.max_acceleration = list(lim.a_max)
    inp.max_jerk = list(lim.j_max)
    traj = ruckig.Trajectory(4)
    ruckig.Ruckig(4).calculate(inp, traj)
    return traj


def ruckig_duration(ruckig: Any, nu0: Any, target: Any, lim: JerkLimits) -> tuple[float, bool]:
    traj = _ruckig_trajectory(ruckig, nu0, target, lim)
    d = (np.asarray(target) - nu0) / lim.nu_max
    phase = True
    for s in np.linspace(0.05, 0.95, 7) * traj.duration:
        _, v, _ = traj.at_time(float(s))
        x = (np.asarray(v) - nu0) / lim.nu_max
        phase &= bool(np.max(np.abs(x - float(x @ d / (d @ d)) * d)) <= 1e-6 * np.max(np.abs(d)))
    return float(traj.duration), phase


def phase_optimum(nu0: Any, target: Any, lim: JerkLimits) -> float:
    d = np.abs(np.asarray(target) - nu0)
    a = float(np.min(lim.a_max / d))
    j = float(np.min(lim.j_max / d))
    return 1.0 / a + a / j if a * a / j <= 1.0 else 2.0 * float(np.sqrt(1.0 / j))


def jerk_block(lim: JerkLimits, nu0: Any) -> VelocityScaler:
    """The block of "I-jerk" on `lim`, from rest at `nu0`."""
    return VelocityScaler(
        ScalingLimits(lim.nu_max, lim.a_max, j_max=lim.j_max), "I-jerk", nubar_s0=nu0
    )


def our_time(nu0: Any, target: Any, lim: JerkLimits, dts: Any) -> float:
    t = np.cumsum(dts)
    r = jerk_block(lim, nu0).run(t, np.tile(target, (len(t), 1)))
    err = np.max(np.abs(r.nu_s - target) / lim.nu_max, axis=1)
    hit = np.flatnonzero(err <= REACHED)
    return float(t[hit[0]]) if hit.size else float("inf")


def time_to_target(n_cases: int, jitter: float, from_zero: bool) -> dict[str, float]:
    ruckig = _optional("ruckig")
    rng = np.random.default_rng(11 if from_zero else 12)
    jit = np.random.default_rng(7)
    dt = 1e-3
    r_ruckig, r_opt, phased = [], [], 0
    for _ in range(n_cases):
        lim = JerkLimits(
            rng.uniform(0.3, 3.0, 4), rng.uniform(0.2, 3.0, 4), rng.uniform(0.5, 10.0, 4)
        )
        nu0 = np.zeros(4) if from_zero else rng.uniform(-0.9, 0.9, 4) * lim.nu_max
        target = rng.uniform(-0.9, 0.9, 4) * lim.nu_max
        t_opt = phase_optimum(nu0, target, lim)
        if t_opt < 50 * dt:
            continue
        n = int(2 * t_opt / dt) + 200
        t_ours = our_time(nu0, target, lim, dt * (1 + jitter * jit.uniform(-1, 1, n)))
        r_opt.append(t_ours / t_opt)
        if ruckig is not None:
            t_r, phase = ruckig_duration(ruckig, nu0, target, lim)
            if phase == from_zero:  # from 0: phase-synchronised only; else the fallback
                phased += phase
                r_ruckig.append(t_ours / t_r)
    res = {
        "cases": float(len(r_opt)),
        "opt_median": float(np.median(r_opt)),
        "opt_max": float(np.max(r_opt)),
    }
    if r_ruckig:
        res.update(
            ruckig_cases=float(len(r_ruckig)),
            ruckig_median=float(np.median(r_ruckig)),
            ruckig_max=float(np.max(r_ruckig)),
        )
    return res


def ruckig_samples(ruckig: Any, nu0: Any, target: Any, lim: JerkLimits, t: Any) -> Any:
    """Velocity and acceleration of Ruckig's phase-requested profile at times `t` (held at the end)."""
    traj = _ruckig_trajectory(ruckig, nu0, target, lim)
    v = np.empty((len(t), 4))
    a = np.empty((len(t), 4))
    for k, tk in enumerate(t):
        _, vk, ak = traj.at_time(float(min(tk, traj.duration)))
        v[k], a[k] = vk, ak
    return v, a


def draw_figure(path: str) -> None:
    """Step responses of method I, I-jerk and Ruckig (rates and the path in the u-r plane)."""
    from velscale.plots._style import COMPONENT_COLORS, figure, finish, style

    ruckig = _optional("ruckig")
    lim = JerkLimits(
        nu_max=[1.0, 0.5, 0.5, 0.5], a_max=[0.5, 1.0, 1.0, 1.0], j_max=[1.0, 4.0, 4.0, 4.0]
    )
    lim1 = lim.scaling
    dt = 0.01
    n = 350
    t = dt * np.arange(1, n + 1)
    cases = (
        ("from rest at ν = 0", np.zeros(4), np.array([0.8, 0.0, 0.0, 0.3])),
        ("from ν0 ≠ 0 (a_s = 0)", np.array([0.6, 0.0, 0.0, -0.4]), np.array([-0.2, 0.0, 0.0, 0.3])),
    )
    with style():
        fig, ax = figure(3, 2, width=7.2, height=6.0)
        for col, (title, nu0, target) in enumerate(cases):
            vj = jerk_block(lim, nu0).run(t, np.tile(target, (n, 1))).nu_s
            aj = np.diff(np.vstack([nu0, vj]), axis=0) / dt
            b1 = VelocityScaler(lim1, "I", nubar_s0=nu0)
            v1 = b1.run(t, np.tile(target, (n, 1))).nu_s
            a1 = np.diff(np.vstack([nu0, v1]), axis=0) / dt
            curves = [("method I", v1, a1, "-."), ("I-jerk", vj, aj, "-")]
            if ruckig is not None:
                vr, ar = ruckig_samples(ruckig, nu0, target, lim, t)
                curves.append(("Ruckig (Phase requested)", vr, ar, ":"))
            for name, v, a, ls in curves:
                for i, axis in ((0, "u"), (3, "r")):
                    c = COMPONENT_COLORS[0 if i == 0 else 1]
                    ax[0, col].plot(t, v[:, i], ls, color=c, label=f"{axis}, {name}")
                    ax[1, col].plot(t, a[:, i], ls, color=c, label=f"{axis}, {name}")
            ax[0, col].set_title(title)
            ax[0, col].set_ylabel("ν̄_s (m/s, rad/s)")
            ax[1, col].set_ylabel("a_s (m/s², rad/s²)")
            ax[1, col].set_xlabel("t (s)")
            ax[1, col].legend(loc="center right", fontsize=6.5)
            # the path in the u-r plane (shares no x axis with the rows above)
            ax[2, col].remove()
            path_ax = fig.add_subplot(3, 2, 5 + col)
            for name, v, _a, ls in curves:
                path_ax.plot(v[:, 0], v[:, 3], ls, label=name)
            path_ax.plot([nu0[0], target[0]], [nu0[3], target[3]], "o", color="0.3", markersize=3)
            path_ax.set_xlabel("u (m/s)")
            path_ax.set_ylabel("r (rad/s)")
            path_ax.legend(loc="best")
        fig.tight_layout()
        finish(fig, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: 1000 calls, 10 cases")
    parser.add_argument("--figure", metavar="PATH", help="only draw the step-response figure")
    args = parser.parse_args(argv)
    if args.figure:
        draw_figure(args.figure)
        print(f"wrote {args.figure}")
        return 0
    calls = 1000 if args.quick else 20_000
    n_cases = 10 if args.quick else 60

    stats = per_call(calls)
    base = stats["VelocityScaler.step, method I"]["median"]
    base_law = stats["scale_method_one (pure law)"]["median"]
    print(f"## I-jerk benchmark ({calls} calls per contender, one process)\n")
    print(machine() + "\n")
    print(
        "| contender | mean µs | std µs | median µs | p99 µs | worst µs | median / method I step |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, st in stats.items():
        print(
            f"| {name} | {st['mean']:.2f} | {st['std']:.2f} | {st['median']:.2f} | "
            f"{st['p99']:.2f} | {st['max']:.1f} | {st['median'] / base:.2f} |"
        )
    step_ratio = stats["VelocityScaler.step, method I-jerk"]["median"] / base
    law_ratio = stats["scale_jerk (pure law, rest memory)"]["median"] / base_law
    lists = stats["scale_jerk, lists in (the general path)"]["median"]
    fast = stats["scale_jerk (pure law, rest memory)"]["median"]
    print(f"\nscale_jerk's one-row fast path: the general path takes {lists / fast:.1f}× its time")

    print("\n### time to reach a constant target (sampled at 1 ms; jitter = ±dt fraction)\n")
    print(
        "| start | jitter | cases | ours / phase optimum (median, max) | "
        "Ruckig cases | ours / Ruckig (median, max) |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    worst_phase = 0.0
    for from_zero, label in (
        (True, "ν0 = 0 (Ruckig phase-synchronised)"),
        (False, "ν0 ≠ 0 (Ruckig falls back to time sync)"),
    ):
        for jitter in (0.0, 0.5):
            r = time_to_target(n_cases, jitter, from_zero)
            rk = (
                f"{int(r['ruckig_cases'])} | {r['ruckig_median']:.4f}, {r['ruckig_max']:.4f}"
                if "ruckig_cases" in r
                else "0 | –"
            )
            if from_zero and "ruckig_max" in r:
                worst_phase = max(worst_phase, r["ruckig_max"])
            print(
                f"| {label} | {jitter:.1f} | {int(r['cases'])} | "
                f"{r['opt_median']:.4f}, {r['opt_max']:.4f} | {rk} |"
            )

    print("\n### targets (issue 11)\n")
    checks = [
        ("VelocityScaler.step I-jerk ≤ 2× method I", step_ratio <= 2.0, f"{step_ratio:.2f}×"),
        ("scale_jerk ≤ 2× scale_method_one (pure laws)", law_ratio <= 2.0, f"{law_ratio:.2f}×"),
        (
            "time to target ≤ 1.1× Ruckig phase-synchronised (worst case)",
            0.0 < worst_phase <= 1.1,
            f"{worst_phase:.4f}×",
        ),
    ]
    for name, ok, val in checks:
        print(f"- {'PASS' if ok else 'MISS'} {name}: {val}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
