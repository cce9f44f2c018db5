"""CLI commands of the scaling block: ``velscale scale`` (a logged stream) and ``velscale figure3``.

``scale`` reads a CSV with a header and the columns u, p, q, r (the reduced commanded velocity
[m/s, rad/s], any order, other columns ignored) and t (s) unless ``--dt`` is given, and writes the
scaled stream with the diagnostics. The block starts from ``--initial`` (default zeros) one interval
before the first row (``--dt``, or t[1] − t[0]), so every row is scaled; row k of the output is
ν̄_s(t_k). The output is written atomically.
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from velscale._validate import finite_scalar
from velscale.errors import ValidationError
from velscale.io import atomic_write_text
from velscale.scaling import ScalingLimits, VelocityScaler
from velscale.scaling.limits import AXES, VELOCITY_UNITS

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
    p.add_argument("input", type=Path, metavar="IN.csv", help="input CSV with a header line")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.csv", help="output CSV")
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
    f.add_argument("-o", "--output", type=Path, required=True, metavar="FIG.png",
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
    return values


def _limit(option: str, text: str) -> float | list[float]:
    values = _floats(option, text, (1, 4))
    return values[0] if len(values) == 1 else values


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    try:
        with open(path, encoding="utf-8") as fh:
            header = fh.readline()
            body = fh.read()
    except UnicodeDecodeError:
        raise ValidationError(f"{path}: not a text CSV file") from None
    names = [h.strip().lower() for h in header.strip().split(",")]
    if not header.strip():
        raise ValidationError(f"{path}: empty file; expected a header line with u,p,q,r (and t)")
    if not body.strip():
        raise ValidationError(f"{path}: no data rows below the header")
    try:
        data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, dtype=np.float64)
    except ValueError as exc:
        raise ValidationError(f"{path}: {exc}") from None
    if data.size == 0:
        raise ValidationError(f"{path}: no data rows below the header")
    if data.shape[1] != len(names):
        raise ValidationError(
            f"{path}: the header has {len(names)} columns but the rows have {data.shape[1]}"
        )
    return names, data


def _column(path: Path, names: list[str], data: np.ndarray, name: str, unit: str) -> np.ndarray:
    col = data[:, names.index(name)]
    bad = ~np.isfinite(col)
    if bad.any():
        k = int(np.argmax(bad))
        raise ValidationError(
            f"{path}: line {k + 2}, column '{name}' = {float(col[k])!r} must be finite ({unit})"
        )
    return col


def _cmd_scale(args: argparse.Namespace) -> int:
    limits = ScalingLimits(_limit("--nu-max", args.nu_max), _limit("--a-max", args.a_max))
    initial = None if args.initial is None else _floats("--initial", args.initial, (4,))
    block = VelocityScaler(limits, args.method)  # validates the method name early
    names, data = _read_csv(args.input)
    missing = [a for a in AXES if a not in names]
    if missing:
        raise ValidationError(
            f"{args.input}: missing column(s) {', '.join(missing)}; the header has "
            f"{', '.join(names)}"
        )
    cmd = np.column_stack(
        [_column(args.input, names, data, a, u) for a, u in zip(AXES, VELOCITY_UNITS, strict=True)]
    )
    n = cmd.shape[0]
    if args.dt is not None:
        dt = finite_scalar("--dt", args.dt, unit="s", positive=True)
        t_run = dt * np.arange(1, n + 1)
        t0 = 0.0
        t_out = _column(args.input, names, data, "t", "s") if "t" in names else t_run - dt
    else:
        if "t" not in names:
            raise ValidationError(f"{args.input}: no 't' column; add one or give --dt S")
        t_out = _column(args.input, names, data, "t", "s")
        steps = np.diff(t_out)
        if (steps <= 0).any():
            k = int(np.argmax(steps <= 0)) + 1
            raise ValidationError(
                f"{args.input}: line {k + 2}, t = {float(t_out[k])!r} must be later than the "
                f"previous row's t = {float(t_out[k - 1])!r} (s)"
            )
        if n < 2:
            raise ValidationError(f"{args.input}: one row only; give --dt S for its interval")
        t0 = float(t_out[0] - steps[0])
        t_run = t_out
    block.reset(t0, initial)
    res = block.run(t_run, cmd)
    table = np.column_stack([t_out, res.nu_s, res.s_v, res.s_a])
    # shortest round-trip repr of every float (exact on re-read); the masks as integers
    lines = [",".join(OUTPUT_COLUMNS)]
    for row, amp, rt in zip(table[:, :7].tolist(), res.amp_mask.tolist(), res.rate_mask.tolist(),
                            strict=True):  # fmt: skip
        lines.append(",".join(map(repr, row)) + f",{amp},{rt}")
    text = "\n".join(lines) + "\n"
    atomic_write_text(args.output, text)

    prev = np.vstack([block_initial(initial), res.nu_s[:-1]])
    intervals = np.diff(np.concatenate([[t0], t_run]))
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
    from velscale.plots.scaling import save_figure3

    kwargs: dict[str, Any] = {}
    for key, option in (("nubar_c", "nu_c"), ("nubar_s_prev", "prev"), ("nu_max", "nu_max"),
                        ("a_max", "a_max")):  # fmt: skip
        text = getattr(args, option)
        if text is not None:
            kwargs[key] = _floats("--" + option.replace("_", "-"), text, (2,))
    if args.dt is not None:
        kwargs["dt"] = finite_scalar("--dt", args.dt, unit="s", positive=True)
    save_figure3(args.output, **kwargs)
    print(f"wrote {args.output}")
    return 0
