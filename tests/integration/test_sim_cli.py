"""`velscale simulate` and `velscale table1` in-process with short horizons (MPLBACKEND=Agg)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from velscale.cli import main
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
    assert code == 2
    err = capsys.readouterr().err
    assert "diverged at t =" in err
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
