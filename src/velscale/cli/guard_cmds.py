"""CLI command ``velscale guard``: the MAVLink offboard guard (`velscale.guard`).

Runs until SIGINT or SIGTERM (or ``--duration``/``--max-datagrams``), then prints its statistics on
stdout — messages in/out per type and direction, setpoints scaled, limited per axis, braking
episodes, added latency p50/p99/max — and writes them to ``--stats-json FILE``. A stop by a signal is
the normal end of a guard and exits 0.
"""

from __future__ import annotations

import argparse
import gc
import json
import signal
import sys
from typing import Any

from velscale._validate import finite_scalar
from velscale.cli._args import in_file, out_file
from velscale.errors import ValidationError


def register(subparsers: Any) -> None:
    """Add the ``guard`` subcommand."""
    p = subparsers.add_parser(
        "guard",
        help="MAVLink offboard guard: scale velocity setpoints on their way to the autopilot",
        description=(
            "A proxy between an offboard program and a PX4/ArduPilot autopilot (MAVLink 2, common "
            "dialect, over UDP or TCP). Every SET_POSITION_TARGET_LOCAL_NED whose type_mask uses the velocity "
            "fields (frames LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED) has (vx, vy, vz, "
            "yaw_rate) scaled by the block with its arrival time as the sample time; every other "
            "message passes both ways unchanged. When no setpoint arrives for the limits file's "
            "timeout, the guard sends braking setpoints at --rate Hz that decelerate to zero at "
            "the deceleration limits (a_decel, default a_max) and then hold zero; a fresh setpoint "
            "resumes from the current output. SIGINT/SIGTERM stop it and print statistics. "
            "Endpoints in pymavlink's syntax: udpin:HOST:PORT (bind; answer the last sender), "
            "udpout:HOST:PORT (send there), tcpin:HOST:PORT (listen; one connection at a time), "
            "tcp:HOST:PORT (connect at start, again each second if the peer closes). Serial ports, "
            "udpbcast: and log files are not supported: the guard is a network proxy."
        ),
    )
    p.add_argument(
        "--listen",
        required=True,
        metavar="udpin:HOST:PORT",
        help="where the offboard program sends: udpin:HOST:PORT or tcpin:HOST:PORT",
    )
    p.add_argument(
        "--autopilot",
        required=True,
        metavar="udpout:HOST:PORT",
        help="where the autopilot listens: udpout:HOST:PORT or tcp:HOST:PORT (e.g. ArduPilot "
        "SITL's tcp:127.0.0.1:5760)",
    )
    p.add_argument(
        "--limits",
        required=True,
        type=in_file,
        metavar="FILE.toml",
        help="limits file: method, timeout, [limits] axes = vx,vy,vz,yaw_rate, nu_max, "
        "a_max, nu_min, a_decel, deadband, [[limits.groups]] (e.g. the horizontal "
        "speed on vx, vy)",
    )
    p.add_argument(
        "--rate", type=float, default=20.0, help="braking setpoint rate, Hz (default 20)"
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="S",
        help="override the limits file's timeout, s (default there, else 0.5)",
    )
    p.add_argument(
        "--stats-json", type=out_file, default=None, metavar="FILE", help="write statistics"
    )
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds")
    p.add_argument(
        "--max-datagrams",
        type=int,
        default=None,
        metavar="N",
        help="stop after N datagrams (tests)",
    )
    p.add_argument("--json", action="store_true", help="print the statistics as JSON")
    p.set_defaults(func=_cmd_guard)


def _cmd_guard(args: argparse.Namespace) -> int:
    from velscale.guard import Guard, GuardCore, open_endpoint
    from velscale.guard.core import AXES
    from velscale.logs.block import load_block_toml

    rate = finite_scalar("--rate", args.rate, unit="Hz", positive=True)
    spec = load_block_toml(args.limits, default_axes=AXES)
    if len(spec.axes) != 4:
        raise ValidationError(
            f"{args.limits}: limits.axes = {list(spec.axes)} must name the 4 setpoint axes "
            f"{', '.join(AXES)}"
        )
    timeout = spec.timeout if args.timeout is None else args.timeout
    if timeout is None:
        timeout = 0.5
    timeout = finite_scalar("--timeout", timeout, unit="s", positive=True)
    if args.duration is not None:
        finite_scalar("--duration", args.duration, unit="s", positive=True)
    core = GuardCore(spec, rate=rate, timeout=timeout)
    offboard = open_endpoint(args.listen)
    try:
        autopilot = open_endpoint(args.autopilot)
    except BaseException:
        offboard.close()
        raise
    guard = Guard(core, offboard, autopilot)
    guard.warm_up()
    gc.collect()
    gc.freeze()  # the long-lived heap (numba, pymavlink) is never scanned again: no GC pauses
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    old_fd = signal.set_wakeup_fd(guard.wakeup_fd(), warn_on_full_buffer=False)

    def _stop(signum: int, frame: Any) -> None:
        guard.stop()

    for s in old:
        signal.signal(s, _stop)
    host, port = offboard.address
    print(
        f"velscale guard: offboard {args.listen} (bound {host}:{port}) -> autopilot "
        f"{args.autopilot}; method {spec.method}, timeout {timeout:g} s, braking at {rate:g} Hz",
        file=sys.stderr,
        flush=True,
    )
    try:
        guard.serve(max_datagrams=args.max_datagrams, duration=args.duration)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        signal.set_wakeup_fd(old_fd)
        stats = guard.stats()
        guard.close()
    stats["limits"] = {
        "axes": list(spec.axes),
        **spec.limit_table(),
        "method": spec.method,
        "timeout": timeout,
        "rate": rate,
    }
    if args.stats_json is not None:
        from velscale.io import atomic_write_text

        atomic_write_text(args.stats_json, json.dumps(stats, indent=2) + "\n")
    if args.json:
        print(json.dumps(stats, indent=2))
    else:
        print(format_stats(stats))
    return 0


def format_stats(stats: dict[str, Any]) -> str:
    """The statistics as a short text table."""
    lines = ["velscale guard statistics", "messages (type: in / out)"]
    for title, a, b in (
        ("offboard -> autopilot", "offboard_to_autopilot_in", "offboard_to_autopilot_out"),
        ("autopilot -> offboard", "autopilot_to_offboard_in", "autopilot_to_offboard_out"),
    ):
        lines.append(f"  {title}:")
        names = sorted(set(stats[a]) | set(stats[b]))
        for n in names or ["(none)"]:
            lines.append(f"    {n:<44} {stats[a].get(n, 0):>8} / {stats[b].get(n, 0):>8}")
    lines.append(
        f"setpoints scaled: {stats['setpoints_scaled']}  (passed unscaled: frame "
        f"{stats['setpoints_passed_unscaled_frame']}, no velocity "
        f"{stats['setpoints_passed_without_velocity']}, signed "
        f"{stats['setpoints_passed_signed']})"
    )
    lines.append(
        "limited per axis (amplitude / rate): "
        + ", ".join(
            f"{a} {v['amplitude']}/{v['rate']}" for a, v in stats["limited_per_axis"].items()
        )
    )
    lines.append(
        f"braking episodes: {stats['braking_episodes']} "
        f"({stats['braking_setpoints']} braking setpoints)"
    )
    lat = stats["latency_us"]
    if lat["count"]:
        lines.append(
            f"added latency per setpoint (µs): p50 {lat['p50']:.1f}, p99 {lat['p99']:.1f}, "
            f"max {lat['max']:.1f} over {lat['count']}"
        )
    else:
        lines.append("added latency per setpoint: no setpoint scaled")
    return "\n".join(lines)
