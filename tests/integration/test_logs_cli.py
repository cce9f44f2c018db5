"""`velscale scale` on flight logs: the shared PX4 ULog, synthetic ULog/tlog/DataFlash, Parquet,
irregular timing, the report checked against an independent computation, and the issue-12 items."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pyarrow")
pytest.importorskip("pyulog")
import pyarrow.parquet as pq

from velscale.cli import main
from velscale.errors import ConfigError, MissingExtraError
from velscale.logs import whatif
from velscale.logs.block import block_spec
from velscale.logs.synthetic import write_dataflash, write_tlog, write_ulog
from velscale.scaling import ScalingLimits, VelocityScaler

REPO = Path(__file__).resolve().parents[2]
SHARED_ULOG = REPO.parent / "shared" / "data" / "px4" / "sample_log_small.ulg"


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    lines = path.read_text(encoding="utf-8").splitlines()
    names = lines[0].split(",")
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return {n: data[:, i] for i, n in enumerate(names)}


def _reference(t: np.ndarray, cmd: np.ndarray, nu_max: Any, a_max: Any, t0: float) -> np.ndarray:
    """The block on the stream's k named axes, stepped sample by sample."""
    axes = tuple(f"f{i}" for i in range(cmd.shape[1]))
    block = VelocityScaler(ScalingLimits(nu_max, a_max, axes=axes), "I", t0=t0)
    return np.array([block.step(float(tk), c).nu_s for tk, c in zip(t, cmd, strict=True)])


def _independent_rates(t: np.ndarray, x: np.ndarray, x_prev0: np.ndarray, t0: float) -> np.ndarray:
    prev = np.vstack([x_prev0, x[:-1]])
    dt = np.diff(np.r_[t0, t])
    return np.abs(x - prev) / dt[:, None]


@pytest.mark.skipif(not SHARED_ULOG.exists(), reason=f"shared PX4 log absent: {SHARED_ULOG}")
def test_shared_px4_ulog_rates_setpoint_round_trip_and_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pyulog import ULog

    out, rep = tmp_path / "scaled.csv", tmp_path / "report"
    nu, a = [0.5, 0.5, 0.3], [2.0, 2.0, 1.0]
    code = main(
        [
            "scale",
            str(SHARED_ULOG),
            "--topic",
            "vehicle_rates_setpoint",
            "--nu-max",
            "0.5,0.5,0.3",
            "--a-max",
            "2,2,1",
            "-o",
            str(out),
            "--report",
            str(rep),
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "pitch" in text
    assert "longest" in text
    d = (
        ULog(str(SHARED_ULOG), message_name_filter_list=["vehicle_rates_setpoint"])
        .data_list[0]
        .data
    )
    t = d["timestamp"].astype(np.float64) * 1e-6
    cmd = np.column_stack([d[f].astype(np.float64) for f in ("roll", "pitch", "yaw")])
    got = _read_csv(out)
    np.testing.assert_array_equal(got["t"], t)
    t0 = t[0] - (t[1] - t[0])
    nu_s = np.column_stack([got[f] for f in ("roll", "pitch", "yaw")])
    np.testing.assert_array_equal(nu_s, _reference(t, cmd, nu, a, t0))
    report = json.loads((rep / "report.json").read_text(encoding="utf-8"))
    assert (rep / "report.png").read_bytes()[:4] == b"\x89PNG"
    rate_before = _independent_rates(t, cmd, np.zeros(3), t0)
    rate_after = _independent_rates(t, nu_s, np.zeros(3), t0)
    for i, ax in enumerate(report["axes"]):
        assert ax["max_rate_before"] == pytest.approx(rate_before[:, i].max(), rel=1e-12)
        assert ax["max_rate_after"] == pytest.approx(rate_after[:, i].max(), rel=1e-12)
        assert ax["max_rate_after"] <= a[i] * (1 + 1e-9)
        assert ax["over_a_max_before"] == int(np.count_nonzero(rate_before[:, i] > a[i]))
        assert ax["over_nu_max_before"] == int(np.count_nonzero(cmd[:, i] > nu[i]))
        assert ax["under_nu_min_before"] == int(np.count_nonzero(cmd[:, i] < -nu[i]))
        assert ax["over_nu_max_after"] == ax["under_nu_min_after"] == ax["over_a_max_after"] == 0
    pitch = report["axes"][1]
    assert pitch["over_nu_max_before"] + pitch["under_nu_min_before"] > 0  # |pitch| > 0.5 rad/s
    assert report["restarts"] == []
    assert report["rows"] == len(t) == 319


def _irregular_trajectory(n: int = 600, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    dt_us = rng.integers(15_000, 25_000, n)  # ~50 Hz with jitter
    dt_us[100] = 0  # a repeated timestamp
    dt_us[300] = 1_200_000  # a 1.2 s gap
    ts = (5_000_000 + np.cumsum(dt_us)).astype(np.uint64)
    vel = np.cumsum(rng.normal(scale=0.4, size=(n, 4)), axis=0).astype(np.float32)
    vel[200:205, 3] = np.nan  # yawspeed missing for five samples
    return ts, vel


def test_synthetic_ulog_trajectory_setpoint_with_repeats_gaps_and_nans(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ts, vel = _irregular_trajectory()
    log = write_ulog(
        tmp_path / "flight.ulg",
        {
            "trajectory_setpoint": {
                "timestamp": ts,
                "position": np.full((len(ts), 3), np.nan, np.float32),
                "velocity": vel[:, :3],
                "yawspeed": vel[:, 3],
            }
        },
    )
    out, rep = tmp_path / "scaled.parquet", tmp_path / "rep"
    assert (
        main(
            [
                "scale",
                str(log),
                "--nu-max",
                "3,3,2,1",
                "--a-max",
                "2,2,1,2",
                "-o",
                str(out),
                "--report",
                str(rep),
                "--max-gap",
                "0.5",
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "restarts after gaps > 0.5 s: 1" in printed
    report = json.loads((rep / "report.json").read_text(encoding="utf-8"))
    assert report["repeated_timestamps"] == 1
    assert report["repeated_rows"] == [100]
    assert report["missing_values_held"] == {
        "velocity[0]": 0,
        "velocity[1]": 0,
        "velocity[2]": 0,
        "yawspeed": 5,
    }
    (restart,) = report["restarts"]
    assert restart["row"] == 300
    assert restart["gap"] == pytest.approx(1.2)
    table = pq.read_table(out)
    assert table.column_names == [
        "t",
        "velocity[0]",
        "velocity[1]",
        "velocity[2]",
        "yawspeed",
        "s_v",
        "s_a",
        "amp_mask",
        "rate_mask",
    ]
    t = table.column("t").to_numpy()
    np.testing.assert_array_equal(t, ts.astype(np.float64) * 1e-6)
    s = np.column_stack([table.column(c).to_numpy() for c in table.column_names[1:5]])
    nu_max, a_max = np.array([3, 3, 2, 1.0]), np.array([2, 2, 1, 2.0])
    assert np.all(np.abs(s) <= nu_max)
    np.testing.assert_array_equal(s[100], s[99])  # no time passed: the output holds
    held = vel.astype(np.float64)
    held[200:205, 3] = held[199, 3]
    np.testing.assert_array_equal(s[300], np.clip(held[300], -nu_max, nu_max))  # restart
    # the rates, computed here independently, hold everywhere except across the gap
    dt = np.diff(t)
    step = np.flatnonzero((dt > 0) & (dt <= 0.5)) + 1
    rate = np.abs(s[step] - s[step - 1]) / dt[step - 1, None]
    assert np.all(rate <= a_max * (1 + 1e-9))
    for i, ax in enumerate(report["axes"]):
        assert ax["max_rate_after"] == pytest.approx(rate[:, i].max(), rel=1e-12)
        raw = np.abs(held[step, i] - held[step - 1, i]) / dt[step - 1]
        assert ax["max_rate_before"] == pytest.approx(
            max(raw.max(), abs(held[0, i]) / (dt[0])), rel=1e-9
        )


def test_tlog_set_position_target_round_trip(tmp_path: Path) -> None:
    pytest.importorskip("pymavlink")
    from pymavlink.dialects.v20 import common as mavlink

    rng = np.random.default_rng(1)
    n = 400
    t = 1.7e9 + np.cumsum(rng.uniform(0.015, 0.025, n))
    v = np.cumsum(rng.normal(scale=0.5, size=(n, 4)), axis=0).astype(np.float32)
    msgs = [
        (
            float(tk),
            mavlink.MAVLink_set_position_target_local_ned_message(
                k,
                1,
                1,
                1,
                0b0000_0101_1100_0111,
                0,
                0,
                0,
                *map(float, v[k, :3]),
                0,
                0,
                0,
                0,
                float(v[k, 3]),
            ),
        )
        for k, tk in enumerate(t)
    ]
    log = write_tlog(tmp_path / "flight.tlog", msgs)
    out = tmp_path / "out.csv"
    assert main(["scale", str(log), "--nu-max", "2", "--a-max", "1", "-o", str(out)]) == 0
    got = _read_csv(out)
    np.testing.assert_allclose(got["t"], t, rtol=0, atol=1e-6)  # the tlog stores µs
    nu_s = np.column_stack([got[c] for c in ("vx", "vy", "vz", "yaw_rate")])
    ref = _reference(
        got["t"],
        v.astype(np.float64),
        [2.0] * 4,
        [1.0] * 4,
        got["t"][0] - (got["t"][1] - got["t"][0]),
    )
    np.testing.assert_array_equal(nu_s, ref)


def test_dataflash_bin_round_trip(tmp_path: Path) -> None:
    pytest.importorskip("pymavlink")
    rng = np.random.default_rng(2)
    n = 300
    us = (10_000_000 + np.cumsum(rng.integers(9_000, 11_000, n))).astype(np.uint64)
    v = np.cumsum(rng.normal(scale=0.5, size=(n, 3)), axis=0).astype(np.float32)
    log = write_dataflash(
        tmp_path / "00000001.BIN", "VSET", us, {"VX": v[:, 0], "VY": v[:, 1], "YR": v[:, 2]}
    )
    out = tmp_path / "out.csv"
    assert (
        main(
            [
                "scale",
                str(log),
                "--message",
                "VSET",
                "--fields",
                "VX,VY,YR",
                "--nu-max",
                "1.5,1.5,0.5",
                "--a-max",
                "3",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    got = _read_csv(out)
    t = us.astype(np.float64) * 1e-6
    np.testing.assert_allclose(got["t"], t, rtol=1e-15)
    ref = _reference(t, v.astype(np.float64), [1.5, 1.5, 0.5], [3.0] * 3, t[0] - (t[1] - t[0]))
    np.testing.assert_array_equal(np.column_stack([got[c] for c in ("VX", "VY", "YR")]), ref)


def test_csv_and_parquet_in_and_out_agree(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    n = 500
    t = np.cumsum(rng.uniform(0.01, 0.03, n))
    c = rng.normal(size=(n, 4)) * 2
    src = tmp_path / "in.csv"
    src.write_text(
        "t,u,p,q,r\n"
        + "\n".join(
            ",".join(map(repr, [float(tk), *map(float, ck)])) for tk, ck in zip(t, c, strict=True)
        )
        + "\n"
    )
    import pyarrow as pa

    pq.write_table(
        pa.table({"t": t, "u": c[:, 0], "p": c[:, 1], "q": c[:, 2], "r": c[:, 3]}),
        tmp_path / "in.parquet",
    )
    lim = ["--nu-max", "1,0.5,0.5,0.5", "--a-max", "2,4,4,4"]
    assert main(["scale", str(src), *lim, "-o", str(tmp_path / "a.parquet")]) == 0
    assert main(["scale", str(tmp_path / "in.parquet"), *lim, "-o", str(tmp_path / "b.csv")]) == 0
    a = pq.read_table(tmp_path / "a.parquet").to_pydict()
    b = _read_csv(tmp_path / "b.csv")
    for k in ("t", "u", "p", "q", "r", "s_v", "s_a", "amp_mask", "rate_mask"):
        np.testing.assert_array_equal(np.asarray(a[k], dtype=float), b[k])


# -------------------------------------------------------------------------------------------------
# issue 12 items that live in `velscale scale`
def test_csv_comment_line_above_the_header_is_skipped(tmp_path: Path) -> None:
    plain, commented = tmp_path / "plain.csv", tmp_path / "commented.csv"
    body = "t,u,p,q,r\n0,2,0,0,0\n0.1,2,0.5,0,0\n0.2,2,1,0,0\n"
    plain.write_text(body, encoding="utf-8")
    commented.write_text("# flight 12, exported by hand\n\n" + body, encoding="utf-8")
    lim = ["--nu-max", "1", "--a-max", "2"]
    assert main(["scale", str(plain), *lim, "-o", str(tmp_path / "a.csv")]) == 0
    assert main(["scale", str(commented), *lim, "-o", str(tmp_path / "b.csv")]) == 0
    assert (tmp_path / "a.csv").read_text() == (tmp_path / "b.csv").read_text()


def test_csv_errors_name_the_file_line_below_a_commented_header(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "in.csv"
    src.write_text("# note\nt,u,p,q,r\n0,1,0,0,0\n# mid\n0.1,1,zz,0,0\n", encoding="utf-8")
    assert main(["scale", "--nu-max", "1", "--a-max", "1", str(src), "-o", "x.csv"]) == 2
    assert "line 5, column 'p' = 'zz' is not a number (rad/s)" in capsys.readouterr().err


@pytest.mark.parametrize("option", ["--nu-max", "--a-max"])
def test_nu_max_with_an_empty_field_is_an_error_not_silently_dropped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str
) -> None:
    src = tmp_path / "in.csv"
    src.write_text("t,u,p,q,r\n0,0,0,0,0\n1,0,0,0,0\n", encoding="utf-8")
    other = "--a-max" if option == "--nu-max" else "--nu-max"
    args = ["scale", option, "1,,0.5,0.5,0.5", other, "1", str(src), "-o", str(tmp_path / "o.csv")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert f"{option} = '1,,0.5,0.5,0.5': value 2 of 5 is empty" in err
    assert not (tmp_path / "o.csv").exists()


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_scale_on_a_long_log_shows_progress_on_a_terminal_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    n = 5000
    src = tmp_path / "in.csv"
    src.write_text("t,u,p,q,r\n" + "".join(f"{0.01 * (k + 1)!r},1,0,0,0\n" for k in range(n)))
    monkeypatch.setattr(whatif, "CHUNK", 1000)  # the 10⁶-row chunking, at a test's size
    lim = ["--nu-max", "1", "--a-max", "1"]
    assert main(["scale", str(src), *lim, "-o", str(tmp_path / "a.csv")]) == 0
    assert capsys.readouterr().err == ""  # not a terminal: silent
    tty = _Tty()
    monkeypatch.setattr("sys.stderr", tty)
    assert main(["scale", str(src), *lim, "-o", str(tmp_path / "b.csv")]) == 0
    shown = tty.getvalue()
    assert f"{n}/{n} (100.0 %)" in shown
    assert shown.endswith("\n")


# -------------------------------------------------------------------------------------------------
def test_limits_file_keys_of_issue_8_and_its_groups_are_read() -> None:
    base = {"axes": ["vx", "vy", "vz", "yaw_rate"], "nu_max": [3, 3, 2, 1], "a_max": [2, 2, 1, 2]}
    ok = block_spec(
        {
            "timeout": 0.5,
            "limits": {**base, "nu_min": [-3, -3, -1, -1], "a_decel": 3.0, "deadband": 0.1},
        }
    )
    assert ok.timeout == 0.5
    assert ok.axes == ("vx", "vy", "vz", "yaw_rate")
    np.testing.assert_array_equal(ok.limits.nu_min, [-3, -3, -1, -1])
    np.testing.assert_array_equal(ok.limits.a_decel, 3.0)
    np.testing.assert_array_equal(ok.limits.deadband, 0.1)
    groups = {"groups": [{"axes": ["vx", "vy"], "nu_max": 2.0, "a_max": 2.5}]}
    grouped = block_spec({"limits": {**base, **groups}})
    assert [g.index for g in grouped.limits.groups] == [(0, 1)]
    with pytest.raises(ConfigError, match=r"limits\.a_max\[1\] = -2.0 must be finite and > 0"):
        block_spec({"limits": {**base, "a_max": [2, -2, 1, 2]}})
    with pytest.raises(ConfigError, match="unknown key"):
        block_spec({"limits": {**base, "nu_mx": 1}})


def test_scale_takes_a_limits_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "in.csv"
    src.write_text("t,u,p,q,r\n0,2,0,0,0\n0.1,2,0,0,0\n0.2,2,0,0,0\n", encoding="utf-8")
    limits = tmp_path / "lim.toml"
    limits.write_text('method = "II"\n[limits]\nnu_max = [1, 1, 1, 1]\na_max = 1.0\n')
    assert (
        main(["scale", str(src), "--limits", str(limits), "-o", str(tmp_path / "o.csv"), "--json"])
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["method"] == "II"
    assert summary["limits_hold"]
    limits.write_text("[limits]\nnu_max = 1\na_max = 1\ngroups = [{axes = ['u', 'p']}]\n")
    assert main(["scale", str(src), "--limits", str(limits), "-o", str(tmp_path / "o.csv")]) == 2
    assert "limits.groups" in capsys.readouterr().err


def test_a_missing_extra_names_it(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import importlib

    real = importlib.import_module

    def fake(name: str, *a: Any) -> Any:
        if name.startswith("pyarrow"):
            raise ModuleNotFoundError(name)
        return real(name, *a)

    monkeypatch.setattr(importlib, "import_module", fake)
    from velscale.logs.files import read_log

    src = tmp_path / "in.csv"
    src.write_text("t,u,p,q,r\n0,0,0,0,0\n")
    with pytest.raises(MissingExtraError, match=r"pip install 'velscale\[logs\]'"):
        read_log(src)
