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
reports the achieved rate, the jitter of the release period and every overrun. Both are library
functions (`velscale.sim.airship_loop.measure_table3`, `velscale.sim.airship_loop.run_loop`); these
commands parse, print and write.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from velscale.cli import _slow_zone
from velscale.cli._args import out_dir
from velscale.cli._compare import compare_to_method_one, format_comparison, start_memory
from velscale.cli.simulation_cmds import _run, _write_json
from velscale.errors import ValidationError

EXPERIMENT_METHODS = ("I", "II", "saturation", "I-jerk")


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
def format_table3(data: dict[str, Any]) -> str:
    """Markdown: our f and σ beside the paper's Table 3."""
    from velscale.sim.airship_loop import PAPER_TABLE3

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
    from velscale.sim.airship_loop import measure_table3, table3_json

    timings = measure_table3(args.iterations)
    data = table3_json(timings)
    if args.out is not None:
        _write_json(Path(args.out) / "table3.json", data)
    if args.json:
        print(json.dumps({"methods": data["methods"], "ratio_to_I": data["ratio_to_I"]}, indent=2))
    else:
        print(format_table3(data))
    return 0


def _cmd_loop(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from velscale.sim.airship_loop import run_loop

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
