"""Benchmark of the closed-loop simulator (issue 3 targets), side by side in one process.

Measures, on this machine:

* one 50-s paper run (τ_s = 0.01 s, RK4 with 5 substeps) per method, warm: median, mean, std, p99,
  worst, and the real-time factor;
* the same model as a straightforward NumPy-per-step loop written below (`run_numpy_baseline`: one
  Python iteration per sample, small arrays, the same equations of spec §1-6), over a few seconds of
  simulated time scaled up to 50 s — the speed-up of the compiled loop, plus the largest difference
  between the two logs (they implement the same equations);
* Table 1 in-process (three 50-s runs + metrics) and ``velscale table1`` end to end (a subprocess,
  print only);
* the JIT: cold (first call in a fresh process with an empty, temporary ``NUMBA_CACHE_DIR``) and warm
  from the on-disk cache (a second fresh process with the same cache folder);
* peak traced memory (tracemalloc) of one 50-s run.

Usage: ``python benchmarks/bench_simulation.py [--quick]`` (``--quick``: CI smoke, fewer repeats, no
cold-JIT subprocess). Timings only; nothing here gates CI.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from typing import Any

import numba
import numpy as np

import velscale
from velscale.sim import paper_simulation, simulate

# ------------------------------------------------------------------------------------------------
# The NumPy-per-step baseline: the "obvious" implementation of the same closed loop (spec §3).
# ------------------------------------------------------------------------------------------------


def _R(phi: float, th: float, psi: float) -> np.ndarray:
    cf, sf, ct, st, cp, sp = (
        math.cos(phi), math.sin(phi), math.cos(th), math.sin(th), math.cos(psi), math.sin(psi),
    )  # fmt: skip
    return np.array(
        [
            [cp * ct, cp * sf * st - cf * sp, cp * cf * st + sf * sp],
            [sp * ct, sp * sf * st + cf * cp, sp * cf * st - sf * cp],
            [-st, sf * ct, cf * ct],
        ]
    )


def _T(phi: float, th: float) -> np.ndarray:
    cf, sf, ct, tt = math.cos(phi), math.sin(phi), math.cos(th), math.tan(th)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def _Tinv(phi: float, th: float) -> np.ndarray:
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def _J(eta: np.ndarray) -> np.ndarray:
    J = np.zeros((6, 6))
    J[:3, :3] = _R(eta[3], eta[4], eta[5])
    J[3:, 3:] = _T(eta[3], eta[4])
    return J


def _Jinv(eta: np.ndarray) -> np.ndarray:
    J = np.zeros((6, 6))
    J[:3, :3] = _R(eta[3], eta[4], eta[5]).T
    J[3:, 3:] = _Tinv(eta[3], eta[4])
    return J


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class _Plant:
    def __init__(self, body: Any) -> None:
        self.M = np.array(body.M)
        self.M_inv = np.array(body.M_inv)
        self.S = np.array(body.S_act)
        self.d_l = np.array(body.d_l)
        self.d_q = np.array(body.d_q)
        self.W, self.B_f, self.BG = float(body.W), float(body.B_f), float(body.BG)

    def rhs(self, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray, dist: np.ndarray):  # type: ignore[no-untyped-def]
        M = self.M
        a1 = M[:3, :3] @ nu[:3] + M[:3, 3:] @ nu[3:]
        a2 = M[3:, :3] @ nu[:3] + M[3:, 3:] @ nu[3:]
        C = np.zeros((6, 6))
        C[:3, 3:] = -_skew(a1)
        C[3:, :3] = -_skew(a1)
        C[3:, 3:] = -_skew(a2)
        D = self.d_l + self.d_q * np.abs(nu)
        ct, st, cf, sf = math.cos(eta[4]), math.sin(eta[4]), math.cos(eta[3]), math.sin(eta[3])
        dW = self.W - self.B_f
        g = np.array(
            [dW * st, -dW * ct * sf, -dW * ct * cf, self.BG * self.B_f * ct * sf,
             self.BG * self.B_f * st, 0.0]
        )  # fmt: skip
        dnu = self.M_inv @ (self.S @ tau + dist - C @ nu - D * nu - g)
        return _J(eta) @ nu, dnu

    def step(self, eta, nu, tau, dist, dt, n_sub):  # type: ignore[no-untyped-def]
        h = dt / n_sub
        for _ in range(n_sub):
            k1e, k1n = self.rhs(eta, nu, tau, dist)
            k2e, k2n = self.rhs(eta + 0.5 * h * k1e, nu + 0.5 * h * k1n, tau, dist)
            k3e, k3n = self.rhs(eta + 0.5 * h * k2e, nu + 0.5 * h * k2n, tau, dist)
            k4e, k4n = self.rhs(eta + h * k3e, nu + h * k3n, tau, dist)
            eta = eta + h / 6 * (k1e + 2 * k2e + 2 * k3e + k4e)
            nu = nu + h / 6 * (k1n + 2 * k2n + 2 * k3n + k4n)
        return eta, nu


def _scale(method: str, c, prev, nu_max, a_max, dt):  # type: ignore[no-untyped-def]
    if method == "saturation":
        return np.clip(c, -nu_max, nu_max)
    if method == "none":
        return c.copy()
    s_v = 1.0 / max(1.0, float(np.max(np.abs(c) / nu_max)))
    cs = s_v * c
    d = a_max * dt
    if method == "I":
        delta = cs - prev
        s_a = 1.0 / max(1.0, float(np.max(np.abs(delta) / d)))
        return np.clip(prev + s_a * delta, -nu_max, nu_max)
    lo = np.maximum(-nu_max, prev - d)
    hi = np.minimum(nu_max, prev + d)
    return np.clip(cs, lo, hi)


def run_numpy_baseline(
    body: Any,
    *,
    method: str,
    t: np.ndarray,
    p_d: np.ndarray,
    dp_d: np.ndarray,
    ddp_d: np.ndarray,
    eta0: np.ndarray,
    nu0: np.ndarray,
    nu_max: np.ndarray,
    a_max: np.ndarray,
    k_p: float,
    k_a: float,
    k_phi: float,
    omega_c: float,
    omega_o: float,
    t_start: float,
    sigma: int = 1,
    n_sub: int = 5,
    mass_scale: float = 1.0,
    tau_dist: np.ndarray | None = None,
    theta_max: float = 1.3,
) -> dict[str, np.ndarray]:
    """Run the cascade of spec §3 on the sample times `t`; returns time-major logs (eta, nubar_s, tau)."""
    plant = _Plant(body)
    Bhat = np.diag(1.0 / (mass_scale * np.diag(plant.M))) @ plant.S
    Bpinv = np.linalg.pinv(Bhat)
    dist = np.zeros(6) if tau_dist is None else np.asarray(tau_dist, dtype=float)
    n = t.size
    log_eta = np.empty((n, 6))
    log_nus = np.empty((n, 4))
    log_nuc = np.empty((n, 4))
    log_tau = np.empty((n, 6))
    eta, nu = np.array(eta0, dtype=float), np.array(nu0, dtype=float)
    z1, z2, z3 = np.zeros(6), np.zeros(6), np.zeros(6)
    eta_v = eta.copy()
    nus = np.zeros(6)  # ν_s held over the last interval
    b_prev = np.zeros(6)
    xi_prev = np.zeros(6)
    eta_prev = eta.copy()
    psi_a = theta_a = 0.0
    s = float(sigma)
    w1, w2, w3 = 3 * omega_o, 3 * omega_o**2, omega_o**3
    for k in range(n):
        tk = t[k]
        if k > 0:  # spec §3 step 7 for the interval just finished
            dt = tk - t[k - 1]
            e = xi_prev - z1
            z1 = z1 + dt * (z2 + w1 * e)
            z2 = z2 + dt * (z3 - b_prev + w2 * e)
            z3 = z3 + dt * (w3 * e)
            eta_v = eta_v + dt * (_J(eta_prev) @ nus)
        else:
            dt = t[1] - t[0]
        eta_m = eta.copy()
        xi = eta_v - eta_m
        Jinv = _Jinv(eta_m)
        nu_hat = nus - Jinv @ z2
        # VFO (spec §4)
        R = _R(eta_m[3], eta_m[4], eta_m[5])
        e_p = p_d[k] - eta_m[:3]
        h = k_p * e_p + dp_d[k]
        dh = k_p * (dp_d[k] - R @ nu_hat[:3]) + ddp_d[k]
        rho = math.hypot(h[0], h[1])
        hn = float(np.linalg.norm(h))
        if k == 0:
            psi_a = math.atan2(s * h[1], s * h[0])
            psi_a += 2 * math.pi * round((eta_m[5] - psi_a) / (2 * math.pi))
            theta_a = 0.0
        dpsi_a = dtheta_a = 0.0
        if hn >= 1e-6:
            if rho >= 1e-6 + 1e-3 * hn:
                new = math.atan2(s * h[1], s * h[0])
                inc = (new - psi_a + math.pi) % (2 * math.pi) - math.pi
                psi_a += inc
                dpsi_a = (dh[1] * h[0] - h[1] * dh[0]) / rho**2
                drho = (h[0] * dh[0] + h[1] * dh[1]) / rho
            else:
                drho = 0.0
            theta_a = math.atan2(-s * h[2], rho)
            dtheta_a = -s * (dh[2] * rho - h[2] * drho) / (rho**2 + h[2] ** 2)
            if abs(theta_a) > theta_max:
                theta_a = math.copysign(theta_max, theta_a)
                dtheta_a = 0.0
        x_b = R[:, 0]
        u_c = float(h @ x_b)
        rates = np.array(
            [k_phi * (0.0 - eta_m[3]), k_a * (theta_a - eta_m[4]) + dtheta_a,
             k_a * (psi_a - eta_m[5]) + dpsi_a]
        )  # fmt: skip
        pqr = _Tinv(eta_m[3], eta_m[4]) @ rates
        nubar_c = np.array([u_c, pqr[0], pqr[1], pqr[2]])
        if tk < t_start - 1e-12:
            nubar_s = np.zeros(4)
            tau = np.zeros(6)
        else:
            nubar_s = _scale(method, nubar_c, nus[[0, 3, 4, 5]], nu_max, a_max, dt)
            tau = Bpinv @ (Jinv @ (omega_c * z2 + z3))
        nus = np.array([nubar_s[0], 0.0, 0.0, nubar_s[1], nubar_s[2], nubar_s[3]])
        b_prev = _J(eta_m) @ (Bhat @ tau)
        xi_prev = xi
        eta_prev = eta_m
        log_eta[k], log_nus[k], log_nuc[k], log_tau[k] = eta, nubar_s, nubar_c, tau
        if k < n - 1:
            eta, nu = plant.step(eta, nu, tau, dist, t[k + 1] - tk, n_sub)
    return {"eta": log_eta, "nubar_s": log_nus, "nubar_c": log_nuc, "tau": log_tau}


def baseline_for(scenario: Any, t_end: float) -> tuple[dict[str, np.ndarray], np.ndarray, float]:
    """Run the NumPy baseline for `scenario` up to `t_end`; returns (logs, t, wall seconds)."""
    sc = scenario
    t = np.arange(round(t_end / sc.dt) + 1) * sc.dt
    ref = sc.trajectory(t)
    v, a = sc.vfo_gains, sc.adr_gains
    t0 = time.perf_counter()
    logs = run_numpy_baseline(
        sc.vehicle, method=sc.method, t=t, p_d=ref.p, dp_d=ref.dp, ddp_d=ref.ddp, eta0=sc.eta0,
        nu0=sc.nu0, nu_max=np.array(sc.limits.nu_max), a_max=np.array(sc.limits.a_max),
        k_p=v.k_p, k_a=v.k_a, k_phi=v.k_phi, omega_c=a.omega_c, omega_o=a.omega_o,
        t_start=sc.t_start, sigma=sc.sigma, n_sub=sc.n_sub, mass_scale=sc.nominal_mass_scale,
        tau_dist=np.array(sc.tau_dist), theta_max=v.theta_max,
    )  # fmt: skip
    return logs, t, time.perf_counter() - t0


# ------------------------------------------------------------------------------------------------
# Measurements
# ------------------------------------------------------------------------------------------------
def _stats(xs: list[float]) -> dict[str, float]:
    a = np.asarray(xs)
    return {
        "median": float(np.median(a)),
        "mean": float(a.mean()),
        "std": float(a.std(ddof=1)) if a.size > 1 else 0.0,
        "p99": float(np.percentile(a, 99)),
        "worst": float(a.max()),
        "n": float(a.size),
    }


def _time_runs(method: str, repeats: int) -> dict[str, float]:
    sc = paper_simulation(method)
    simulate(sc)  # warm (the compile is cached on disk; this loads it and fills the dispatcher)
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate(sc)
        walls.append(time.perf_counter() - t0)
    return _stats(walls)


_JIT_SNIPPET = (
    "import time; t0 = time.perf_counter(); "
    "from velscale.sim import paper_simulation, simulate; t1 = time.perf_counter(); "
    "simulate(paper_simulation('I', t_end=1.0, t_start=0.5)); t2 = time.perf_counter(); "
    "simulate(paper_simulation('I')); t3 = time.perf_counter(); "
    "print(t1 - t0, t2 - t1, t3 - t2)"
)


def _fresh_process(cache_dir: str) -> tuple[float, float, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", _JIT_SNIPPET], env=env, capture_output=True, text=True, check=True
    )
    a, b, c = (float(x) for x in out.stdout.split())
    return a, b, c


def _table1_end_to_end(repeats: int, *, figures: bool) -> list[float]:
    exe = os.path.join(os.path.dirname(sys.executable), "velscale")
    cmd = [exe, "table1"] if os.path.exists(exe) else [sys.executable, "-m", "velscale", "table1"]
    walls = []
    with tempfile.TemporaryDirectory(prefix="velscale-table1-") as out:
        extra = ["--out", out] if figures else []
        env = dict(os.environ, MPLBACKEND="Agg")
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run(cmd + extra, capture_output=True, check=True, env=env)
            walls.append(time.perf_counter() - t0)
    return walls


def _memory_50s() -> tuple[float, float]:
    sc = paper_simulation("I")
    simulate(sc)
    tracemalloc.start()
    r = simulate(sc)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    logs = sum(getattr(r, name).nbytes for name in ("t", "dt", "eta", "nu", "eta_meas", "eta_d",
               "nubar_c", "nubar_s", "tau", "nu_hat", "s_v", "s_a", "amp_mask", "rate_mask"))  # fmt: skip
    return peak / 2**20, logs / 2**20


def _ok(flag: bool) -> str:
    return "meets" if flag else "MISSES"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="CI smoke: fewer repeats, no cold JIT")
    args = parser.parse_args(argv)
    repeats = 3 if args.quick else 15
    base_t = 6.0 if args.quick else 10.0

    print("# velscale simulation benchmark")
    print(f"- machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} CPUs, "
          f"{platform.system()} {platform.release()}")  # fmt: skip
    print(f"- python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
          f"velscale {velscale.__version__}; backend: Numba nopython, cache=True")  # fmt: skip
    print()

    # -- JIT cold vs warm (fresh processes, temporary cache folder)
    if not args.quick:
        with tempfile.TemporaryDirectory(prefix="velscale-numba-") as cache:
            imp_c, first_c, run_c = _fresh_process(cache)
            imp_w, first_w, run_w = _fresh_process(cache)
        print("## JIT (fresh process, empty temporary NUMBA_CACHE_DIR, then the same cache again)")
        print("| | import (s) | first 1-s run (s) | then one 50-s run (s) |")
        print("|---|---|---|---|")
        print(f"| cold (compile) | {imp_c:.2f} | {first_c:.2f} | {run_c:.3f} |")
        print(f"| warm (on-disk cache) | {imp_w:.2f} | {first_w:.2f} | {run_w:.3f} |")
        print(f"target: compile cached on disk, cold ≤ 15 s → {_ok(first_c <= 15.0)} "
              f"({first_c:.1f} s)")  # fmt: skip
        print()

    # -- one 50-s run per method
    print(f"## One 50-s paper run (5001 samples, RK4 × 5), warm, {repeats} repeats")
    print(
        "| method | median (ms) | mean (ms) | std (ms) | p99 (ms) | worst (ms) | real-time factor |"
    )
    print("|---|---|---|---|---|---|---|")
    per_method = {}
    for method in ("I", "II", "saturation"):
        s = _time_runs(method, repeats)
        per_method[method] = s
        print(f"| {method} | {1e3 * s['median']:.1f} | {1e3 * s['mean']:.1f} | {1e3 * s['std']:.2f} "
              f"| {1e3 * s['p99']:.1f} | {1e3 * s['worst']:.1f} | {50.0 / s['median']:.0f}× |")  # fmt: skip
    med_i = per_method["I"]["median"]
    print(f"target: ≤ 0.25 s (≥ 200× real time) → {_ok(med_i <= 0.25)}")
    print()

    # -- NumPy baseline, same process
    sc = paper_simulation("I")
    logs, t_b, wall_b = baseline_for(sc, base_t)
    per_sample = wall_b / t_b.size
    est_50 = per_sample * sc.n_samples_nominal
    fast = simulate(sc.replace(t_end=base_t))
    d_eta = float(np.abs(fast.eta - logs["eta"]).max())
    d_tau = float(np.abs(fast.tau - logs["tau"]).max())
    speedup = est_50 / med_i
    print(
        f"## NumPy-per-step baseline (the same model, written in this file), {base_t:g} s simulated"
    )
    print("| loop | per sample (µs) | 50-s run (s) | speed-up |")
    print("|---|---|---|---|")
    print(
        f"| NumPy per step | {1e6 * per_sample:.0f} | {est_50:.2f} (scaled from {base_t:g} s) | 1× |"
    )
    print(f"| compiled (velscale) | {1e6 * med_i / sc.n_samples_nominal:.1f} | {med_i:.3f} "
          f"| {speedup:.0f}× |")  # fmt: skip
    print(f"agreement over {base_t:g} s: max|Δη| = {d_eta:.2e}, max|Δτ| = {d_tau:.2e}")
    print(f"target: ≥ 20× faster than the baseline → {_ok(speedup >= 20.0)}")
    print()

    # -- Table 1
    t0 = time.perf_counter()
    runs = {m: simulate(paper_simulation(m)) for m in ("I", "II", "saturation")}
    for r in runs.values():
        r.metrics(5, 50)
        r.metrics(30, 50)
    t_tab = time.perf_counter() - t0
    n_e2e = 1 if args.quick else 3
    e2e = _table1_end_to_end(n_e2e, figures=False)
    e2e_fig = _table1_end_to_end(n_e2e, figures=True)
    print("## Table 1")
    print(f"- in-process (3 runs + metrics): {t_tab:.3f} s")
    for label, ws in (("print only", e2e), ("--out DIR, with the two figures", e2e_fig)):
        print(f"- `velscale table1` end to end (fresh process, {label}): median "
              f"{statistics.median(ws):.2f} s over {len(ws)} (all: {', '.join(f'{w:.2f}' for w in ws)})")  # fmt: skip
    worst = max(statistics.median(e2e), statistics.median(e2e_fig))
    print(f"target: ≤ 3 s → {_ok(worst <= 3.0)}")
    print()

    # -- memory
    peak, logs_mb = _memory_50s()
    print("## Memory of one 50-s run")
    print(f"- tracemalloc peak: {peak:.1f} MB (logs themselves: {logs_mb:.1f} MB, preallocated)")
    print(f"target: ≤ 50 MB → {_ok(peak <= 50.0)}")
    if math.isnan(peak):
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
