"""`velscale simulate` and `velscale table1` in-process with short horizons (MPLBACKEND=Agg)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from velscale.cli import main
from velscale.io import IncompleteRunWarning
from velscale.sim import SimResult

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_simulate_writes_result_summary_and_figure(tmp_path, capsys):
    out = tmp_path / "sim"
    code = main(["simulate", "--scenario", "paper-simulation", "--method", "II", "--t-end", "6",
                 "--out", str(out), "--json"])  # fmt: skip
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["method"] == "II"
    assert summary["n_samples"] == 601
    for name in ("paper-simulation_II.npz", "paper-simulation_II.json", "paper-simulation_II.png"):
        assert (out / name).stat().st_size > 0
    assert (out / "paper-simulation_II.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = SimResult.load(out / "paper-simulation_II.npz")
    assert r.scenario.t_end == 6.0


@pytest.mark.parametrize("example", sorted(p.name for p in EXAMPLES.glob("*.toml")))
def test_simulate_every_example_config(tmp_path, capsys, example):
    code = main(["simulate", "--config", str(EXAMPLES / example), "--t-end", "5.5",
                 "--out", str(tmp_path), "--no-plot"])  # fmt: skip
    assert code == 0
    assert "J_p" in capsys.readouterr().out
    assert len(list(tmp_path.glob("*.npz"))) == 1


def test_simulate_bad_config_is_a_clear_error(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('base = "paper-simulation"\n[gains]\nkp = 2\n', encoding="utf-8")
    code = main(["simulate", "--config", str(cfg), "--out", str(tmp_path / "o")])
    assert code == 2
    err = capsys.readouterr().err
    assert "unknown key 'gains.kp' (did you mean 'k_p'?)" in err
    assert not (tmp_path / "o").exists()


def test_simulate_divergence_keeps_partial(tmp_path, capsys):
    cfg = tmp_path / "div.toml"
    cfg.write_text(
        'base = "paper-simulation"\n[disturbance]\ntau_dist = [0, 0, 0, 0, 400, 0]\n',
        encoding="utf-8",
    )
    code = main(["simulate", "--config", str(cfg), "--t-end", "8", "--out", str(tmp_path)])
    assert code == 1  # a runtime failure, not bad input
    err = capsys.readouterr().err
    assert "diverged at t =" in err
    with pytest.warns(IncompleteRunWarning, match="'failed'"):  # the folder's manifest says so
        part = SimResult.load(tmp_path / "paper-simulation_I_partial.npz")
    assert part.status == "diverged"


def test_table1_json_and_files(tmp_path, capsys):
    code = main(["table1", "--json", "--t-end", "12", "--out", str(tmp_path)])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["methods"]) == {"I", "II", "saturation"}
    keys = {"J_p_5_50", "J_o_5_50", "J_p_30_50", "J_o_30_50", "J_tau_5_50", "tau_peak", "wall_s"}
    for row in data["methods"].values():
        assert keys <= set(row)
    assert data["methods"]["saturation"]["tau_peak"] > 5 * data["methods"]["I"]["tau_peak"]
    for name in ("table1.json", "table1_comparison.png", "table1_method_I.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_table1_prints_without_writing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["table1", "--t-end", "8"]) == 0
    text = capsys.readouterr().out
    assert "| I | velscale |" in text
    assert "| | paper | 2.159" in text
    assert list(tmp_path.iterdir()) == []


def test_simulate_name_cannot_write_outside_out(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "esc.toml").write_text(
        'base = "paper-simulation"\nname = "../escape"\n', encoding="utf-8"
    )
    code = main(["simulate", "--config", "esc.toml", "--t-end", "5.5", "--out", "o_esc"])
    assert code == 2
    err = capsys.readouterr().err
    assert "esc.toml: name = '../escape' must be" in err
    assert len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["esc.toml"]
    assert not list(tmp_path.parent.glob("escape_*"))


def test_file_stem_keeps_files_inside_out():
    from velscale.cli.simulation_cmds import _file_stem

    assert _file_stem("paper-simulation", "II") == "paper-simulation_II"
    assert _file_stem("../../etc/x", "I") == "_.._etc_x_I"
    assert _file_stem("..", "") == "_"
    assert _file_stem("") == "run"
    assert "/" not in _file_stem("a/b\\c", "I")


def test_simulate_huge_horizon_is_a_clear_error(tmp_path, capsys):
    code = main(["simulate", "--t-end", "1e12", "--out", str(tmp_path / "x")])
    assert code == 2
    err = capsys.readouterr().err
    assert "gives 1e+14 control samples, more than 5e+07" in err
    assert "GB" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    "argv", [["simulate", "--out", ""], ["table1", "--out", ""], ["simulate", "--out", "  "]]
)
def test_empty_out_is_rejected(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert "argument --out: must not be empty" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_out_that_is_a_file_is_rejected(tmp_path, capsys):
    f = tmp_path / "file.txt"
    f.write_text("x", encoding="utf-8")
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--out", str(f)])
    assert info.value.code == 2
    assert "exists and is not a folder" in capsys.readouterr().err


def test_simulate_missing_or_folder_config_is_bad_input(tmp_path, capsys):
    assert main(["simulate", "--config", str(tmp_path / "nope.toml"), "--out", str(tmp_path)]) == 2
    assert "No such file or directory" in capsys.readouterr().err
    assert main(["simulate", "--config", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "Is a directory" in capsys.readouterr().err


@pytest.mark.parametrize("t_end", ["5.005", "5.0", "3"])
def test_table1_too_short_horizon_is_a_clear_error(capsys, t_end):
    assert main(["table1", "--t-end", t_end]) == 2
    err = capsys.readouterr().err
    assert f"--t-end = {float(t_end)!r} must be >= T_start + 2*dt = 5.02 (s)" in err


def test_table1_short_horizon_reports_its_windows(capsys):
    from velscale.sim import paper_simulation, simulate

    assert main(["table1", "--json", "--t-end", "8"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["paper_windows"] is False
    assert data["windows"]["5_50"] == [5.0, 8.0]
    lo, hi = data["windows"]["30_50"]
    assert 5.0 < lo < hi == 8.0
    r = simulate(paper_simulation("I", t_end=8.0))
    row = data["methods"]["I"]
    assert row["J_p_5_50"] == r.metrics(5.0, 8.0).J_p
    assert row["J_o_30_50"] == r.metrics(lo, hi).J_o
    assert main(["table1", "--t-end", "8"]) == 0
    text = capsys.readouterr().out
    assert "J_p^{5,8}" in text
    assert "J_p^{5,50}" not in text
    assert "short horizon: velscale rows over [5, 8] and" in text


def test_table1_full_horizon_uses_the_paper_windows():
    from velscale.cli.simulation_cmds import PAPER_WINDOWS, format_table1, table1_windows

    assert table1_windows(5.0, 50.0) == PAPER_WINDOWS
    assert table1_windows(5.0, 60.0) == PAPER_WINDOWS
    assert table1_windows(5.0, 14.0) == {"5_50": (5.0, 14.0), "30_50": (10.0, 14.0)}
    row = {k: 1.0 for k in ("J_p_5_50", "J_o_5_50", "J_p_30_50", "J_o_30_50", "J_tau_5_50")}
    text = format_table1({"I": {**row, "tau_peak": 10.0}})
    assert "J_p^{5,50}" in text
    assert "J_o^{30,50}" in text
    assert "short horizon" not in text


def test_table1_fit_setup_is_labelled_inferred_and_reads_e_o_against_the_aim(capsys):
    from velscale.sim import paper_simulation, simulate
    from velscale.sim.paper import TABLE1_FIT

    assert main(["table1", "--setup", "table1-fit", "--json", "--t-end", "6"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["setup"] == "table1-fit"
    assert data["inferred"] is True
    assert data["orientation"] == "aim"
    assert data["setup_parameters"] == TABLE1_FIT
    assert data["scenario"] == "paper-simulation-table1-fit"
    r = simulate(paper_simulation("saturation", setup="table1-fit", t_end=6.0))
    assert data["methods"]["saturation"]["J_o_5_50"] == r.metrics(5.0, 6.0, orientation="aim").J_o
    assert main(["table1", "--setup", "table1-fit", "--t-end", "6"]) == 0
    assert "INFERRED, not stated by the paper" in capsys.readouterr().out


def test_table1_spec_setup_keeps_the_tangent_reading(capsys):
    assert main(["table1", "--json", "--t-end", "6"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["setup"] == "spec"
    assert data["inferred"] is False
    assert data["orientation"] == "tangent"
    assert "setup_parameters" not in data
    assert main(["table1", "--json", "--t-end", "6", "--orientation", "aim"]) == 0
    aim = json.loads(capsys.readouterr().out)
    assert aim["methods"]["I"]["J_p_5_50"] == data["methods"]["I"]["J_p_5_50"]
    assert aim["methods"]["I"]["J_o_5_50"] != data["methods"]["I"]["J_o_5_50"]
