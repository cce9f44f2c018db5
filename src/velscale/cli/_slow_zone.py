"""``velscale experiment --slow-zone``: the airship through a slow zone (issue 8 item 8).

Runs `velscale.sim.paper.paper_slow_zone` (the airship experiment with the eq. 32 reference at
0.15 m/s; from t = 30 s to 40 s ν_1m halves to 0.125 m/s and u_s brakes at a_decel = 0.05 m/s²) with one
method and writes, under ``--out DIR``: ``slow_zone_<method>.npz`` (the run), ``slow_zone_<method>.png``
(`velscale.plots.slow_zone.plot_slow_zone`) and ``slow_zone.json`` with the features of
`velscale.sim.slow_zone.slow_zone_summary` (the ramp, the limits at every sample, the tracking) and
J_p, J_o, J_τ over [T_start, t_end]. ``--json`` prints the same JSON on stdout.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from velscale.errors import ValidationError

__all__ = ["add_arguments", "format_slow_zone", "run_slow_zone", "slow_zone_json"]

#: `velscale.sim.slow_zone.RESUME_BOUND` as the help prints it (not imported: see `add_arguments`).
_RESUME_BOUND_HELP = "0.01"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of the slow-zone variant to the ``experiment`` parser `p`, after its
    ``func`` is set: with ``--slow-zone`` the command runs `run_slow_zone` instead.

    Nothing of `velscale.sim` is imported here: building the parser runs for every command, and
    `velscale.sim` imports Numba and SciPy (≈0.4 s). The default of ``--resume-bound`` is
    `velscale.sim.slow_zone.RESUME_BOUND`, filled in by `run_slow_zone` (a test checks the help's
    figure against it)."""
    experiment = p.get_default("func")

    def dispatch(args: argparse.Namespace) -> int:
        return run_slow_zone(args) if args.slow_zone else int(experiment(args))

    p.set_defaults(func=dispatch)

    p.add_argument(
        "--slow-zone",
        action="store_true",
        help="the slow-zone variant (issue 8): the eq. 32 reference at 0.15 m/s, nu_1m halved "
        "from t = 30 s to 40 s with a braking limit a_decel = 0.05 m/s^2; writes "
        "slow_zone_<method>.npz/.png and slow_zone.json (ramp slope and duration, limit "
        "violations, sign changes, position error peak and when tracking resumes); one --method",
    )
    p.add_argument(
        "--resume-bound",
        type=float,
        default=None,
        metavar="M",
        help=f"with --slow-zone: tracking resumes once |e_p| stays below M metres to the end "
        f"(default {_RESUME_BOUND_HELP})",
    )


def _clean(x: Any) -> Any:
    """NaN → None (JSON null), recursively."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    return x


def slow_zone_json(result: Any, summary: Any, wall_s: float) -> dict[str, Any]:
    """The JSON record of one slow-zone run: scenario, zone, `SlowZoneSummary` fields and J's."""
    from velscale.sim.paper import SLOW_ZONE

    sc = result.scenario
    m = result.metrics(sc.t_start, float(result.t[-1]))
    return _clean(
        {
            "scenario": sc.name,
            "method": sc.method,
            "noise": sc.noise.enabled,
            "seed": sc.seed,
            "zone": dict(SLOW_ZONE),
            "summary": summary.to_dict(),
            "J_p": m.J_p,
            "J_o": m.J_o,
            "J_tau": m.J_tau,
            "window_s": [m.T1, m.T2],
            "wall_s": wall_s,
        }
    )


def format_slow_zone(data: dict[str, Any]) -> str:
    """A few lines for the terminal."""
    s = data["summary"]

    def f(x: Any, spec: str) -> str:
        return "—" if x is None else format(x, spec)

    viol = ", ".join(f"{k} {v}" for k, v in s["rate_violations"].items())
    return "\n".join(
        [
            f"Slow zone ({data['scenario']}, method {data['method']}): nu_1m {s['nu_out']:g} -> "
            f"{s['nu_in']:g} m/s from t = {s['t_in']:.3f} s to {f(s['t_out'], '.3f')} s, "
            f"a_decel = {s['a_decel']:g} m/s^2",
            f"  ramp: u_s {s['u_s_entry']:.4f} -> {s['nu_in']:g} m/s in "
            f"{f(s['ramp_duration'], '.3f')} s at {f(s['ramp_slope'], '.5f')} m/s^2, "
            f"max |du_s|/(a_decel tau_s) = {f(s['ramp_max_rate_ratio'], '.9f')}, "
            f"first step {s['entry_step']:+.4g} m/s",
            f"  limits: rate violations {viol}; amplitude violations after the ramp "
            f"{s['amplitude_violations_in_zone']}; sign changes of u_s {s['sign_changes']}",
            f"  tracking: |e_p| {s['e_entry']:.4f} m at entry, peak {s['e_peak']:.4f} m at "
            f"{s['t_peak']:.2f} s; below {s['bound']:g} m from {f(s['t_resume'], '.2f')} s "
            f"({f(s['resume_after_exit'], '.2f')} s after the exit)",
            f"  J_p {data['J_p']:.4f}, J_o {data['J_o']:.4f}, J_tau {data['J_tau']:.4f}",
        ]
    )


def run_slow_zone(args: argparse.Namespace) -> int:
    """The ``--slow-zone`` path of ``velscale experiment`` (module docstring)."""
    from velscale.cli.simulation_cmds import _run, _write_json
    from velscale.plots.slow_zone import plot_slow_zone
    from velscale.scaling import canonical_method
    from velscale.sim.paper import SLOW_ZONE, paper_slow_zone
    from velscale.sim.slow_zone import RESUME_BOUND, slow_zone_summary

    if args.compare:
        raise ValidationError("--slow-zone runs one method (--method); drop --compare")
    bound = RESUME_BOUND if args.resume_bound is None else args.resume_bound
    if not (math.isfinite(bound) and bound > 0):
        raise ValidationError(f"--resume-bound = {bound!r} must be finite and > 0 (m)")
    method = canonical_method(args.method)
    kw: dict[str, Any] = {}
    if args.t_end is not None:
        if not args.t_end > SLOW_ZONE["t_in"] + 1.0:
            raise ValidationError(
                f"--t-end = {args.t_end} s must exceed the zone entry t = {SLOW_ZONE['t_in']:g} s "
                f"by more than 1 s"
            )
        kw["t_end"] = args.t_end
    sc = paper_slow_zone(method, noise=not args.no_noise, seed=args.seed, **kw)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    result, wall = _run(sc, f"slow zone ({sc.method})")
    summary = slow_zone_summary(result, bound=bound)
    result.save(out / f"slow_zone_{sc.method}.npz")
    plot_slow_zone(result, out / f"slow_zone_{sc.method}.png", summary=summary)
    data = slow_zone_json(result, summary, wall)
    _write_json(out / "slow_zone.json", data)
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print(format_slow_zone(data))
        print(f"written to {out}/")
    return 0
