"""Readers, the what-if engine and the limits-file adapter of `velscale.logs`, hand-made cases."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyarrow")

from velscale.errors import ConfigError, ValidationError
from velscale.logs import files
from velscale.logs.block import block_spec, spec_from_options
from velscale.logs.files import read_log
from velscale.logs.whatif import axis_report, run_whatif

BODY = "0,1,0,0,0\n0.1,2,0.5,0,0\n0.2,3,1,0,0\n0.3,4,1.5,0,0\n"


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_csv_fast_path_and_fallback_parser_agree(tmp_path: Path) -> None:
    plain = read_log(_write(tmp_path, "a.csv", "t,u,p,q,r\n" + BODY))
    # a comment with exactly as many commas as the header makes pyarrow fail: the plain parser reads it
    odd = read_log(
        _write(
            tmp_path, "b.csv", "t,u,p,q,r\n0,1,0,0,0\n# a,b,c,d,e\n   \n" + BODY.split("\n", 1)[1]
        )
    )
    np.testing.assert_array_equal(plain.t, odd.t)
    np.testing.assert_array_equal(plain.command, odd.command)
    assert plain.where(2) == "line 4"
    assert odd.where(2) == "line 6"


def test_csv_missing_cells_are_nan_and_quoted_text_is_ignored(tmp_path: Path) -> None:
    s = read_log(_write(tmp_path, "a.csv", 't,u,p,q,r,note\n0,1,,0,0,"a, b"\n0.1,NA,1,0,0,x\n'))
    assert np.isnan(s.command[0, 1])
    assert np.isnan(s.command[1, 0])
    assert s.command[1, 1] == 1.0


def test_csv_size_estimate_too_low_grows_the_buffer(tmp_path: Path) -> None:
    wide = "t,u,p,q,r,pad\n" + "".join(f"{k},1,2,3,4,{'x' * 3000}\n" for k in range(20))
    narrow = "".join(f"{k + 20},1,2,3,4,y\n" for k in range(20_000))
    s = read_log(_write(tmp_path, "a.csv", wide + narrow))
    assert s.n == 20_020
    np.testing.assert_array_equal(s.t, np.arange(20_020.0))
    np.testing.assert_array_equal(s.command[-1], [1, 2, 3, 4])


@pytest.mark.parametrize("read_all_bytes", [0, 1 << 28])
def test_csv_read_in_one_call_or_block_by_block_gives_the_same_arrays(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, read_all_bytes: int
) -> None:
    """A log up to `_csv.READ_ALL_BYTES` is parsed in one pyarrow call, a larger one streamed: the
    same values either way (blank lines, missing cells and many blocks included)."""
    from velscale.logs import _csv

    rng = np.random.default_rng(3)
    values = rng.normal(size=(30_000, 5))
    lines = [",".join(repr(float(v)) for v in row) for row in values]
    lines[7] = lines[7].split(",", 1)[0] + ",,1,NA,2"
    text = "t,u,p,q,r\n" + "\n".join(lines[:100]) + "\n\n" + "\n".join(lines[100:]) + "\n"
    path = _write(tmp_path, "a.csv", text)
    monkeypatch.setattr(_csv, "_CSV_BLOCK", 1 << 16)  # several blocks
    monkeypatch.setattr(_csv, "READ_ALL_BYTES", read_all_bytes)
    s = read_log(path)
    expected = values.copy()
    expected[7, 1:] = [np.nan, 1.0, np.nan, 2.0]
    np.testing.assert_array_equal(s.t, expected[:, 0])
    np.testing.assert_array_equal(s.command, expected[:, 1:])
    assert s.command.flags.c_contiguous


def test_format_by_suffix_or_option(tmp_path: Path) -> None:
    assert files.detect_format(Path("x.ULG")) == "ulog"
    assert files.detect_format(Path("x.bin")) == "dataflash"
    assert files.detect_format(Path("x.log"), "csv") == "csv"
    with pytest.raises(ValidationError, match=r"unknown log suffix '\.log'; give --format"):
        files.detect_format(Path("x.log"))
    with pytest.raises(ValidationError, match="--format = 'xml' must be one of"):
        files.detect_format(Path("x.csv"), "xml")


def test_parquet_missing_column_names_what_the_file_has(tmp_path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = tmp_path / "a.parquet"
    pq.write_table(pa.table({"t": [0.0, 1.0], "u": [1.0, 2.0]}), p)
    with pytest.raises(ValidationError, match=r"missing column\(s\) p, q, r; the file has t, u"):
        read_log(p)


def test_ulog_without_the_topic_suggests_the_setpoint_topics(tmp_path: Path) -> None:
    pytest.importorskip("pyulog")
    from velscale.logs.synthetic import write_ulog

    ts = np.arange(1, 11, dtype=np.uint64) * 10_000
    p = write_ulog(
        tmp_path / "a.ulg",
        {
            "vehicle_rates_setpoint": {
                "timestamp": ts,
                "roll": np.zeros(10, np.float32),
                "pitch": np.zeros(10, np.float32),
                "yaw": np.zeros(10, np.float32),
            }
        },
    )
    with pytest.raises(
        ValidationError,
        match=r"no data for topic 'trajectory_setpoint'; give --topic, "
        "e.g. vehicle_rates_setpoint",
    ):
        read_log(p)
    s = read_log(p, topic="vehicle_rates_setpoint")
    assert s.fields == ("roll", "pitch", "yaw")
    np.testing.assert_allclose(s.t, ts * 1e-6)
    with pytest.raises(
        ValidationError, match="has no field\\(s\\) thrust; it has roll, pitch, yaw"
    ):
        read_log(p, topic="vehicle_rates_setpoint", fields=("thrust",))


def _spec(k: int = 2) -> object:
    return spec_from_options(("a", "b", "c", "d")[:k], [1.0], [1.0], "I")


def test_whatif_gap_restarts_from_the_clipped_logged_value() -> None:
    t = np.array([0.1, 0.2, 2.0, 2.1])
    c = np.array([[0.5, 0.0], [0.5, 0.0], [3.0, -0.2], [3.0, -0.2]])
    w = run_whatif(_spec(), t, c, where=lambda k: f"row {k}", max_gap=0.5)
    assert w.restarts == [{"row": 2, "t_before": 0.2, "t_after": 2.0, "gap": pytest.approx(1.8)}]
    np.testing.assert_array_equal(w.nu_s[2], [1.0, -0.2])  # clipped into D_ν
    assert w.amp_mask[2] == 1  # axis 0 was clipped
    assert np.isnan(w.dt[2])
    rep = axis_report(_spec(), w)
    assert rep[0]["over_nu_max_before"] == 2
    assert rep[0]["over_nu_max_after"] == 0


def test_whatif_rejects_backwards_time_and_a_single_timestamp() -> None:
    with pytest.raises(
        ValidationError, match=r"row 2, t = 0.1 must not be earlier than the previous"
    ):
        run_whatif(_spec(), np.array([0.0, 0.2, 0.1]), np.zeros((3, 2)), where=lambda k: f"row {k}")
    with pytest.raises(ValidationError, match="one timestamp only; give --dt S"):
        run_whatif(_spec(), np.array([0.0, 0.0]), np.zeros((2, 2)), where=lambda k: f"row {k}")
    with pytest.raises(ValidationError, match=r"row 1, column 'b' = inf must be finite"):
        run_whatif(
            _spec(),
            np.array([0.0, 0.1]),
            np.array([[0, 0], [0, np.inf]]),
            where=lambda k: f"row {k}",
        )


def test_whatif_longest_stretch_and_time_fractions_by_hand() -> None:
    # axis a: commanded 2 (limit 1) for rows 1-3, 0 otherwise; a_max huge so only amplitude acts
    spec = spec_from_options(("a",), [1.0], [1e6], "I")
    t = np.array([0.1, 0.2, 0.4, 0.5, 0.6])
    c = np.array([[0.0], [2.0], [2.0], [2.0], [0.0]])
    w = run_whatif(spec, t, c, where=str)
    (rep,) = axis_report(spec, w)
    assert rep["longest_limited_s"] == pytest.approx(0.1 + 0.2 + 0.1)  # intervals of rows 1-3
    assert rep["longest_limited_from_t"] == 0.2
    assert rep["time_amplitude_limited"] == pytest.approx(0.4 / 0.6)
    assert rep["max_abs_before"] == 2.0
    assert rep["max_abs_after"] == 1.0


def test_block_spec_errors_name_the_key() -> None:
    lim = {"nu_max": 1.0, "a_max": 1.0}
    with pytest.raises(ConfigError, match=r"limits\.axes has 64 names; the block scales 1 to 63"):
        block_spec({"limits": {**lim, "axes": [f"a{i}" for i in range(64)]}})
    with pytest.raises(ConfigError, match="repeats a name"):
        block_spec({"limits": {**lim, "axes": ["a", "a"]}})
    with pytest.raises(ConfigError, match=r"limits\.units = \['m/s'\] must be 2 strings"):
        block_spec({"limits": {**lim, "axes": ["a", "b"], "units": ["m/s"]}})
    with pytest.raises(ConfigError, match=r"timeout = -1\.0 must be finite and > 0"):
        block_spec({"timeout": -1.0, "limits": {**lim, "axes": ["a"]}})
    with pytest.raises(ConfigError, match="method = 'III'"):
        block_spec({"method": "III", "limits": {**lim, "axes": ["a"]}})


def test_guard_endpoint_syntax_is_checked() -> None:
    pytest.importorskip("pymavlink")
    from velscale.guard import open_endpoint

    with pytest.raises(ValidationError, match="must be udpin:HOST:PORT, udpout:HOST:PORT, tcpin"):
        open_endpoint("udpbcast:127.0.0.1:5760")
    with pytest.raises(ValidationError, match="port 70000 must be <= 65535"):
        open_endpoint("udpout:127.0.0.1:70000")
