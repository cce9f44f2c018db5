"""Study 2 of issue 10: search for the setup whose absolute Table 1 comes closest to the paper's.

The unknowns (spec §2, §8, §10): the initial pose (distance ``d`` from p_d(5) along the bearing
``beta``, height offset ``dz``, heading error ``dpsi``), the net weight W − B_f (``net``), the pitch/yaw
inertia scale (``I_py``), the added-mass scale (``M_A``), the gains k_p (k_a = k_φ = 2 k_p), ω_o, ω_c,
and the bumpless start, at τ_s = 1 ms. The limits ν_im = a_im = 1 are the paper's and stay fixed. J_o
is read against the VFO's aim direction (``orientation="aim"``, `velscale.sim.metrics`), the reading
the paper's J_o(Sat)/J_o(I) ≈ 0.47 points to; the distance is the RMS over I, II, saturation and the
five Table 1 entries of ln(J / J_paper) (as ``velscale sweep-report --closest-to-table1``).

Stage 1 draws ``--samples`` seeded setups around the spec §10 guess (or ``--start FILE.json``, a
previous ``--out``); stage 2 refines the best by a coordinate search (each parameter up and down by a
shrinking step, from ``--step`` of the box width). The search minimises the distance plus
``--penalty`` per violated relation of Table 1 (Sat < II < I in J_p and J_o, Sat above I and II in
J_τ) plus ``--peak-weight`` times the mean |ln(peak / paper's)| of the force peaks (≈10 N for I, II
and ≈100 N for saturation, the paper's text); the distance alone is what is reported. The result is *inferred*: Table 1
does not determine the setup, and other setups fit about as well.

    python examples/sweeps/table1_fit_search.py --samples 64 --rounds 3 --workers 2 --out fit.json
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from multiprocessing import get_context
from typing import Any

import numpy as np

#: Search box (uniform in stage 1; the bounds of stage 2). The first search (stage 1, seed 10, 48
#: draws) ran with I_py in [1, 3], M_A in [0.5, 1.5] and k_p in [0.7, 2]; its best sat on those edges,
#: so they were widened to the values here for the refinement.
BOX: dict[str, tuple[float, float]] = {
    "d": (8.0, 16.0),
    "beta": (-math.pi, math.pi),
    "dz": (-3.0, 3.0),
    "dpsi": (-math.pi, math.pi),
    "net": (8.0, 12.0),
    "I_py": (0.5, 3.0),
    "M_A": (0.25, 1.5),
    "k_p": (0.7, 3.0),
    "omega_o": (60.0, 150.0),
    "omega_c": (5.0, 15.0),
}
#: The spec §10 guess (its stage-1 starting point).
START = {"d": 12.0, "beta": 0.0, "dz": 0.0, "dpsi": 1.5, "net": 9.8, "I_py": 2.0, "M_A": 1.0,
         "k_p": 1.3, "omega_o": 100.0, "omega_c": 10.0, "bumpless": False}  # fmt: skip


#: The force peaks of the paper's text (§4: ≈10 N for I and II, ≈100 N for saturation).
PAPER_PEAKS = {"I": 10.0, "II": 10.0, "saturation": 100.0}
PENALTY = 0.05
PEAK_WEIGHT = 0.0


def objective(dist: float, out: dict[str, dict[str, float]]) -> float:
    """The searched value: `dist` + PENALTY per violated relation + PEAK_WEIGHT · peak misfit."""
    if not math.isfinite(dist):
        return math.inf
    bad = 0
    for k in ("J_p_5_50", "J_o_5_50"):
        bad += not (out["saturation"][k] < out["II"][k] < out["I"][k])
    bad += not (out["saturation"]["J_tau_5_50"] > max(out["I"]["J_tau_5_50"],
                                                      out["II"]["J_tau_5_50"]))  # fmt: skip
    peak = sum(abs(math.log(out[m]["tau_peak"] / PAPER_PEAKS[m])) for m in PAPER_PEAKS) / 3.0
    return dist + PENALTY * bad + PEAK_WEIGHT * peak


def evaluate(params: dict[str, Any]) -> tuple[float, dict[str, Any], dict[str, dict[str, float]]]:
    """(distance, params, Table 1 per method) of one setup (`velscale.sim.paper` builds it)."""
    from velscale.cli.simulation_cmds import PAPER_TABLE1
    from velscale.sim import simulate
    from velscale.sim.paper import table1_fit_scenario

    warnings.simplefilter("ignore")
    out: dict[str, dict[str, float]] = {}
    try:
        for m in ("I", "II", "saturation"):
            r = simulate(table1_fit_scenario(m, **params))
            a = r.metrics(5.0, 50.0, orientation="aim")
            b = r.metrics(30.0, 50.0, orientation="aim")
            out[m] = {"J_p_5_50": a.J_p, "J_o_5_50": a.J_o, "J_p_30_50": b.J_p,
                      "J_o_30_50": b.J_o, "J_tau_5_50": a.J_tau, "tau_peak": r.tau_peak}  # fmt: skip
    except (ArithmeticError, ValueError):
        return math.inf, params, out
    logs = [math.log(out[m][k] / PAPER_TABLE1[m][k]) for m in out for k in PAPER_TABLE1[m]]
    return math.sqrt(sum(x * x for x in logs) / len(logs)), params, out


def main() -> None:
    """Run the search and print (and with --out write) the best setup."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out")
    ap.add_argument("--start", help="JSON of a previous --out: its params start the search")
    ap.add_argument("--step", type=float, default=0.25)
    ap.add_argument("--penalty", type=float, default=0.05)
    ap.add_argument("--peak-weight", type=float, default=0.0)
    args = ap.parse_args()
    global PENALTY, PEAK_WEIGHT
    PENALTY, PEAK_WEIGHT = args.penalty, args.peak_weight
    rng = np.random.default_rng(args.seed)
    start = dict(START)
    if args.start:
        with open(args.start, encoding="utf-8") as f:
            start = json.load(f)["params"]
    cands = [start]
    for _ in range(args.samples):
        c = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in BOX.items()}
        c["bumpless"] = bool(rng.integers(2))
        cands.append(c)
    t0 = time.perf_counter()
    n_runs = 0
    with get_context("forkserver").Pool(args.workers) as pool:
        scored = sorted(pool.map(evaluate, cands), key=lambda e: objective(e[0], e[2]))
        n_runs += 3 * len(cands)
        best = scored[0]
        print(f"stage 1: {len(cands)} setups, best {best[0]:.4f}: {best[1]}", flush=True)
        step = args.step  # fraction of the box width
        for rnd in range(args.rounds):
            improved = True
            while improved:
                improved = False
                trial = []
                for k, (lo, hi) in BOX.items():
                    for sgn in (-1.0, 1.0):
                        c = dict(best[1])
                        c[k] = float(min(hi, max(lo, c[k] + sgn * step * (hi - lo))))
                        trial.append(c)
                c = dict(best[1])
                c["bumpless"] = not c["bumpless"]
                trial.append(c)
                res = sorted(pool.map(evaluate, trial), key=lambda e: objective(e[0], e[2]))
                n_runs += 3 * len(trial)
                if objective(res[0][0], res[0][2]) < objective(best[0], best[2]) - 1e-4:
                    best, improved = res[0], True
                obj = objective(best[0], best[2])
                print(f"round {rnd} step {step:g}: distance {best[0]:.4f}, objective {obj:.4f}",
                      flush=True)  # fmt: skip
                if args.out:  # the best so far, after every pass
                    _write(args.out, best, n_runs, time.perf_counter() - t0)
            step /= 3.0
    report = _write(args.out, best, n_runs, time.perf_counter() - t0)
    print(json.dumps(report, indent=1))


def _write(path: str | None, best: Any, n_runs: int, wall: float) -> dict[str, Any]:
    report = {"distance": best[0], "objective": objective(best[0], best[2]), "params": best[1],
              "table1": best[2], "runs": n_runs, "wall_s": wall}  # fmt: skip
    if path:
        with open(path, "w", encoding="utf-8") as f:
            json.dump(report, f, indent=1)
    return report


if __name__ == "__main__":
    main()
