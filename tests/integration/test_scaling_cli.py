"""`velscale scale` and `velscale figure3` run in-process through `velscale.cli.main`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from velscale.cli import main
from velscale.scaling import ScalingLimits, VelocityScaler

LIMITS = ["--nu-max", "1,0.5,0.5,0.5", "--a-max", "2,4,4,4"]


def _write_log(path: Path, n: int = 200, seed: int = 5) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.005, 0.03, n))  # a jittery sampling interval
    cmd = np.cumsum(rng.normal(scale=0.3, size=(n, 4)), axis=0)
    rows = ["r,extra,t,q,p,u"]  # any column order; unknown columns ignored
    rows += [
        ",".join(repr(float(v)) for v in (c[3], 7, tk, c[2], c[1], c[0]))
        for tk, c in zip(t, cmd, strict=True)
    ]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return t, cmd


def _read(path: Path) -> dict[str, np.ndarray]:
    lines = path.read_text(encoding="utf-8").splitlines()
    names = lines[0].split(",")
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return {n: data[:, i] for i, n in enumerate(names)}


@pytest.mark.parametrize("method", ["I", "II", "saturation"])
def test_scale_round_trips_a_csv(
    tmp_path: Path, method: str, capsys: pytest.CaptureFixture[str]
) -> None:
    src, dst = tmp_path / "log.csv", tmp_path / "out" / "scaled.csv"
    t, cmd = _write_log(src)
    assert main(["scale", "--method", method, *LIMITS, str(src), "-o", str(dst)]) == 0
    assert "wrote" in capsys.readouterr().out
    out = _read(dst)
    assert list(out) == ["t", "u", "p", "q", "r", "s_v", "s_a", "amp_mask", "rate_mask"]
    np.testing.assert_array_equal(out["t"], t)
    lim = ScalingLimits([1, 0.5, 0.5, 0.5], [2, 4, 4, 4])
    block = VelocityScaler(lim, method, t0=t[0] - (t[1] - t[0]))
    ref = [block.step(float(tk), c) for tk, c in zip(t, cmd, strict=True)]
    nu = np.column_stack([out[a] for a in "upqr"])
    np.testing.assert_array_equal(nu, [r.nu_s for r in ref])  # repr round-trips exactly
    np.testing.assert_array_equal(out["rate_mask"], [r.rate_mask for r in ref])
    np.testing.assert_array_equal(out["s_v"], [r.s_v for r in ref])
    assert np.all(np.abs(nu) <= lim.nu_max)


def test_scale_with_dt_and_json_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src, dst = tmp_path / "log.csv", tmp_path / "scaled.csv"
    src.write_text("u,p,q,r\n2,0,0,0\n2,0,0,0\n2,0,0,0\n", encoding="utf-8")
    code = main(
        ["scale", "--method", "I", "--nu-max", "1", "--a-max", "1", "--dt", "0.1", "--json",
         "--initial", "0.5,0,0,0", str(src), "-o", str(dst)]
    )  # fmt: skip
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["rows"] == 3
    assert summary["method"] == "I"
    assert summary["limits_hold"] is True
    assert summary["rate_limited_rows"] == 3
    assert summary["max_rate"]["u"] == pytest.approx(1.0)
    out = _read(dst)
    np.testing.assert_allclose(out["u"], [0.6, 0.7, 0.8])
    np.testing.assert_allclose(out["t"], [0.0, 0.1, 0.2])


@pytest.mark.parametrize(
    ("content", "extra", "message"),
    [
        ("t,u,p,q\n0,1,1,1\n", [], "missing column(s) r"),
        ("u,p,q,r\n0,1,1,1\n0,1,1,1\n", [], "no 't' column; add one or give --dt S"),
        (
            "t,u,p,q,r\n0,1,1,1,1\n0.1,1,inf,1,1\n",
            [],
            "line 3, column 'p' = inf must be finite (rad/s)",
        ),
        (
            "t,u,p,q,r\n0.1,1,1,1,1\n0,1,1,1,1\n",
            [],
            "line 3, t = 0.0 must not be earlier than the previous row's t = 0.1",
        ),
        ("t,u,p,q,r\n0,1,1,1,1\n", [], "one row only; give --dt S"),
        ("t,u,p,q,r\n", [], "no data rows"),
        ("", [], "empty file"),
        ("t,u,p,q,r\n0,1,x,1,1\n", [], "line 2, column 'p' = 'x' is not a number (rad/s)"),
        (
            "t,u,p,q,r\n0,1,0,0,0\n0.1,1,0,0\n",
            [],
            "line 3 has 4 field(s) but the header (line 1) has 5",
        ),
        ("t,u,p,q,r\n\n# note\n0,1,0,0,0\n0.1,1,x,0,0\n", [], "line 5, column 'p' = 'x' is not a"),
        (
            "t,u,p,q,r\n0,1,0,0,0\n0,1,0,0,0\n",
            ["--dt", "1e308"],
            "--dt = 1e+308 s is too large for",
        ),
        (
            "t,u,p,q,r\n0,1,0,0,0\n",
            ["--dt", "1e-320"],
            "--dt = 1e-320 must be >= 2.2250738585072014e-308",
        ),
        (
            "t,u,p,q,r\n0,1,0,0,0\n1e-320,1,0,0,0\n",
            [],
            "line 3: t - previous t = 1e-320 must be >=",
        ),
        ("t;u;p;q;r\n0;1;0;0;0\n", [], "(velscale reads comma-separated files)"),
        ("t,u,u,p,q,r\n0,1,1,0,0,0\n", [], "line 1, column 'u' appears twice"),
        (
            "t,u,p,q,r\n0,1,1,1,1\n0.1,1,1,1,1\n",
            ["--method", "III"],
            "method = 'III' must be one of 'I', 'II', 'saturation', 'none'",
        ),
        (
            "t,u,p,q,r\n0,1,1,1,1\n0.1,1,1,1,1\n",
            ["--initial", "5,0,0,0"],
            "must lie in the amplitude box",
        ),
        ("t,u,p,q,r\n0,1,1,1,1\n0.1,1,1,1,1\n", ["--dt", "-1"], "--dt = -1.0 must be > 0 (s)"),
    ],
)
def test_scale_errors_are_one_line_on_stderr(  # type: ignore[no-untyped-def]
    tmp_path: Path, capsys, content: str, extra: list[str], message: str
) -> None:
    src, dst = tmp_path / "in.csv", tmp_path / "out.csv"
    src.write_text(content, encoding="utf-8")
    assert main(["scale", *LIMITS, *extra, str(src), "-o", str(dst)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("velscale scale: error: ")
    assert message in err
    assert err.count("\n") == 1
    assert not dst.exists()  # nothing half-written


def test_scale_bad_limits_and_missing_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "in.csv"
    src.write_text("t,u,p,q,r\n0,0,0,0,0\n1,0,0,0,0\n", encoding="utf-8")
    assert main(["scale", "--nu-max", "1,0", "--a-max", "1", str(src), "-o", "x.csv"]) == 2
    assert "--nu-max = '1,0' must have 1 or 4 value(s)" in capsys.readouterr().err
    assert main(["scale", "--nu-max", "1,1,0,1", "--a-max", "1", str(src), "-o", "x.csv"]) == 2
    assert "nu_max[2] = 0.0 must be finite and > 0 (rad/s)" in capsys.readouterr().err
    assert main(["scale", *LIMITS, str(tmp_path / "nope.csv"), "-o", "x.csv"]) == 2  # bad input
    assert "No such file" in capsys.readouterr().err


def test_figure3_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    dst = tmp_path / "fig3.png"
    assert main(["figure3", "-o", str(dst)]) == 0
    assert dst.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert dst.stat().st_size > 20_000
    custom = tmp_path / "fig3b.svg"
    assert (
        main(["figure3", "-o", str(custom), "--nu-c", "2,2", "--prev", "0,0", "--dt", "0.05"]) == 0
    )
    assert custom.read_text(encoding="utf-8").lstrip().startswith("<?xml")
    assert main(["figure3", "-o", str(custom), "--nu-c", "2"]) == 2
    assert "--nu-c = '2' must have 2 value(s)" in capsys.readouterr().err


def test_python_dash_m_entry_point_lists_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "scale" in out
    assert "figure3" in out


def test_scale_reads_text_columns_bom_quotes_and_blank_lines(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plain, odd = tmp_path / "plain.csv", tmp_path / "odd.csv"
    plain.write_text("t,u,p,q,r\n0,2,0,0,0\n0.1,2,0.5,0,0\n0.2,2,1,0,0\n", encoding="utf-8")
    odd.write_bytes(
        '\ufeff"t", "u","p","q","r",mode\r\n0,2,0,0,0,auto\r\n\r\n# a comment\r\n'
        '0.1,2,0.5,0,0,"manual, slow"\r\n0.2,2,1,0,0,auto\r\n'.encode()
    )
    outs = []
    for src in (plain, odd):
        dst = tmp_path / f"{src.stem}.out.csv"
        assert main(["scale", *LIMITS, str(src), "-o", str(dst)]) == 0
        outs.append(dst.read_text(encoding="utf-8"))
    assert outs[0] == outs[1]
    capsys.readouterr()


def test_figure3_errors_name_the_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dst = tmp_path / "f.png"
    assert main(["figure3", "-o", str(dst), "--nu-c", "5,5", "--prev", "2,0"]) == 2
    err = capsys.readouterr().err
    assert (
        "--prev = 2.0,0.0: u = 2.0 must lie in the amplitude box [-1.0, 1.0] of the default" in err
    )
    assert "nubar_s_prev" not in err
    assert main(["figure3", "-o", str(dst), "--nu-max=0,1"]) == 2
    assert "--nu-max = '0,1': u = 0.0 must be > 0 (m/s)" in capsys.readouterr().err
    assert main(["figure3", "-o", str(dst), "--nu-c", "nan,1"]) == 2
    assert "--nu-c = 'nan,1' must be finite numbers" in capsys.readouterr().err
    assert not dst.exists()
