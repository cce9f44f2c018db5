"""The airship experiment (paper §5, Fig. 6) with the jerk-limited law "I-jerk" against method I.

Until "I-jerk" is in the law registry the compiled cascade cannot run it, so this script runs the
closed loop of `velscale.sim.simulate` as a Python loop: the same pre-generated sample times,
references, measurement noise and disturbance, `CascadeController.step(..., scaler=f)` per sample
(the compiled observe → VFO → [f] → ADR stages) and the compiled RK4 plant step. The loop is first
checked against `simulate` itself with method I passed as a scaler (same figures to round-off).

Reported per law, over the window [T_start, t_end] of the experiment's J_p: J_p (eq. 29), and the
high-frequency RMS of τ (surge force and the three moments) and of the commanded rates
a_s = Δν̄_s/τ_s. *HF* here: the signal linearly resampled on the nominal 6-ms grid, its mean removed,
and only its Fourier components above 1 Hz kept (a brick-wall high-pass, numpy `rfft`); the RMS of
that part (Parseval). The jerk bound is swept as j_max = a_max / T_j. Targets (issue 11): HF RMS of τ
≥ 30 % below method I's, with J_p within 10 % of method I's.

Run: ``.venv/bin/python benchmarks/bench_jerk_experiment.py`` (``--quick``: 15 s horizon, one T_j).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from velscale.scaling import scale_method_one
from velscale.scaling.jerk import JerkLimits, scale_jerk
from velscale.sim import paper_experiment, simulate
from velscale.sim.metrics import performance_indices
from velscale.sim.simulate import controller_for, disturbance_at, sample_times
from velscale.sim.trajectories import desired_angles
from velscale.vehicle._kernels import plant_step_rk4

F_CUT = 1.0  # Hz
TAU_AXES = (0, 4, 5)  # surge force X, moments M, N (the airship has no sway force; roll is passive)


def closed_loop(sc: Any, scaler: Callable[..., Any]) -> dict[str, np.ndarray]:
    """The loop of `simulate(sc)` with `scaler` between the VFO and the ADR; logs t, eta, tau, ν̄_s."""
    rng = np.random.default_rng(sc.seed)
    t = sample_times(sc, rng)
    n = t.size
    ref = sc.trajectory(t)
    noise = np.zeros((n, 6))
    if sc.noise.enabled:
        noise[:, :3] = sc.noise.position_std * rng.standard_normal((n, 3))
        noise[:, 3:] = sc.noise.angle_std * rng.standard_normal((n, 3))
    tau_dist = disturbance_at(sc, t)
    eta_od, _ = desired_angles(ref.dp, ref.ddp, sigma=sc.sigma, psi0=float(sc.eta0[5]))
    eta_d = np.concatenate([ref.p, eta_od], axis=1)
    eta = np.array(sc.eta0, dtype=np.float64)
    nu = np.array(sc.nu0, dtype=np.float64)
    plant_args = sc.vehicle.kernel_args()
    ctrl = controller_for(sc)
    log_eta = np.empty((n, 6))
    log_tau = np.empty((n, 6))
    log_nus = np.empty((n, 4))
    for k in range(n):
        st = ctrl.step(float(t[k]), eta + noise[k], ref.p[k], ref.dp[k], ref.ddp[k], scaler=scaler)
        log_eta[k] = eta
        log_tau[k] = st.tau
        log_nus[k] = st.nubar_s
        if k + 1 < n:
            tau = np.ascontiguousarray(st.tau, dtype=np.float64)
            plant_step_rk4(eta, nu, tau, tau_dist[k], t[k + 1] - t[k], sc.n_sub, *plant_args)
    return {"t": t, "eta": log_eta, "eta_d": eta_d, "tau": log_tau, "nubar_s": log_nus}


def hf_rms(t: np.ndarray, x: np.ndarray, t0: float, dt: float) -> float:
    """RMS of the part of x(t) above F_CUT on [t0, t_end] (uniform resampling, brick-wall rfft)."""
    grid = np.arange(t0, t[-1], dt)
    y = np.interp(grid, t, x)
    y = y - y.mean()
    spec = np.fft.rfft(y)
    f = np.fft.rfftfreq(grid.size, dt)
    spec[f <= F_CUT] = 0.0
    return float(np.sqrt(np.mean(np.fft.irfft(spec, grid.size) ** 2)))


def figures(sc: Any, log: dict[str, np.ndarray]) -> dict[str, Any]:
    t = log["t"]
    t0 = sc.t_start
    m = performance_indices(t, log["eta"], log["eta_d"], log["tau"], t0, float(t[-1]))
    nus = log["nubar_s"]
    rate = np.diff(nus, axis=0) / np.diff(t)[:, None]
    tr = t[1:]
    return {
        "J_p": m.J_p,
        "hf_tau": [hf_rms(t, log["tau"][:, i], t0, sc.dt) for i in TAU_AXES],
        "hf_rate": [hf_rms(tr, rate[:, i], t0, sc.dt) for i in range(4)],
        "peak_rate": np.max(np.abs(rate[tr >= t0]), axis=0),
    }


def jerk_scaler(lim: JerkLimits) -> Callable[..., Any]:
    """A `CascadeController` scaler running "I-jerk"; the rate memory lives in the closure (a_s = 0
    at the start, as in a start from rest)."""
    state = {"rate": np.zeros(4)}

    def f(c: np.ndarray, prev: np.ndarray, dt: float) -> Any:
        s = scale_jerk(c, prev, state["rate"], lim, dt)
        state["rate"] = s.a_s
        return s

    return f


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="15 s horizon, one jerk bound")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-noise", action="store_true", help="measurement noise and jitter off")
    args = parser.parse_args(argv)
    over: dict[str, Any] = {"t_end": 15.0} if args.quick else {}
    sc = paper_experiment("I", noise=not args.no_noise, seed=args.seed, **over)
    lim1 = sc.limits
    t_js = (0.5,) if args.quick else (0.1, 0.25, 0.5, 0.75, 1.0)

    clock = time.perf_counter()
    ref = simulate(sc)
    loop1 = closed_loop(sc, lambda c, p, dt: scale_method_one(c, p, lim1, dt))
    dtau = float(np.max(np.abs(loop1["tau"] - ref.tau)))
    base = figures(sc, loop1)
    what = "no noise, no jitter" if args.no_noise else f"noise and jitter, seed {args.seed}"
    print(f"## airship experiment, I-jerk against method I ({sc.t_end:g} s, {what})\n")
    print(
        f"Python loop with method I as a scaler vs `simulate`: max |Δτ| = {dtau:.2e}, "
        f"J_p {base['J_p']:.6f} vs {ref.metrics().J_p:.6f} m\n"
    )
    print(
        "HF = content above 1 Hz (brick-wall rfft on the 6-ms grid), RMS over [T_start, t_end].\n"
    )
    print("| law | T_j = a_max/j_max (s) | J_p (m) | J_p / I | HF RMS τ [X, M, N] | "
          "HF τ / I (mean) | HF RMS a_s [u, p, q, r] | HF a_s / I (mean) |")  # fmt: skip
    print("|---|---:|---:|---:|---|---:|---|---:|")

    def row(name: str, tj: str, fig: dict[str, Any]) -> tuple[float, float, float]:
        jr = fig["J_p"] / base["J_p"]
        tr = float(np.mean(np.divide(fig["hf_tau"], base["hf_tau"])))
        rr = float(np.mean(np.divide(fig["hf_rate"], base["hf_rate"])))
        print(
            f"| {name} | {tj} | {fig['J_p']:.5f} | {jr:.3f} | "
            f"{', '.join(f'{v:.3g}' for v in fig['hf_tau'])} | {tr:.3f} | "
            f"{', '.join(f'{v:.3g}' for v in fig['hf_rate'])} | {rr:.3f} |"
        )
        return jr, tr, rr

    row("method I", "–", base)
    results = []
    for tj in t_js:
        lim = JerkLimits.from_scaling(lim1, lim1.a_max / tj)
        fig = figures(sc, closed_loop(sc, jerk_scaler(lim)))
        results.append((tj, *row("I-jerk", f"{tj:g}", fig)))
    print(f"\n(wall time {time.perf_counter() - clock:.1f} s)\n")
    print("### targets (issue 11)\n")
    for tj, jr, tr, _rr in results:
        ok = tr <= 0.7 and abs(jr - 1.0) <= 0.1
        print(
            f"- {'PASS' if ok else 'MISS'} T_j = {tj:g} s: HF RMS τ {100 * (1 - tr):.1f} % below "
            f"method I (target ≥ 30 %), J_p {100 * (jr - 1):+.1f} % (target within ±10 %)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
