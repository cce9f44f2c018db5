"""The airship experiment (paper §5, Fig. 6) with the jerk-limited law "I-jerk" against method I.

Both laws run in the compiled closed loop, `velscale.sim.simulate` (the cascade's scale stage runs
"I-jerk" with its memory (ν̄_s, a_s); pinned bit for bit to the composition of the public blocks in
``tests/unit/test_control_cascade_jerk.py``). ``paper_experiment("I-jerk")`` has j_max = ω_c a_max
(T_j = 1/ω_c = 0.5 s, `velscale.sim.paper.paper_limits`); the sweep varies T_j around it.

Reported per law, over the window [T_start, t_end] of the experiment's J_p: J_p (eq. 29), and the
high-frequency RMS of τ (surge force and the three moments) and of the commanded rates
a_s = Δν̄_s/τ_s. *HF* here: the signal linearly resampled on the nominal 6-ms grid, its mean removed,
and only its Fourier components above 1 Hz kept (a brick-wall high-pass, numpy `rfft`); the RMS of
that part (Parseval). (``velscale experiment --compare`` reports the same comparison with the HF
definition of `velscale.analysis.experiment_summary`, the residual of a 0.5-s moving average.) The
jerk bound is swept as j_max = a_max / T_j. Targets (issue 11): HF RMS of τ ≥ 30 % below method I's,
with J_p within 10 % of method I's.

Run: ``.venv/bin/python benchmarks/bench_jerk_experiment.py`` (``--quick``: 15 s horizon, one T_j).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from velscale.scaling import ScalingLimits
from velscale.sim import paper_experiment, simulate
from velscale.sim.metrics import performance_indices

F_CUT = 1.0  # Hz
TAU_AXES = (0, 4, 5)  # surge force X, moments M, N (the airship has no sway force; roll is passive)


def closed_loop(sc: Any) -> dict[str, np.ndarray]:
    """`simulate(sc)`'s logs t, eta, eta_d, tau, ν̄_s."""
    r = simulate(sc)
    return {"t": r.t, "eta": r.eta, "eta_d": r.eta_d, "tau": r.tau, "nubar_s": r.nubar_s}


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
    base = figures(sc, closed_loop(sc))
    what = "no noise, no jitter" if args.no_noise else f"noise and jitter, seed {args.seed}"
    print(f"## airship experiment, I-jerk against method I ({sc.t_end:g} s, {what})\n")
    print(
        "HF = content above 1 Hz (brick-wall rfft on the 6-ms grid), RMS over [T_start, t_end].\n"
    )
    print(
        "| law | T_j = a_max/j_max (s) | J_p (m) | J_p / I | HF RMS τ [X, M, N] | "
        "HF τ / I (mean) | HF RMS a_s [u, p, q, r] | HF a_s / I (mean) |"
    )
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
        lim = ScalingLimits(lim1.nu_max, lim1.a_max, j_max=lim1.a_max / tj)
        fig = figures(sc, closed_loop(sc.replace(method="I-jerk", limits=lim)))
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
