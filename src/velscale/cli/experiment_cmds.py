"""CLI commands of the airship experiment (paper §5): ``experiment``, ``table3`` and ``loop``.

``experiment`` runs the airship scenario of `velscale.sim.paper_experiment` (eq. 32, underactuated
AIRSHIP, motion-capture noise and sampling jitter unless ``--no-noise``) and writes, under
``--out DIR``: ``experiment_<method>.npz``, a Fig. 6-like ``experiment_<method>.png`` and
``experiment.json`` with, per method, the features of `velscale.analysis.experiment_summary` (ramp
slope of u_s, time at ν_1m, max |Δν_is/τ_s| per axis, high-frequency RMS of ν_s and τ, max |τ_u|) and
J_p, J_o, J_τ over [T_start, t_end]. ``--compare`` runs I, II, saturation and the jerk-limited "I-jerk"
(issue 11; j_max = ω_c a_max, `velscale.sim.paper.paper_limits`), adds one comparison figure and a
table of each law against method I (`velscale.cli._compare`): J_p and the high-frequency RMS of τ
and of the commanded rates.

``table3`` measures the achievable control-loop frequency (paper Table 3): the whole controller step
(VFO + scaling + ADR, `velscale.control.CascadeController.step`) back to back on one vehicle, the
plant advanced between steps but not timed, for method I, method II in closed form and method II
through the DAQP QP solver (`velscale.scaling.scale_method_two_qp`, extra ``qp``).

``loop`` runs the controller in real (wall-clock) time at a fixed rate against the simulated plant and
reports the achieved rate, the jitter of the release period and every overrun.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from velscale.cli import _slow_zone
from velscale.cli._args import out_dir
from velscale.cli._compare import compare_to_method_one, format_comparison, start_memory
from velscale.cli.simulation_cmds import _run, _write_json
from velscale.errors import DivergenceError, ValidationError
from velscale.realtime import LoopReport, StepTiming, run_fixed_rate, time_interleaved

#: The paper's Table 3: loop frequency f (Hz) and std of the sampling time σ_s (s).
PAPER_TABLE3: dict[str, dict[str, float]] = {
    "I": {"f_hz": 164.52, "sigma_s": 0.0003},
    "II": {"f_hz": 84.57, "sigma_s": 0.0023},
}
EXPERIMENT_METHODS = ("I", "II", "saturation", "I-jerk")
#: Table 3's variants. "I-blocks" is method I through the same composition of the public blocks as
#: "II-qp" (a hooked scaler, `CascadeController.step(scaler=...)`), so II-qp / I-blocks is the cost of
#: the QP alone; I and II run the compiled sample.
TABLE3_VARIANTS = ("I", "II", "I-blocks", "II-qp")


def register(subparsers: Any) -> None:
    """Add the ``experiment``, ``table3`` and ``loop`` subcommands."""
    p = subparsers.add_parser(
        "experiment",
        help="the airship experiment (paper §5, Fig. 6) in simulation",
        description=(
            "Run the underactuated airship on the eq. 32 trajectory with motion-capture noise and "
            "sampling jitter; write the result, a Fig. 6-like figure and a JSON summary (ramp slope, "
            "time at the speed limit, max velocity rates, noise RMS, J_p/J_o/J_tau, max |tau_u|)."
        ),
    )
    p.add_argument("--method", default="I", help="scaling method: I, II, saturation, none, I-jerk")
    p.add_argument(
        "--compare",
        action="store_true",
        help="run I, II, saturation and I-jerk, write one comparison figure and a table against I",
    )
    p.add_argument("--out", type=out_dir, required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--no-noise", action="store_true", help="switch measurement noise and sampling jitter off"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the noise and jitter (default 0)")
    p.add_argument("--t-end", type=float, default=None, metavar="S", help="horizon override, s")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.set_defaults(func=_cmd_experiment)
    _slow_zone.add_arguments(p)  # --slow-zone, --resume-bound and its dispatch (issue 8 item 8)

    q = subparsers.add_parser(
        "table3",
        help="achievable control-loop frequency per method (paper Table 3)",
        description=(
            "Time the whole controller step (VFO + scaling + ADR) of the airship scenario back to "
            "back for method I, method II (closed form) and method II through DAQP; the simulated "
            "plant is advanced between steps and not timed. Prints f [Hz] and sigma [s] beside the "
            "paper's Table 3."
        ),
    )
    q.add_argument(
        "--iterations",
        type=int,
        default=20000,
        metavar="N",
        help="timed steps per method (default 20000)",
    )
    q.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    q.add_argument(
        "--out", type=out_dir, default=None, metavar="DIR", help="also write table3.json"
    )
    q.set_defaults(func=_cmd_table3)

    r = subparsers.add_parser(
        "loop",
        help="run the controller in wall-clock real time at a fixed rate (pre-flight check)",
        description=(
            "Run the airship controller at --rate Hz for --duration s of wall-clock time against the "
            "simulated plant, passing the measured sampling interval to the scaler (eq. 13). Reports "
            "the achieved rate, the jitter (std of the release period), step times and overruns; "
            "exits with status 3 when any step overran its period."
        ),
    )
    r.add_argument("--rate", type=float, default=165.0, help="loop frequency, Hz (default 165)")
    r.add_argument("--duration", type=float, default=20.0, help="wall-clock duration, s")
    r.add_argument(
        "--method", default="I", help="scaling method: I, II, I-blocks, II-qp, saturation, none"
    )
    r.add_argument("--no-noise", action="store_true", help="switch measurement noise off")
    r.add_argument("--seed", type=int, default=0, help="seed of the measurement noise")
    r.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    r.set_defaults(func=_cmd_loop)


# ---------------------------------------------------------------------------- experiment
def experiment_record(result: Any, wall_s: float) -> dict[str, Any]:
    """The JSON summary of one experiment run: Fig. 6 features and J_p, J_o, J_τ over [T_start, end]."""
    from velscale.analysis import experiment_summary

    sc = result.scenario
    feats = experiment_summary(
        result.t,
        result.nubar_s,
        result.tau,
        nu_max=sc.limits.nu_max,
        a_max=sc.limits.a_max,
        t_start=sc.t_start,
        start_memory=start_memory(result),
    )
    m = result.metrics(sc.t_start, float(result.t[-1]))
    rec: dict[str, Any] = feats.to_dict()
    rec.update(
        {
            "J_p": m.J_p,
            "J_o": m.J_o,
            "J_tau": m.J_tau,
            "window_s": [m.T1, m.T2],
            "tau_peak": result.tau_peak,
            "wall_s": wall_s,
        }
    )
    return rec


def _cmd_experiment(args: argparse.Namespace) -> int:
    from velscale.plots.sim import plot_comparison, plot_run
    from velscale.sim import paper_experiment

    methods = EXPERIMENT_METHODS if args.compare else (args.method,)
    scenarios = []
    for method in methods:  # build and check every scenario before anything is written
        sc = paper_experiment(method, noise=not args.no_noise, seed=args.seed)
        if args.t_end is not None:
            if args.t_end < sc.t_start + 3 * sc.dt:
                raise ValidationError(
                    f"--t-end = {args.t_end} s must exceed T_start = {sc.t_start} s by at least "
                    f"3 samples ({3 * sc.dt:g} s): the experiment features need an active phase"
                )
            sc = sc.replace(t_end=args.t_end)
        scenarios.append(sc)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    summary: dict[str, Any] = {
        "scenario": "paper-experiment",
        "noise": not args.no_noise,
        "seed": args.seed,
        "methods": {},
    }
    results: dict[str, Any] = {}
    for sc in scenarios:
        result, wall = _run(sc, f"experiment ({sc.method})")
        results[sc.method] = result
        result.save(out / f"experiment_{sc.method}.npz")
        plot_run(
            result,
            out / f"experiment_{sc.method}.png",
            title=f"airship experiment (simulated), method {sc.method}",
        )
        summary["methods"][sc.method] = experiment_record(result, wall)
    if args.compare:
        plot_comparison(
            results,
            out / "experiment_comparison.png",
            title="Airship experiment (simulated): scaling methods compared",
        )
        memories = {name: start_memory(r) for name, r in results.items()}
        summary["against_I"] = compare_to_method_one(results, memories)
    _write_json(out / "experiment.json", summary)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_experiment(summary))
        if summary.get("against_I"):
            print(format_comparison(summary["against_I"]))
        print(f"written to {out}/")
    return 0


def format_experiment(summary: dict[str, Any]) -> str:
    """A markdown table of the per-method experiment features."""
    lines = [
        "Airship experiment (paper §5) in simulation"
        + (" with noise and jitter" if summary["noise"] else " without noise"),
        "| method | ramp slope u_s [m/s²] | time at ν_1m [s] | max rate Δν/τ_s u,p,q,r | "
        "rate violations | HF RMS ν_s q,r [rad/s] | J_p | J_o | J_τ | max τ_u [N] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in summary["methods"].items():
        mr = ", ".join(f"{v:.3g}" for v in r["max_rate"].values())
        viol = ", ".join(str(v) for v in r["rate_violations"].values())
        hf = f"{r['hf_rms_nu_s']['q']:.2e}, {r['hf_rms_nu_s']['r']:.2e}"
        slope = "step (no ramp)" if r["ramp_slope"] != r["ramp_slope"] else f"{r['ramp_slope']:.4f}"
        lines.append(
            f"| {name} | {slope} | {r['time_at_limit']:.2f} | {mr} | {viol} | {hf} | "
            f"{r['J_p']:.4f} | {r['J_o']:.4f} | {r['J_tau']:.4f} | {r['max_abs_tau_u']:.3f} |"
        )
    return "\n".join(lines)


# ---------------------------------------------------------------------------- table3 and loop
class _Bench:
    """One airship controller and plant: ``control(t)`` is the timed part, ``advance(dt)`` is not.

    The plant is the scenario's vehicle, `velscale.sim.stepping.Plant` (the simulator's RK4 kernel,
    τ held over each interval, spec §3 step 6); the controller (`CascadeController.step`, with the
    QP through the composition of the blocks) sees η plus motion-capture noise.
    """

    def __init__(self, variant: str, *, noise: bool = True, seed: int = 0) -> None:
        from velscale.scaling import canonical_method
        from velscale.sim import controller_for, paper_experiment
        from velscale.sim.stepping import Plant

        key = variant.strip().lower() if isinstance(variant, str) else ""
        use_qp = key in ("ii-qp", "qp")
        use_blocks = key == "i-blocks"
        try:
            base = "II" if use_qp else "I" if use_blocks else canonical_method(variant)
        except ValidationError:
            raise ValidationError(
                f"method = {variant!r} must be one of I, II, I-blocks, II-qp, saturation, none"
            ) from None
        sc = paper_experiment(base, noise=noise, seed=seed)
        self.scenario = sc
        self.ctrl = controller_for(sc)
        self.scaler = None
        if use_blocks:
            from velscale.scaling import scale_method_one

            lim = sc.limits

            def method_one(nubar_c: Any, prev: Any, dt: float) -> Any:
                return scale_method_one(nubar_c, prev, lim, dt)

            self.scaler = method_one
        if use_qp:
            from velscale.scaling import scale_method_two_qp

            limits = sc.limits

            def qp(nubar_c: Any, prev: Any, dt: float) -> Any:
                return scale_method_two_qp(nubar_c, prev, limits, dt)

            # fail now, with a clear message, if DAQP is missing
            qp(np.zeros(4), np.zeros(4), sc.dt)
            self.scaler = qp
        self.rng = np.random.default_rng(seed)
        self.noise_std = np.r_[np.full(3, sc.noise.position_std), np.full(3, sc.noise.angle_std)]
        self.plant = Plant(sc.vehicle, sc.eta0, sc.nu0, sc.n_sub)
        self.tau = np.zeros(6)
        self.tau_dist = np.ascontiguousarray(np.broadcast_to(sc.tau_dist, (6,)), dtype=np.float64)
        self.t = 0.0
        self.t_prev = 0.0
        self._traj = sc.trajectory
        self.log_t: list[float] = []
        self.log_ep: list[float] = []

    def reference(self, t: float) -> tuple[Any, Any, Any]:
        ref = self._traj(t)
        return ref.p[0], ref.dp[0], ref.ddp[0]

    def measure(self) -> Any:
        return self.plant.eta + self.noise_std * self.rng.standard_normal(6)

    def control(self, t: float, eta_m: Any, ref: tuple[Any, Any, Any]) -> None:
        step = self.ctrl.step(t, eta_m, *ref, scaler=self.scaler)
        self.tau[:] = step.tau

    def advance(self, dt: float) -> None:
        p = self.plant
        p.advance(self.tau, self.tau_dist, dt)  # |θ| at the guard: the controller raises
        self.t += dt
        if not (np.isfinite(p.eta).all() and np.isfinite(p.nu).all()):
            raise DivergenceError(
                f"the simulated plant diverged at t = {self.t:.4f} s: eta = {p.eta.tolist()}, "
                f"nu = {p.nu.tolist()}",
                t=self.t,
            )


def prepare_variant(
    variant: str, iterations: int
) -> tuple[Callable[[int], None], Callable[[int], None]]:
    """A controller of one variant run past the dormant phase: its timed ``step(k)`` and untimed
    ``between(k)`` (plant advanced by τ_s, new noisy measurement), for k = 0 … iterations−1.

    References and noisy measurements are prepared outside the timed region.
    """
    b = _Bench(variant)
    dt = b.scenario.dt
    # start timing after the dormant phase (T_start) so that every timed step does the full work
    warm = int(np.ceil(b.scenario.t_start / dt)) + 10
    t_grid = np.arange(1, warm + iterations + 1) * dt
    ref = b.scenario.trajectory(t_grid)
    meas = [b.measure()]

    def step(k: int) -> None:
        j = k + warm
        b.control(float(t_grid[j]), meas[0], (ref.p[j], ref.dp[j], ref.ddp[j]))

    def between(k: int) -> None:
        b.advance(dt)
        meas[0] = b.measure()

    for k in range(-warm, 0):
        step(k)
        between(k)
    return step, between


def measure_table3(
    iterations: int, *, variants: tuple[str, ...] = TABLE3_VARIANTS, block: int = 500
) -> dict[str, StepTiming]:
    """Time `iterations` controller steps per variant, the variants taken in turn in blocks."""
    if iterations < 100:
        raise ValidationError(f"iterations = {iterations} must be >= 100")
    from velscale._memory import check_fits  # time grid, references, timings: ~100 B per step

    check_fits(
        100.0 * iterations * len(variants),
        f"table3 ({iterations} iterations per method)",
        hint="lower --iterations",
    )
    contenders = {v: prepare_variant(v, iterations) for v in variants}
    return time_interleaved(contenders, iterations, block=block)


def table3_json(timings: dict[str, StepTiming]) -> dict[str, Any]:
    """``{"methods": {variant: {"f_hz", "sigma_s", ...}}}`` plus the paper's values."""
    methods = {
        k: {
            "f_hz": v.f_hz,
            "sigma_s": v.std_s,
            "mean_s": v.mean_s,
            "median_s": v.median_s,
            "p99_s": v.p99_s,
            "max_s": v.max_s,
            "n": v.n,
        }
        for k, v in timings.items()
    }
    ratios = {}
    if "I" in timings:
        for k, v in timings.items():
            ratios[k] = v.f_hz / timings["I"].f_hz
    return {"methods": methods, "ratio_to_I": ratios, "paper": PAPER_TABLE3}


def format_table3(data: dict[str, Any]) -> str:
    """Markdown: our f and σ beside the paper's Table 3."""
    lines = [
        "Table 3 (paper §5): achievable control-loop frequency, velscale vs the paper",
        "| method | f [Hz] | σ [s] | f / f(I) | paper f [Hz] | paper σ [s] |",
        "|---|---|---|---|---|---|",
    ]
    for k, v in data["methods"].items():
        paper = PAPER_TABLE3.get({"II-qp": "II", "I-blocks": "I"}.get(k, k))
        pf = f"{paper['f_hz']:.2f}" if paper else "—"
        ps = f"{paper['sigma_s']:.4f}" if paper else "—"
        ratio = data["ratio_to_I"].get(k, float("nan"))
        lines.append(f"| {k} | {v['f_hz']:.0f} | {v['sigma_s']:.2e} | {ratio:.2f} | {pf} | {ps} |")
    lines.append(
        "velscale times the in-process controller step only (the paper's loop included motion "
        "capture and radio). The paper's method II used MATLAB's quadprog, so its row is shown "
        "beside both II (closed form) and II-qp (DAQP). I-blocks and II-qp run through the "
        "composition of the public blocks (a hooked scaler), I and II the compiled sample: "
        "compare II-qp with I-blocks for the cost of the QP."
    )
    return "\n".join(lines)


def _cmd_table3(args: argparse.Namespace) -> int:
    timings = measure_table3(args.iterations)
    data = table3_json(timings)
    if args.out is not None:
        _write_json(Path(args.out) / "table3.json", data)
    if args.json:
        print(json.dumps({"methods": data["methods"], "ratio_to_I": data["ratio_to_I"]}, indent=2))
    else:
        print(format_table3(data))
    return 0


def run_loop(
    variant: str, *, rate: float, duration: float, noise: bool = True, seed: int = 0, **kw: Any
) -> tuple[LoopReport, dict[str, Any]]:
    """Run the airship controller at `rate` Hz for `duration` s against the simulated plant.

    Each release at measured time t advances the plant from the previous release to t with the held
    τ, measures η (with noise), evaluates the reference and runs the controller with that time, so
    the scaler sees the real interval (eq. 13). Extra keywords (``clock``, ``sleep``) go to
    `run_fixed_rate`. Returns the loop report and the tracking result of the run.
    """
    # warm up on a throw-away copy: loading the compiled kernels takes ~0.1 s on the first call,
    # which would otherwise be the first (overrun) step of the real-time run
    w = _Bench(variant, noise=noise, seed=seed)
    for k in range(1, 4):
        w.control(k * w.scenario.dt, w.measure(), w.reference(k * w.scenario.dt))
        w.advance(w.scenario.dt)
    b = _Bench(variant, noise=noise, seed=seed)
    clock = kw.get("clock") or time.perf_counter
    e_p: list[float] = []
    t_log: list[float] = []
    ctrl_s: list[float] = []

    def step(t: float) -> None:
        if t > b.t_prev:
            b.advance(t - b.t_prev)  # the world between two samples (not the controller's cost)
        b.t_prev = t
        ref = b.reference(t)
        eta_m = b.measure()
        c0 = clock()
        b.control(t, eta_m, ref)
        ctrl_s.append(clock() - c0)
        e_p.append(float(np.linalg.norm(ref[0] - b.plant.eta[:3])))
        t_log.append(t)

    report = run_fixed_rate(step, rate=rate, duration=duration, **kw)
    tracking = {
        "simulated_s": t_log[-1] if t_log else 0.0,
        "e_p_final_m": e_p[-1] if e_p else float("nan"),
        "e_p_max_m": max(e_p) if e_p else float("nan"),
        # the controller alone; the loop's step time also holds the simulated plant and reference
        "controller_mean_s": float(np.mean(ctrl_s)) if ctrl_s else float("nan"),
        "controller_max_s": float(np.max(ctrl_s)) if ctrl_s else float("nan"),
    }
    return report, tracking


def _cmd_loop(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    def started() -> None:  # one line before the first tick; nothing during the loop (jitter)
        print(
            f"loop {args.method}: running at {args.rate:g} Hz for {args.duration:g} s of wall-clock "
            "time (Ctrl-C stops it and reports) ...",
            file=sys.stderr,
            flush=True,
        )

    report, tracking = run_loop(
        args.method,
        rate=args.rate,
        duration=args.duration,
        noise=not args.no_noise,
        seed=args.seed,
        on_start=started,
    )
    data = {"method": args.method, **asdict(report), "ok": report.ok, "tracking": tracking}
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print(
            f"loop {args.method} at {report.rate_hz:g} Hz for {report.duration_s:g} s: "
            f"achieved {report.achieved_hz:.2f} Hz, jitter σ = {report.jitter_s * 1e3:.3f} ms, "
            f"max release delay {report.max_release_delay_s * 1e3:.3f} ms, "
            f"controller {tracking['controller_mean_s'] * 1e6:.1f} µs mean "
            f"(max {tracking['controller_max_s'] * 1e6:.1f} µs), step incl. simulated plant "
            f"{report.step_mean_s * 1e6:.1f} µs (max {report.step_max_s * 1e6:.1f} µs), "
            f"overruns {report.overruns} (skipped ticks {report.skipped_ticks}); "
            f"|e_p| {tracking['e_p_max_m']:.3f} m max, {tracking['e_p_final_m']:.3f} m at the end"
        )
    if not report.ok:
        print(
            f"velscale loop: {report.overruns} step(s) overran the {1e3 / report.rate_hz:.3f} "
            "ms period",
            file=sys.stderr,
        )
        return 3
    return 0
