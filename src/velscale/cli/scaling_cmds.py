"""CLI commands of the scaling block: ``velscale scale`` (a logged stream) and ``velscale figure3``.

``scale`` reads a CSV with a header and the columns u, p, q, r (the reduced commanded velocity
[m/s, rad/s], any order, other columns ignored — they may hold text) and t (s) unless ``--dt`` is
given, and writes the scaled stream with the diagnostics. The file is UTF-8 (a byte-order mark is
allowed), comma-separated; header names may be quoted; blank lines and lines starting with ``#`` are
skipped; every data line must have as many fields as the header. Errors name the file line (the
header is line 1). The block starts from ``--initial`` (default zeros) one interval
before the first row (``--dt``, or t[1] − t[0]), so every row is scaled; row k of the output is
ν̄_s(t_k). The output is written atomically.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from velscale._validate import finite_scalar
from velscale.cli._args import in_file, out_file
from velscale.errors import ValidationError
from velscale.io import atomic_write_text
from velscale.scaling import ScalingLimits, VelocityScaler
from velscale.scaling.limits import AXES, TINY, VELOCITY_UNITS, dt_message

OUTPUT_COLUMNS = ("t", "u", "p", "q", "r", "s_v", "s_a", "amp_mask", "rate_mask")


def register(subparsers: Any) -> None:
    """Add the ``scale`` and ``figure3`` subcommands."""
    p = subparsers.add_parser(
        "scale",
        help="scale a logged stream of commanded velocities (CSV in, CSV out)",
        description=(
            "Apply the velocity-scaling block (method I, II, saturation or none) to a CSV of "
            "commanded velocities with columns u,p,q,r [m/s, rad/s] and t [s] (or give --dt). "
            "Writes the columns " + ",".join(OUTPUT_COLUMNS) + ": the scaled u,p,q,r; s_v and s_a "
            "(eq. 14, 17); amp_mask and rate_mask, bit i set when the amplitude (9) or rate (12) "
            "limit acted on axis i (bit 0 = u, 1 = p, 2 = q, 3 = r). The block starts from "
            "--initial one interval before the first row."
        ),
    )
    p.add_argument("input", type=in_file, metavar="IN.csv", help="input CSV with a header line")
    p.add_argument("-o", "--output", type=out_file, required=True, metavar="OUT.csv",
                   help="output CSV (- for stdout)")  # fmt: skip
    p.add_argument("--method", default="I", help="I, II, saturation or none (default: I)")
    p.add_argument("--nu-max", required=True, metavar="V",
                   help="amplitude limits: one value or u,p,q,r [m/s, rad/s]")  # fmt: skip
    p.add_argument("--a-max", required=True, metavar="A",
                   help="rate limits: one value or u,p,q,r [m/s^2, rad/s^2]")  # fmt: skip
    p.add_argument("--dt", type=float, default=None, metavar="S",
                   help="constant sampling interval, s (instead of the t column; a t column "
                        "is then copied through unchanged)")  # fmt: skip
    p.add_argument("--initial", default=None, metavar="U,P,Q,R",
                   help="output before the first row, inside the limits (default 0,0,0,0)")  # fmt: skip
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
    f.add_argument("-o", "--output", type=out_file, required=True, metavar="FIG.png",
                   help="image file; the format follows the suffix (png, pdf, svg)")  # fmt: skip
    f.add_argument("--nu-c", default=None, metavar="U,P", help="command (u, p)")
    f.add_argument("--prev", default=None, metavar="U,P", help="previous output (u, p)")
    f.add_argument("--nu-max", default=None, metavar="U,P", help="amplitude limits (u, p)")
    f.add_argument("--a-max", default=None, metavar="U,P", help="rate limits (u, p)")
    f.add_argument("--dt", type=float, default=None, metavar="S", help="interval, s")
    f.set_defaults(func=_cmd_figure3)


def _floats(option: str, text: str, sizes: tuple[int, ...]) -> list[float]:
    try:
        values = [float(v) for v in text.replace(";", ",").split(",") if v.strip()]
    except ValueError:
        raise ValidationError(f"{option} = {text!r} must be comma-separated numbers") from None
    if len(values) not in sizes:
        want = " or ".join(str(s) for s in sizes)
        raise ValidationError(f"{option} = {text!r} must have {want} value(s), got {len(values)}")
    if not all(np.isfinite(values)):
        raise ValidationError(f"{option} = {text!r} must be finite numbers")
    return values


def _limit(option: str, text: str) -> float | list[float]:
    values = _floats(option, text, (1, 4))
    return values[0] if len(values) == 1 else values


class _Table:
    """The needed columns of a CSV as text, with the file line of every data row."""

    def __init__(self, path: Path, names: list[str], cells: dict[str, list[str]], lines: list[int]):
        self.path = path
        self.names = names
        self.cells = cells
        self.lines = lines

    def column(self, name: str, unit: str) -> np.ndarray:
        """Column `name` as float64; a cell that is not a finite number is an error naming its line."""
        cells = self.cells[name]
        try:
            col = np.array(cells, dtype=np.float64)
        except ValueError:
            for k, cell in enumerate(cells):
                try:
                    float(cell)
                except ValueError:
                    raise ValidationError(
                        f"{self.path}: line {self.lines[k]}, column '{name}' = {cell!r} is not a "
                        f"number ({unit})"
                    ) from None
            raise
        bad = ~np.isfinite(col)
        if bad.any():
            k = int(np.argmax(bad))
            raise ValidationError(
                f"{self.path}: line {self.lines[k]}, column '{name}' = {float(col[k])!r} must be "
                f"finite ({unit})"
            )
        return col


def _read_csv(path: Path, wanted: tuple[str, ...]) -> _Table:
    """Parse the header (line 1) and keep the text of the `wanted` columns present in it."""
    try:
        text = path.read_bytes().decode("utf-8-sig")  # a BOM in front of the header is dropped
    except UnicodeDecodeError:
        raise ValidationError(f"{path}: not a text CSV file (not UTF-8)") from None
    if "\x00" in text:
        raise ValidationError(f"{path}: not a text CSV file (binary data)")
    reader = csv.reader(text.splitlines(), skipinitialspace=True)
    header = next(reader, None)
    if not header or not "".join(header).strip():
        raise ValidationError(f"{path}: empty file; expected a header line with u,p,q,r (and t)")
    names = [h.strip().strip("'\"").strip().lower() for h in header]
    for k, name in enumerate(names):
        if name and names.index(name) != k:
            raise ValidationError(f"{path}: line 1, column '{name}' appears twice in the header")
    index = {n: names.index(n) for n in wanted if n in names}
    cells: dict[str, list[str]] = {n: [] for n in index}
    lines: list[int] = []
    for row in reader:
        if not row or (len(row) == 1 and not row[0].strip()) or row[0].lstrip().startswith("#"):
            continue  # blank line or comment
        if len(row) != len(names):
            raise ValidationError(
                f"{path}: line {reader.line_num} has {len(row)} field(s) but the header (line 1) "
                f"has {len(names)}: {', '.join(names)}"
            )
        lines.append(reader.line_num)
        for n, j in index.items():
            cells[n].append(row[j].strip())
    if not lines:
        raise ValidationError(f"{path}: no data rows below the header")
    return _Table(path, names, cells, lines)


def _interval_error(
    table: _Table, k: int, label: str, dt: float, a_max: np.ndarray
) -> ValidationError:
    rule = dt_message(label, dt, a_max) or f"{label} = {dt!r} is not a valid interval"
    return ValidationError(f"{table.path}: line {table.lines[k]}: {rule}")


def _cmd_scale(args: argparse.Namespace) -> int:
    limits = ScalingLimits(_limit("--nu-max", args.nu_max), _limit("--a-max", args.a_max))
    initial = None if args.initial is None else _floats("--initial", args.initial, (4,))
    block = VelocityScaler(limits, args.method)  # validates the method name early
    table = _read_csv(args.input, ("t", *AXES))
    names = table.names
    missing = [a for a in AXES if a not in names]
    if missing:
        hint = ""
        if len(names) == 1 and any(d in names[0] for d in ";\t"):
            hint = " (velscale reads comma-separated files)"
        raise ValidationError(
            f"{args.input}: line 1: missing column(s) {', '.join(missing)}; the header has "
            f"{', '.join(names)}{hint}"
        )
    cmd = np.column_stack([table.column(a, u) for a, u in zip(AXES, VELOCITY_UNITS, strict=True)])
    n = cmd.shape[0]
    if args.dt is not None:
        dt = finite_scalar("--dt", args.dt, unit="s", positive=True)
        rule = dt_message("--dt", dt, limits.a_max)
        if rule:
            raise ValidationError(rule)
        with np.errstate(over="ignore"):
            t_run = dt * np.arange(1, n + 1)
        if not np.isfinite(t_run[-1]):
            raise ValidationError(
                f"--dt = {dt!r} s is too large for {n} rows: the time grid {n} * dt overflows (s)"
            )
        t0 = 0.0
        t_out = table.column("t", "s") if "t" in names else t_run - dt
    else:
        if "t" not in names:
            raise ValidationError(f"{args.input}: no 't' column; add one or give --dt S")
        t_out = table.column("t", "s")
        with np.errstate(over="ignore", invalid="ignore"):
            steps = np.diff(t_out)
        if (steps <= 0).any():
            k = int(np.argmax(steps <= 0)) + 1
            raise ValidationError(
                f"{args.input}: line {table.lines[k]}, t = {float(t_out[k])!r} must be later than "
                f"the previous row's t = {float(t_out[k - 1])!r} (s)"
            )
        if n < 2:
            raise ValidationError(f"{args.input}: one row only; give --dt S for its interval")
        with np.errstate(over="ignore", invalid="ignore"):
            t0 = float(t_out[0] - steps[0])
        t_run = t_out
    # the intervals the block will see (t_k - t_(k-1), from t0): each must satisfy the dt rule
    with np.errstate(over="ignore", invalid="ignore"):
        intervals = np.diff(np.concatenate([[t0], t_run]))
        ok = np.isfinite(intervals) & (intervals >= TINY)
        ok &= np.all(intervals[:, None] * limits.a_max >= TINY, axis=1)
    if not ok.all():
        k = int(np.argmax(~ok))
        if args.dt is not None:
            raise _interval_error(
                table, k, "the --dt grid interval", float(intervals[k]), limits.a_max
            )
        # row 0 starts one interval t[1] - t[0] before the first row: report that interval's line
        raise _interval_error(table, max(k, 1), "t - previous t", float(intervals[k]), limits.a_max)
    block.reset(t0, initial)
    res = block.run(t_run, cmd)
    out_rows = np.column_stack([t_out, res.nu_s, res.s_v, res.s_a])
    # shortest round-trip repr of every float (exact on re-read); the masks as integers
    lines = [",".join(OUTPUT_COLUMNS)]
    for row, amp, rt in zip(out_rows[:, :7].tolist(), res.amp_mask.tolist(), res.rate_mask.tolist(),
                            strict=True):  # fmt: skip
        lines.append(",".join(map(repr, row)) + f",{amp},{rt}")
    text = "\n".join(lines) + "\n"
    atomic_write_text(args.output, text)

    prev = np.vstack([block_initial(initial), res.nu_s[:-1]])
    rate = np.abs(res.nu_s - prev) / intervals[:, None]
    summary = {
        "input": str(args.input),
        "output": str(args.output),
        "method": block.method,
        "rows": n,
        "dt_min": float(intervals.min()),
        "dt_max": float(intervals.max()),
        "nu_max": limits.nu_max.tolist(),
        "a_max": limits.a_max.tolist(),
        "amplitude_limited_rows": int(np.count_nonzero(res.amp_mask)),
        "rate_limited_rows": int(np.count_nonzero(res.rate_mask)),
        "max_abs_nu_s": dict(zip(AXES, np.abs(res.nu_s).max(axis=0).tolist(), strict=True)),
        "max_rate": dict(zip(AXES, rate.max(axis=0).tolist(), strict=True)),
        "limits_hold": bool(
            np.all(np.abs(res.nu_s) <= limits.nu_max) and np.all(rate <= limits.a_max * (1 + 1e-9))
        ),
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"wrote {args.output}: {n} rows, method {block.method}, amplitude limited in "
            f"{summary['amplitude_limited_rows']}, rate limited in {summary['rate_limited_rows']}"
        )
    return 0


def block_initial(initial: list[float] | None) -> np.ndarray:
    """The output before the first row as a (1, 4) array."""
    return np.zeros((1, 4)) if initial is None else np.asarray(initial, dtype=np.float64)[None, :]


def _cmd_figure3(args: argparse.Namespace) -> int:
    from velscale.plots.scaling import FIG3_DEFAULTS, save_figure3

    kwargs: dict[str, Any] = {}
    for key, option in (("nubar_c", "nu_c"), ("nubar_s_prev", "prev"), ("nu_max", "nu_max"),
                        ("a_max", "a_max")):  # fmt: skip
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
