"""``velscale scale`` with norm groups (issue 8 item 4, issue 9's limits file): the horizontal-speed
group on (vx, vy) holds on every row with the log's own arrival times, checked independently of the
block (numpy norms of the written output); ``--group`` / ``--axes`` errors are one line each."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from velscale.cli import main
from velscale.scaling import ScalingLimits, VelocityScaler

pytest.importorskip("pyarrow")

#: Issue 9's limits file, as printed there.
ISSUE_TOML = """\
method = "I"
timeout = 0.5                                  # s without a setpoint, then brake
[limits]
axes = ["vx", "vy", "vz", "yaw_rate"]          # MAV_FRAME_LOCAL_NED: vz > 0 descends
units = ["m/s", "m/s", "m/s", "rad/s"]
nu_max = [3.0, 3.0, 2.0, 1.0]
nu_min = [-3.0, -3.0, -1.0, -1.0]              # climb at most 1 m/s, descend at most 2 m/s
a_max = [2.0, 2.0, 1.0, 2.0]
a_decel = [3.0, 3.0, 1.5, 3.0]
[[limits.groups]]                              # horizontal speed, direction kept
axes = ["vx", "vy"]
nu_max = 2.0
a_max = 2.5
"""

AXES = ("vx", "vy", "vz", "yaw_rate")


def _log(path: Path, n: int = 1500, seed: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """A jittery 50 Hz setpoint log with diagonal dashes, jumps, a repeated stamp and a gap."""
    rng = np.random.default_rng(seed)
    dt = rng.uniform(0.015, 0.025, n)
    rep, gap = (n * 7) // 15, (n * 2) // 3
    dt[rep] = 0.0  # a repeated timestamp
    dt[gap] = 0.9  # a gap (> 0.5 s): the block restarts from the logged value
    t = 10.0 + np.cumsum(dt)
    heading = np.repeat(rng.uniform(-np.pi, np.pi, n // 50 + 1), 50)[:n]
    speed = np.repeat(rng.uniform(0.0, 4.5, n // 50 + 1), 50)[:n]
    c = np.column_stack(
        [
            speed * np.cos(heading),
            speed * np.sin(heading),
            rng.normal(0.0, 1.0, n),
            rng.normal(0.0, 0.6, n),
        ]
    )
    c[gap, :2] = [4.0, -4.0]  # the restart value is outside the ball
    lines = ["t,vx,vy,vz,yaw_rate"] + [
        ",".join(repr(float(x)) for x in (tk, *row)) for tk, row in zip(t, c, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return t, c


def _read(path: Path) -> dict[str, np.ndarray]:
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {name: np.asarray(data[name], dtype=np.float64) for name in data.dtype.names}


def test_scale_takes_the_issue_limits_file_and_keeps_the_horizontal_norm(tmp_path: Path) -> None:
    src, out, rep = tmp_path / "sp.csv", tmp_path / "out.csv", tmp_path / "rep"
    t, c = _log(src)
    limits = tmp_path / "guard.toml"
    limits.write_text(ISSUE_TOML, encoding="utf-8")
    code = main(
        [
            "scale",
            str(src),
            "--axes",
            ",".join(AXES),
            "--limits",
            str(limits),
            "-o",
            str(out),
            "--report",
            str(rep),
        ]
    )
    assert code == 0
    got = _read(out)
    np.testing.assert_array_equal(got["t"], t)
    x = np.column_stack([got[a] for a in AXES])
    # independent of the block: the ball on (vx, vy) and its rate ball, with the log's intervals
    norm = np.hypot(x[:, 0], x[:, 1])
    assert norm.max() <= 2.0 * (1 + 1e-9)
    prev = np.vstack([np.zeros(4), x[:-1]])
    dt = np.diff(np.r_[t[0] - (t[1] - t[0]), t])
    stepped = (dt > 0) & (dt <= 0.5)
    step = np.hypot(*(x[:, :2] - prev[:, :2]).T)[stepped] / dt[stepped]
    assert step.max() <= 2.5 * (1 + 1e-9)
    assert step.max() > 2.0  # the group's rate ball (2.5/s), not the per-axis a_max (2), bound it
    # the command broke the ball often: the block acted, and direction was kept on the ball
    assert np.count_nonzero(np.hypot(c[:, 0], c[:, 1]) > 2.0) > 100
    assert x[1000, 0] == pytest.approx(np.sqrt(2.0))
    assert x[1000, 1] == pytest.approx(-np.sqrt(2.0))
    assert t[700] == t[699]
    assert x[700, 0] == x[699, 0]
    report = json.loads((rep / "report.json").read_text(encoding="utf-8"))
    (group,) = report["groups"]
    assert group["axes"] == ["vx", "vy"]
    assert group["over_nu_max_after"] == 0
    assert group["over_a_max_after"] == 0
    assert group["over_nu_max_before"] == int(np.count_nonzero(np.hypot(c[:, 0], c[:, 1]) > 2.0))
    assert group["max_norm_after"] == pytest.approx(norm.max())
    assert report["limits_hold"] is True
    assert report["nu_min"] == [-3.0, -3.0, -1.0, -1.0]


def test_scale_group_option_equals_the_block_with_the_group(tmp_path: Path) -> None:
    src, out = tmp_path / "sp.csv", tmp_path / "out.csv"
    t, c = _log(src, n=600, seed=9)
    args = [
        "scale",
        str(src),
        "--axes",
        ",".join(AXES),
        "--method",
        "II",
        "--nu-max",
        "3,3,2,1",
        "--a-max",
        "2,2,1,2",
        "--group",
        "vx,vy:2.0:2.5",
        "--max-gap",
        "0",
        "-o",
        str(out),
    ]
    assert main(args) == 0
    got = _read(out)
    x = np.column_stack([got[a] for a in AXES])
    lim = ScalingLimits(
        [3.0, 3.0, 2.0, 1.0],
        [2.0, 2.0, 1.0, 2.0],
        axes=AXES,
        groups=[{"axes": ["vx", "vy"], "nu_max": 2.0, "a_max": 2.5}],
    )
    block = VelocityScaler(lim, "II", t0=float(t[0] - (t[1] - t[0])))
    keep = np.r_[True, np.diff(t) > 0]  # the repeated stamp repeats the previous output
    want = block.run(t[keep], c[keep]).nu_s
    np.testing.assert_array_equal(x[keep], want)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--group", "vx,vy:2.0"], "--group = 'vx,vy:2.0' must be AXES:NU:A, e.g. vx,vy:2.0:2.5"),
        (["--group", "vx:2:2"], "--group = 'vx:2:2' names 1 axis; a group needs >= 2"),
        (
            ["--group", "vx,vq:2:2"],
            "--group: groups[0].axes[1] = 'vq' is not an axis of the "
            "limits (axes: vx, vy, vz, yaw_rate)",
        ),
        (
            ["--group", "vx,vy:fast:2"],
            "--group = 'vx,vy:fast:2': NU (the norm limit) = 'fast' is not a number",
        ),
        (["--group", "vx,vy:2:inf"], "must be finite"),
        (
            ["--group", "vx,vy:-1:2"],
            "--group: groups[0].nu_max = -1.0 must be finite and > 0 (vx, vy; m/s)",
        ),
        (["--group", "vx,,vy:1:1"], "an axis name is empty"),
        (
            ["--group", "vx,vy:1:1", "--group", "vy,vz:1:1"],
            "groups[1].axes[0] = 'vy' is already in groups[0]",
        ),
    ],
)
def test_group_option_errors_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    src = tmp_path / "sp.csv"
    _log(src, n=20)
    args = [
        "scale",
        str(src),
        "--axes",
        ",".join(AXES),
        "--nu-max",
        "3",
        "--a-max",
        "2",
        "-o",
        str(tmp_path / "o.csv"),
        *extra,
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("\n") == 1
    assert not (tmp_path / "o.csv").exists()


def test_axes_option_names_and_selects_the_columns(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "sp.csv"
    _log(src, n=30)
    out = tmp_path / "o.csv"
    # --axes alone picks the columns by their header names
    assert (
        main(
            ["scale", str(src), "--axes", "vy,vx", "--nu-max", "3", "--a-max", "2", "-o", str(out)]
        )
        == 0
    )
    assert out.read_text(encoding="utf-8").splitlines()[0].startswith("t,vy,vx,s_v")
    # with --fields it renames them (groups then use the new names)
    assert (
        main(
            [
                "scale",
                str(src),
                "--fields",
                "vx,vy",
                "--axes",
                "east,north",
                "--nu-max",
                "3",
                "--a-max",
                "2",
                "--group",
                "east,north:2:2.5",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    assert out.read_text(encoding="utf-8").splitlines()[0].startswith("t,east,north,s_v")
    capsys.readouterr()
    for extra, message in (
        (["--axes", "vx,vx"], "--axes = 'vx,vx': 'vx' is repeated"),
        (["--axes", "vx,,vy"], "--axes = 'vx,,vy': name 2 of 3 is empty"),
        (
            ["--fields", "vx,vy", "--axes", "a"],
            "--axes = 'a' has 1 name(s) but the log has 2 field(s) (vx, vy)",
        ),
        (["--axes", "vx,nope"], "missing column(s) nope"),
    ):
        code = main(["scale", str(src), *extra, "--nu-max", "3", "--a-max", "2", "-o", str(out)])
        assert code == 2
        assert message in capsys.readouterr().err
