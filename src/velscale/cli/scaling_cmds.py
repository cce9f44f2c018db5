"""CLI commands of the scaling block: ``velscale scale`` (a logged stream) and ``velscale figure3``.

``scale`` reads a flight log — CSV, Parquet, PX4 ULog, ArduPilot DataFlash ``.bin`` or MAVLink
``.tlog`` (`velscale.logs.files`; the format follows the suffix or ``--format``) — runs the block over
it with the logged, measured intervals (eq. 13; repeated timestamps, gaps and missing values handled
as in `velscale.logs.whatif`), writes the scaled stream (CSV or Parquet by the output's suffix) and
prints a summary table per axis; ``--report DIR`` also writes ``report.json`` and ``report.png``.

The CSV of the first version still works unchanged: a header with u, p, q, r (any order, other
columns ignored — they may hold text) and t (s) unless ``--dt`` is given; UTF-8 (a byte-order mark is
allowed), comma-separated; header names may be quoted; blank lines and lines starting with ``#`` are
skipped, also above the header; every data line must have as many fields as the header. Errors name
the file line. The block starts from ``--initial`` (default zeros) one interval before the first row
(``--dt``, or the first logged interval), so every row is scaled; row k of the output is ν̄_s(t_k).
The output is written atomically.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from velscale._validate import finite_scalar
from velscale.cli._args import in_file, out_dir, out_file
from velscale.errors import ValidationError

# The scaling block (and Numba) is imported inside the commands, not here: ``velscale scale`` loads it
# in a background thread while it reads the log (`velscale.logs._preload`), and ``--help`` stays quick.


#: The limit options of ``scale``: flag, metavar, help.
_LIMIT_HELP = (
    ("--nu-max", "V", "amplitude limits: one value or one per field [m/s, rad/s]"),
    ("--a-max", "A", "rate limits: one value or one per field [m/s^2, rad/s^2]"),
    (
        "--nu-min",
        "V",
        "lower amplitude limits, <= 0 (e.g. climb 1, descend 2): one value or one per field "
        "(default -nu_max)",
    ),
    (
        "--a-decel",
        "A",
        "deceleration limits while a magnitude shrinks, > 0: one value or one per field "
        "(default a_max)",
    ),
    (
        "--deadband",
        "V",
        "commands with |c| <= deadband are taken as 0: one value or one per field (default 0)",
    ),
    (
        "--j-max",
        "J",
        "jerk bounds for --method I-jerk, > 0: one value or one per field [m/s^3, rad/s^3]",
    ),
)


def register(subparsers: Any) -> None:
    """Add the ``scale`` and ``figure3`` subcommands."""
    p = subparsers.add_parser(
        "scale",
        help="what would these limits have done to my flight? scale a logged command stream",
        description=(
            "Apply the velocity-scaling block (method I, II, saturation or none) to a logged stream "
            "of commanded velocities: CSV (columns u,p,q,r [m/s, rad/s] and t [s], or --fields), "
            "Parquet, PX4 ULog (--topic, --fields), ArduPilot DataFlash .bin or MAVLink .tlog "
            "(--message, --fields). Writes the columns t, the fields, s_v and s_a (eq. 14, 17), "
            "amp_mask and rate_mask (bit i set when the amplitude (9) or rate (12) limit acted on "
            "field i) as CSV or Parquet (by suffix), and prints a summary per field. The block uses "
            "the logged intervals (eq. 13) and starts from --initial one interval before the first "
            "row; repeated timestamps, gaps longer than --max-gap and missing values are handled "
            "and reported."
        ),
    )
    p.add_argument(
        "input", type=in_file, metavar="LOG", help="input log (.csv, .parquet, .ulg, .bin, .tlog)"
    )
    p.add_argument(
        "-o",
        "--output",
        type=out_file,
        required=True,
        metavar="OUT.csv",
        help="output stream (.csv or .parquet; - for CSV on stdout)",
    )
    p.add_argument(
        "--format", default=None, help="csv, parquet, ulog, dataflash or tlog (default: suffix)"
    )
    p.add_argument(
        "--fields",
        default=None,
        metavar="F1,F2,...",
        help="commanded fields (default: u,p,q,r for CSV/Parquet; "
        "velocity[0],velocity[1],velocity[2],yawspeed for trajectory_setpoint; "
        "roll,pitch,yaw for vehicle_rates_setpoint; vx,vy,vz,yaw_rate for "
        "SET_POSITION_TARGET_LOCAL_NED)",
    )
    p.add_argument("--topic", default=None, help="ULog topic (default trajectory_setpoint)")
    p.add_argument("--instance", type=int, default=0, help="ULog multi-instance (default 0)")
    p.add_argument(
        "--message",
        default=None,
        help="DataFlash/MAVLink message (tlog default SET_POSITION_TARGET_LOCAL_NED)",
    )
    p.add_argument(
        "--time-field",
        default=None,
        metavar="NAME",
        help="time column (CSV/Parquet, s; default t), DataFlash µs field (default "
        "TimeUS) or tlog ms field (default: the tlog's record time)",
    )
    p.add_argument(
        "--limits",
        type=in_file,
        default=None,
        metavar="FILE.toml",
        help="limits file (method, [limits] axes, units, nu_max, a_max, nu_min, "
        "a_decel, deadband, j_max, [[limits.groups]]); instead of the limit "
        "options",
    )
    p.add_argument(
        "--method",
        default=None,
        help="I, II, saturation, none or I-jerk (needs --j-max) (default: I)",
    )
    for flag, metavar, text in _LIMIT_HELP:
        p.add_argument(flag, default=None, metavar=metavar, help=text)
    p.add_argument(
        "--axes",
        default=None,
        metavar="A1,A2,...",
        help="names of the block's axes, one per field (default: the field names); for "
        "a CSV/Parquet without --fields they are the columns to scale (names from "
        "the header)",
    )
    p.add_argument(
        "--group",
        action="append",
        default=None,
        metavar="AXES:NU:A",
        help="a norm group on named axes (issue 8): the Euclidean norm of AXES stays "
        "<= NU and the norm of its change per second <= A, direction kept, e.g. "
        "--group vx,vy:2.0:2.5 (horizontal speed); repeatable, disjoint",
    )
    p.add_argument(
        "--dt",
        type=float,
        default=None,
        metavar="S",
        help="constant sampling interval, s (instead of the t column; a t column "
        "is then copied through unchanged)",
    )
    p.add_argument(
        "--max-gap",
        type=float,
        default=0.5,
        metavar="S",
        help="a longer interval restarts the block from the logged value (default 0.5 s; "
        "PX4 leaves offboard below 2 Hz); 0 = never",
    )
    p.add_argument(
        "--initial",
        default=None,
        metavar="V1,V2,...",
        help="output before the first row, inside the limits (default zeros)",
    )
    p.add_argument(
        "--report",
        type=out_dir,
        default=None,
        metavar="DIR",
        help="write DIR/report.json and DIR/report.png",
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=_cmd_scale)

    f = subparsers.add_parser(
        "figure3",
        help="draw the paper's Fig. 3 (2-D geometry of methods I and II)",
        description=(
            "Draw the 2-D geometry of the scaling methods (paper Fig. 3): the box D_nu, the rate "
            "box around the previous output, the command, its prescaled version and the outputs "
            "of methods I and II, computed with the library's own laws."
        ),
    )
    f.add_argument(
        "-o",
        "--output",
        type=out_file,
        required=True,
        metavar="FIG.png",
        help="image file; the format follows the suffix (png, pdf, svg)",
    )
    f.add_argument("--nu-c", default=None, metavar="U,P", help="command (u, p)")
    f.add_argument("--prev", default=None, metavar="U,P", help="previous output (u, p)")
    f.add_argument("--nu-max", default=None, metavar="U,P", help="amplitude limits (u, p)")
    f.add_argument("--a-max", default=None, metavar="U,P", help="rate limits (u, p)")
    f.add_argument("--dt", type=float, default=None, metavar="S", help="interval, s")
    f.set_defaults(func=_cmd_figure3)


#: The limit options of ``scale`` (argparse names), in the order of `velscale.logs.block.OPTIONS`.
_LIMIT_OPTIONS = ("nu_max", "a_max", "nu_min", "a_decel", "deadband", "j_max")


def _floats(option: str, text: str, sizes: tuple[int, ...]) -> list[float]:
    parts = text.replace(";", ",").split(",")
    if len(parts) > 1:  # an empty field between commas is a mistake, never silently dropped
        for j, part in enumerate(parts):
            if not part.strip():
                raise ValidationError(
                    f"{option} = {text!r}: value {j + 1} of {len(parts)} is empty (give a number)"
                )
    try:
        values = [float(v) for v in parts if v.strip()]
    except ValueError:
        raise ValidationError(f"{option} = {text!r} must be comma-separated numbers") from None
    if sizes and len(values) not in sizes:
        want = " or ".join(str(s) for s in sizes)
        raise ValidationError(f"{option} = {text!r} must have {want} value(s), got {len(values)}")
    if not all(np.isfinite(values)):
        raise ValidationError(f"{option} = {text!r} must be finite numbers")
    return values


def parse_axes(text: str) -> tuple[str, ...]:
    """The names of ``--axes A1,A2,...`` (non-empty, distinct).

    Raises
    ------
    velscale.errors.ValidationError
        An empty or repeated name, naming it.
    """
    names = tuple(a.strip() for a in text.split(","))
    for j, name in enumerate(names):
        if not name:
            raise ValidationError(
                f"--axes = {text!r}: name {j + 1} of {len(names)} is empty (give A1,A2,...)"
            )
        if name in names[:j]:
            raise ValidationError(f"--axes = {text!r}: {name!r} is repeated")
    return names


def parse_group(text: str) -> dict[str, Any]:
    """One ``--group AXES:NU:A`` (e.g. ``vx,vy:2.0:2.5``) as a group table ``{"axes": [...],
    "nu_max": NU, "a_max": A}``; the axes' names and the values' rules are checked where the
    limits are built (`velscale.scaling.ScalingLimits`).

    Raises
    ------
    velscale.errors.ValidationError
        Not three ``:``-separated parts, an empty axis name, fewer than 2 axes, or a value that
        is not a finite number, naming the part.
    """
    parts = text.rsplit(":", 2)
    if len(parts) != 3:
        raise ValidationError(
            f"--group = {text!r} must be AXES:NU:A, e.g. vx,vy:2.0:2.5 (the axes' norm <= NU, "
            "the norm of its change <= A per second)"
        )
    names, nu, acc = parts
    axes = [a.strip() for a in names.split(",")]
    if not all(axes):
        raise ValidationError(f"--group = {text!r}: an axis name is empty (AXES = {names!r})")
    if len(axes) < 2:
        raise ValidationError(
            f"--group = {text!r} names {len(axes)} axis; a group needs >= 2 (one axis is its "
            "--nu-max/--a-max)"
        )
    values = []
    for label, part in (("NU (the norm limit)", nu), ("A (the norm's rate limit, per s)", acc)):
        try:
            v = float(part)
        except ValueError:
            raise ValidationError(
                f"--group = {text!r}: {label} = {part!r} is not a number"
            ) from None
        if not np.isfinite(v):
            raise ValidationError(f"--group = {text!r}: {label} = {part!r} must be finite")
        values.append(v)
    return {"axes": axes, "nu_max": values[0], "a_max": values[1]}


def _cmd_scale(args: argparse.Namespace) -> int:
    from velscale.cli._progress import Progress
    from velscale.logs import _preload
    from velscale.logs.files import detect_format, read_log

    fmt = detect_format(args.input, args.format)
    fields = None
    if args.fields is not None:
        fields = tuple(f.strip() for f in args.fields.split(","))
        if not all(fields):
            raise ValidationError(f"--fields = {args.fields!r}: a field name is empty")
    axis_names = parse_axes(args.axes) if args.axes is not None else None
    if axis_names is not None and fields is None and fmt in ("csv", "parquet"):
        fields = axis_names  # the columns to scale, by their header names
    groups = tuple(parse_group(text) for text in args.group or ())
    if groups and args.limits is not None:
        raise ValidationError(
            "give the norm groups either in the limits file ([[limits.groups]]) or with --group, "
            "not both"
        )
    options = {o: getattr(args, o) for o in _LIMIT_OPTIONS}
    if args.limits is None and (args.nu_max is None or args.a_max is None):
        raise ValidationError("give --nu-max and --a-max, or --limits FILE.toml")
    if args.limits is not None and any(v is not None for v in options.values()):
        given = ", ".join("--" + o.replace("_", "-") for o, v in options.items() if v is not None)
        raise ValidationError(f"give either --limits FILE.toml or {given}, not both")
    values = {
        o: None if v is None else _floats("--" + o.replace("_", "-"), v, ())
        for o, v in options.items()
    }
    dt = finite_scalar("--dt", args.dt, unit="s", positive=True) if args.dt is not None else None
    max_gap = finite_scalar("--max-gap", args.max_gap, unit="s")
    if max_gap < 0:
        raise ValidationError(f"--max-gap = {max_gap!r} must be >= 0 (s; 0 = never restart)")
    # the block loads in the background while pyarrow reads a CSV/Parquet log outside the GIL
    # (`velscale.logs._preload`; the ULog and MAVLink readers are Python loops: no overlap there),
    # its kernels from Numba's cache without Numba's compiler until the command ends; no GC pass
    with _preload.gc_paused(), _preload.start(args.method, fmt) as preload:
        try:
            stream = read_log(
                args.input,
                format=fmt,
                fields=fields,
                time_field=args.time_field,
                topic=args.topic,
                instance=args.instance,
                message=args.message,
                need_time=dt is None,
            )
        finally:
            preload.join()  # never left running (also when the log is refused)
        from velscale.logs import whatif
        from velscale.logs.block import load_block_toml, spec_from_options
        from velscale.logs.output import write_stream
        from velscale.logs.summary import irregularities_text, scale_summary
        from velscale.scaling.limits import dt_message

        if args.limits is None:  # a bad method name before the limits are built
            from velscale.scaling import canonical_method

            canonical_method(args.method or "I")
        axes = stream.fields
        if axis_names is not None:
            if len(axis_names) != len(axes):
                raise ValidationError(
                    f"--axes = {args.axes!r} has {len(axis_names)} name(s) but the log has "
                    f"{len(axes)} field(s) ({', '.join(axes)})"
                )
            axes = axis_names
        if args.limits is not None:
            spec = load_block_toml(args.limits, default_axes=axes)
            if len(spec.axes) != len(axes):
                raise ValidationError(
                    f"{args.limits}: limits.axes has {len(spec.axes)} names but the log has "
                    f"{len(axes)} fields ({', '.join(axes)})"
                )
            if axis_names is not None and spec.axes != axis_names:
                raise ValidationError(
                    f"{args.limits}: limits.axes = {list(spec.axes)} differ from --axes = "
                    f"{list(axis_names)} (give one of them)"
                )
            if args.method is not None:
                from dataclasses import replace

                from velscale.scaling import canonical_method

                spec = replace(spec, method=canonical_method(args.method))
        else:
            nu_opt, a_opt = values.pop("nu_max"), values.pop("a_max")
            if nu_opt is None or a_opt is None:  # checked above; restated for the type checker
                raise ValidationError("give --nu-max and --a-max, or --limits FILE.toml")
            spec = spec_from_options(
                axes, nu_opt, a_opt, args.method or "I", groups=groups, **values
            )
        initial = None
        if args.initial is not None:
            initial = np.asarray(_floats("--initial", args.initial, (len(axes),)))
        if dt is not None:
            rule = dt_message("--dt", dt, spec.limits.rate_floors)
            if rule:
                raise ValidationError(rule)
        progress = Progress(f"velscale scale {args.input.name}", stream.n)
        w = whatif.run_whatif(
            spec,
            stream.t,
            stream.command,
            where=lambda k: f"{stream.path}: {stream.where(k)}",
            dt=dt,
            initial=initial,
            max_gap=max_gap or None,
            progress=progress.update if progress.enabled else None,
        )
        if progress.enabled:
            progress.update(stream.n)
        t_out = w.t - dt if dt is not None else w.t
        if dt is not None and stream.t is not None:
            t_out = stream.t
        columns: dict[str, Any] = {"t": t_out}
        for i, name in enumerate(spec.axes):
            columns[name] = w.nu_s[:, i]
        columns.update(s_v=w.s_v, s_a=w.s_a, amp_mask=w.amp_mask, rate_mask=w.rate_mask)

        def reports() -> tuple[list[Any], list[Any], dict[str, Any]]:
            axes_rows, group_rows = whatif.axis_report(spec, w), whatif.group_report(spec, w)
            summary = scale_summary(
                stream, args.output, spec, w, axes_rows, group_rows, args.max_gap or None
            )
            return axes_rows, group_rows, summary

        # the report and its summary, while the output is written
        report = _preload.Background(reports)
        try:
            write_stream(args.output, columns)
        except BaseException:
            report.wait()  # the write's error is the one to report
            raise
        report_axes, report_groups, summary = report.result()
        if args.report is not None:
            from velscale.io import atomic_write_text
            from velscale.plots.whatif import save_whatif_figure

            args.report.mkdir(parents=True, exist_ok=True)
            atomic_write_text(args.report / "report.json", json.dumps(summary, indent=2) + "\n")
            save_whatif_figure(
                args.report / "report.png",
                spec,
                w,
                title=f"{args.input.name}: {stream.source}, method {spec.method}",
            )
        if args.json:
            print(json.dumps(summary, indent=2))
        else:
            print(
                f"wrote {args.output}: {stream.n} rows, method {spec.method}, amplitude limited in "
                f"{summary['amplitude_limited_rows']}, rate limited in {summary['rate_limited_rows']}"
            )
            print(irregularities_text(summary))
            print(whatif.summary_table(report_axes))
            if report_groups:
                print(whatif.group_table(report_groups))
            if args.report is not None:
                print(f"wrote {args.report / 'report.json'} and {args.report / 'report.png'}")
    return 0


def _cmd_figure3(args: argparse.Namespace) -> int:
    from velscale.plots.scaling import FIG3_DEFAULTS, save_figure3
    from velscale.scaling.limits import AXES, VELOCITY_UNITS, dt_message

    kwargs: dict[str, Any] = {}
    for key, option in (
        ("nubar_c", "nu_c"),
        ("nubar_s_prev", "prev"),
        ("nu_max", "nu_max"),
        ("a_max", "a_max"),
    ):
        text = getattr(args, option)
        if text is not None:
            kwargs[key] = _floats("--" + option.replace("_", "-"), text, (2,))
    for key, option in (("nu_max", "--nu-max"), ("a_max", "--a-max")):
        for i, v in enumerate(kwargs.get(key, ())):
            if not v > 0.0:
                unit = ("m/s", "rad/s")[i] + ("^2" if key == "a_max" else "")
                raise ValidationError(
                    f"{option} = {getattr(args, key)!r}: {AXES[i]} = {v!r} must be > 0 ({unit})"
                )
    if args.dt is not None:
        kwargs["dt"] = finite_scalar("--dt", args.dt, unit="s", positive=True)
    # the previous output must lie in D_ν (eq. 9): name the options, not the library's arguments
    prev = kwargs.get("nubar_s_prev", FIG3_DEFAULTS["nubar_s_prev"])
    nu_max = kwargs.get("nu_max", FIG3_DEFAULTS["nu_max"])
    for i in range(2):
        if abs(prev[i]) > nu_max[i]:
            given = "--prev" if args.prev is not None else "the default --prev"
            limit = "--nu-max" if args.nu_max is not None else "the default --nu-max"
            raise ValidationError(
                f"{given} = {','.join(map(repr, prev))}: {AXES[i]} = {prev[i]!r} must lie in the "
                f"amplitude box [-{nu_max[i]!r}, {nu_max[i]!r}] of {limit} "
                f"({VELOCITY_UNITS[i]}; eq. 9)"
            )
    if "dt" in kwargs or "a_max" in kwargs:
        a4 = np.r_[kwargs.get("a_max", FIG3_DEFAULTS["a_max"]), 1.0, 1.0]
        rule = dt_message("--dt", float(kwargs.get("dt", FIG3_DEFAULTS["dt"])), a4)
        if rule:
            raise ValidationError(rule)
    save_figure3(args.output, **kwargs)
    print(f"wrote {args.output}")
    return 0
