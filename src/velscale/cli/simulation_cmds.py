"""CLI commands of the simulation study: ``velscale simulate`` and ``velscale table1``.

``simulate`` runs one scenario (built in or from TOML) and writes, under ``--out DIR``:
``<name>_<method>.npz`` (the full result), ``<name>_<method>.json`` (summary) and
``<name>_<method>.png`` (a Fig. 4-like overview). ``table1`` runs the paper's §4 study with methods I,
II and saturation, prints Table 1 beside the paper's values with the peak ‖τ‖, and with ``--out DIR``
writes ``table1.json``, ``table1_comparison.png`` and the Fig. 4-like ``table1_method_I.png``.
Nothing is written without ``--out``. The JSON names the windows it used (``"windows"``): [5, 50] and
[30, 50] for the paper's 50 s; a shorter ``--t-end`` (smoke tests) uses those of `table1_windows`,
and the printed table shows them in its header. ``--setup table1-fit`` runs the inferred setup of
`velscale.sim.paper.table1_fit_scenario` instead of spec §9's, with J_o read against the VFO's aim
(``orientation="aim"``); the output says that it is inferred.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

from velscale.cli._args import in_file, out_dir
from velscale.cli._progress import Progress
from velscale.errors import ValidationError

#: The paper's Table 1 (J_p^{5,50}, J_o^{5,50}, J_p^{30,50}, J_o^{30,50}, J_τ^{5,50}).
PAPER_TABLE1: dict[str, dict[str, float]] = {
    "I": {
        "J_p_5_50": 2.1585,
        "J_o_5_50": 0.2221,
        "J_p_30_50": 0.0002,
        "J_o_30_50": 0.0002,
        "J_tau_5_50": 112.2583,
    },
    "II": {
        "J_p_5_50": 2.1201,
        "J_o_5_50": 0.2192,
        "J_p_30_50": 0.0002,
        "J_o_30_50": 0.0002,
        "J_tau_5_50": 116.6499,
    },
    "saturation": {
        "J_p_5_50": 1.6702,
        "J_o_5_50": 0.1043,
        "J_p_30_50": 0.0002,
        "J_o_30_50": 0.0002,
        "J_tau_5_50": 171.7289,
    },
}
TABLE1_METHODS = ("I", "II", "saturation")
TABLE1_KEYS = ("J_p_5_50", "J_o_5_50", "J_p_30_50", "J_o_30_50", "J_tau_5_50")
_SCENARIOS = ("paper-simulation", "paper-experiment")


def register(subparsers: Any) -> None:
    """Add the ``simulate`` and ``table1`` subcommands."""
    p = subparsers.add_parser(
        "simulate",
        help="run one closed-loop simulation and write its result, summary and figure",
        description=(
            "Run the cascade VFO -> velocity scaling -> ADR on the 6-DOF vehicle for one scenario. "
            "Writes DIR/<name>_<method>.npz, .json and a Fig. 4-like .png."
        ),
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--scenario",
        choices=_SCENARIOS,
        default=None,
        help="built-in scenario (default: paper-simulation)",
    )
    src.add_argument(
        "--config", type=in_file, metavar="FILE.toml", help="scenario file (see examples/*.toml)"
    )
    p.add_argument(
        "--method",
        default=None,
        help="scaling method: I, II, saturation, none (default: the scenario's)",
    )
    p.add_argument("--out", type=out_dir, required=True, metavar="DIR", help="output folder")
    p.add_argument("--t-end", type=float, default=None, metavar="S", help="horizon override, s")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.set_defaults(func=_cmd_simulate)

    q = subparsers.add_parser(
        "table1",
        help="reproduce the paper's Table 1 (methods I, II, saturation)",
        description=(
            "Run the paper's simulation study (§4) with methods I, II and saturation and print "
            "Table 1 beside the paper's values, with the peak ||tau||. Files only with --out."
        ),
    )
    q.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    q.add_argument(
        "--out",
        type=out_dir,
        default=None,
        metavar="DIR",
        help="also write table1.json and the figures to DIR",
    )
    q.add_argument(
        "--t-end",
        type=float,
        default=None,
        metavar="S",
        help="horizon override, s (Table 1 needs 50; a shorter run reports the windows "
        "it used, for smoke tests)",
    )
    q.add_argument(
        "--setup",
        choices=("spec", "table1-fit"),
        default="spec",
        help="spec: the settings of controller spec §9 (default); table1-fit: a setup INFERRED by a "
        "search to match Table 1's absolute numbers (tau_s = 1 ms, net weight, J_o read against "
        "the VFO's aim; not stated by the paper; about 10x slower)",
    )
    q.add_argument(
        "--orientation",
        choices=("tangent", "aim"),
        default=None,
        help="reading of e_o in J_o: tangent of eq. 25-27 or the VFO's aim direction of h "
        "(default: tangent for spec, aim for table1-fit)",
    )
    q.set_defaults(func=_cmd_table1)


# ---------------------------------------------------------------------------- helpers
def _run(scenario: Any, label: str) -> tuple[Any, float]:
    """Simulate with a progress line on a terminal; returns (result, wall seconds)."""
    from velscale.sim import simulate

    prog = Progress(label, scenario.n_samples_nominal)
    t0 = time.perf_counter()
    if not prog.enabled:  # chunks of ≈1 s simulated time all the same: a signal acts between them
        return simulate(scenario, progress=lambda done, n: None), time.perf_counter() - t0

    state = {"open": False}

    def report(done: int, n: int) -> None:
        prog.total = max(int(n), 1)  # the jittered grid may differ from the nominal count
        prog.update(done)
        state["open"] = done < n

    try:
        result = simulate(scenario, progress=report)
    except BaseException:
        if state["open"]:  # end the progress line before the error message
            prog.stream.write("\n")
            prog.stream.flush()
        raise
    return result, time.perf_counter() - t0


def _scenario_from_args(args: argparse.Namespace) -> Any:
    from velscale.sim import load_scenario, paper_experiment, paper_simulation

    if args.config is not None:
        sc = load_scenario(args.config)
    elif args.scenario == "paper-experiment":
        sc = paper_experiment()
    else:
        sc = paper_simulation()
    changes: dict[str, Any] = {}
    if args.method is not None:
        changes["method"] = args.method
    if args.t_end is not None:
        changes["t_end"] = args.t_end  # limit changes after a shortened horizon would never act
        changes["limit_schedule"] = tuple(e for e in sc.limit_schedule if e[0] <= args.t_end)
    return sc.replace(**changes) if changes else sc


def _file_stem(*parts: str) -> str:
    """A file-name stem from `parts` joined by '_': only letters, digits, '-', '_', '.', no leading dot.

    `Scenario` already refuses unsafe names; this keeps files inside ``--out`` whatever the name.
    """
    stem = re.sub(r"[^A-Za-z0-9._-]", "_", "_".join(parts)).lstrip(".")
    return stem or "run"


def _write_json(path: Path, data: Any) -> None:
    from velscale.io import atomic_write_text

    atomic_write_text(path, json.dumps(data, indent=2) + "\n")


# ---------------------------------------------------------------------------- simulate
def _cmd_simulate(args: argparse.Namespace) -> int:
    from velscale.errors import DivergenceError

    sc = _scenario_from_args(args)
    out: Path = args.out
    stem = _file_stem(sc.name, sc.method)
    try:
        result, wall = _run(sc, f"simulate {sc.name} ({sc.method})")
    except DivergenceError as exc:
        if exc.partial is not None:
            out.mkdir(parents=True, exist_ok=True)
            exc.partial.save(out / f"{stem}_partial.npz")
            print(
                f"velscale simulate: partial result written to {out / (stem + '_partial.npz')}",
                file=sys.stderr,
            )
        raise
    out.mkdir(parents=True, exist_ok=True)
    files = {"result": out / f"{stem}.npz", "summary": out / f"{stem}.json"}
    result.save(files["result"])
    if not args.no_plot:
        from velscale.plots.sim import plot_run

        files["figure"] = out / f"{stem}.png"
        plot_run(result, files["figure"])
    summary = result.summary()
    summary["wall_s"] = wall
    summary["files"] = {k: str(v) for k, v in files.items()}
    _write_json(files["summary"], summary)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        m = summary.get("metrics", {})
        print(
            f"{sc.name} method {sc.method}: {result.n} samples, {wall:.3f} s wall, "
            f"peak ||tau|| = {result.tau_peak:.4g}"
        )
        for window, vals in m.items():
            print(
                f"  [{window.replace('_', ', ')}] s: J_p = {vals['J_p']:.4g} m, "
                f"J_o = {vals['J_o']:.4g} rad, J_tau = {vals['J_tau']:.4g}"
            )
        for k, v in files.items():
            print(f"  {k}: {v}")
    return 0


# ---------------------------------------------------------------------------- table1
#: The paper's windows (s): "5_50" for J_p, J_o, J_τ and "30_50" for the steady-state J_p, J_o.
PAPER_WINDOWS: dict[str, tuple[float, float]] = {"5_50": (5.0, 50.0), "30_50": (30.0, 50.0)}


def table1_windows(t_start: float, t_last: float) -> dict[str, tuple[float, float]]:
    """The windows Table 1 is evaluated over for a run whose last sample is `t_last`, s.

    From 50 s on they are the paper's [5, 50] and [30, 50]. A shorter run (smoke tests) ends both at
    `t_last`, starts the first at T_start and the second at the same fraction of the active phase
    as 30 s in [5, 50] (5/9), so that it stays after T_start and shrinks continuously with `t_last`.
    """
    (a0, hi), (b0, _) = PAPER_WINDOWS["5_50"], PAPER_WINDOWS["30_50"]
    if t_last >= hi:
        return dict(PAPER_WINDOWS)
    frac = (b0 - a0) / (hi - a0)
    return {"5_50": (t_start, t_last), "30_50": (t_start + frac * (t_last - t_start), t_last)}


def table1_rows(
    results: dict[str, Any], walls: dict[str, float], *, orientation: str = "tangent"
) -> tuple[dict[str, dict[str, float]], dict[str, tuple[float, float]]]:
    """The Table 1 entries (plus tau_peak, wall_s) per method, and the windows they were taken over.

    The keys stay ``J_p_5_50`` etc.; the windows are [5, 50] and [30, 50] for runs of 50 s or more,
    and those of `table1_windows` for shorter runs (every result must have the same horizon).
    `orientation` is the reading of e_o in J_o (`velscale.sim.metrics.ORIENTATION_READINGS`).
    """
    ends = {float(r.t[-1]) for r in results.values()}
    if len(ends) != 1:
        raise ValidationError(
            f"table1 results must share one horizon, got last samples {sorted(ends)}"
        )
    first = next(iter(results.values()))
    windows = table1_windows(first.scenario.t_start, ends.pop())
    rows: dict[str, dict[str, float]] = {}
    for name, r in results.items():
        a = r.metrics(*windows["5_50"], orientation=orientation)
        b = r.metrics(*windows["30_50"], orientation=orientation)
        rows[name] = {
            "J_p_5_50": a.J_p,
            "J_o_5_50": a.J_o,
            "J_p_30_50": b.J_p,
            "J_o_30_50": b.J_o,
            "J_tau_5_50": a.J_tau,
            "tau_peak": r.tau_peak,
            "wall_s": walls[name],
        }
    return rows, windows


def format_table1(
    rows: dict[str, dict[str, float]], windows: dict[str, tuple[float, float]] | None = None
) -> str:
    """Markdown table: ours beside the paper's Table 1, with the peak ‖τ‖.

    With `windows` other than the paper's, the headers show the windows used and a note says that
    the paper's rows are over [5, 50] and [30, 50].
    """
    win = PAPER_WINDOWS if windows is None else windows
    a, b = (f"{lo:g},{hi:g}" for lo, hi in (win["5_50"], win["30_50"]))
    head = (
        f"| method | | J_p^{{{a}}} | J_o^{{{a}}} | J_p^{{{b}}} | J_o^{{{b}}} | J_τ^{{{a}}} "
        "| max‖τ‖ |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    for name, row in rows.items():
        vals = " | ".join(_fmt(row[k]) for k in TABLE1_KEYS)
        lines.append(f"| {name} | velscale | {vals} | {row['tau_peak']:.3g} |")
        paper = PAPER_TABLE1.get(name)
        if paper is not None:
            pv = " | ".join(_fmt(paper[k]) for k in TABLE1_KEYS)
            lines.append(f"| | paper | {pv} | ≈{'100' if name == 'saturation' else '10'} |")
    if win != PAPER_WINDOWS:
        lines.append(
            f"(short horizon: velscale rows over [{a.replace(',', ', ')}] and "
            f"[{b.replace(',', ', ')}] s; the paper's over [5, 50] and [30, 50] s, not comparable)"
        )
    return "\n".join(lines)


_FIT_NOTE = (
    "setup table1-fit: INFERRED, not stated by the paper — found by a search over the unknowns "
    "(examples/sweeps/table1_fit_search.py) to match Table 1's absolute numbers; tau_s = 1 ms, "
    "J_o read against the VFO's aim direction of h (velscale.sim.paper.table1_fit_scenario)"
)


def _fmt(v: float) -> str:
    return f"{v:.4g}" if abs(v) >= 1e-3 else f"{v:.3g}"


def _cmd_table1(args: argparse.Namespace) -> int:
    from velscale.sim import paper_simulation
    from velscale.sim.paper import TABLE1_FIT, TABLE1_FIT_ORIENTATION

    t_start_wall = time.perf_counter()
    fit = args.setup == "table1-fit"
    orientation = args.orientation or (TABLE1_FIT_ORIENTATION if fit else "tangent")
    scenarios = {name: paper_simulation(name, setup=args.setup) for name in TABLE1_METHODS}
    if args.t_end is not None:
        for name, sc in scenarios.items():
            shortest = sc.t_start + 2 * sc.dt
            if not args.t_end >= shortest - 1e-9:
                raise ValidationError(
                    f"--t-end = {args.t_end!r} must be >= T_start + 2*dt = {shortest:g} (s): the "
                    "windows start at T_start and need at least two control intervals"
                )
            scenarios[name] = sc.replace(t_end=args.t_end)
    results: dict[str, Any] = {}
    walls: dict[str, float] = {}
    for name, sc in scenarios.items():
        results[name], walls[name] = _run(sc, f"table1: method {name}")
    rows, windows = table1_rows(results, walls, orientation=orientation)
    payload: dict[str, Any] = {
        "methods": rows,
        "paper": PAPER_TABLE1,
        "scenario": results["I"].scenario.name,
        "setup": args.setup,
        "inferred": fit,
        "orientation": orientation,
        **({"setup_parameters": dict(TABLE1_FIT)} if fit else {}),
        "t_end": float(results["I"].t[-1]),
        "windows": {k: list(v) for k, v in windows.items()},
        "paper_windows": windows == PAPER_WINDOWS,
        "wall_total_s": time.perf_counter() - t_start_wall,
    }
    if args.out is not None:
        from velscale.plots.sim import plot_comparison, plot_run

        out: Path = args.out
        out.mkdir(parents=True, exist_ok=True)
        plot_comparison(results, out / "table1_comparison.png")
        plot_run(results["I"], out / "table1_method_I.png")
        payload["files"] = [
            str(out / "table1.json"),
            str(out / "table1_comparison.png"),
            str(out / "table1_method_I.png"),
        ]
        payload["wall_total_s"] = time.perf_counter() - t_start_wall
        _write_json(out / "table1.json", payload)
    if args.json:
        print(json.dumps(payload, indent=2))
    else:
        print("Table 1 (paper §4): performance indices, velscale vs the paper")
        if fit:
            print(_FIT_NOTE)
        elif orientation != "tangent":
            print(f"(J_o read against the VFO's aim direction of h: orientation = {orientation!r})")
        print(format_table1(rows, windows))
        print(f"wall: {payload['wall_total_s']:.2f} s for 3 runs of {payload['t_end']:g} s")
        if args.out is not None:
            for f in payload["files"]:
                print(f"  wrote {f}")
    return 0
