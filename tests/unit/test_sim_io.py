"""SimResult: save/load round trip (NPZ + JSON meta, atomic, no pickle) and summaries."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from velscale.errors import ValidationError
from velscale.sim import SimResult, paper_experiment, paper_simulation, simulate
from velscale.sim.results import ARRAYS


@pytest.fixture(scope="module")
def short_run():
    return simulate(paper_simulation("II", t_end=6.0, tau_dist=[0.1, 0, 0, 0, 0, 0]))


def test_result_shapes(short_run):
    r = short_run
    assert r.n == 601
    for name, (tail, _) in ARRAYS.items():
        assert getattr(r, name).shape == (r.n, *tail), name
    assert r.t[-1] == pytest.approx(6.0)
    assert r.active.sum() == 101


def test_save_load_round_trip(tmp_path, short_run):
    path = short_run.save(tmp_path / "run.npz")
    again = SimResult.load(path)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(again, name), getattr(short_run, name))
    assert again.scenario.to_dict() == short_run.scenario.to_dict()
    assert again.status == "ok"
    assert again.metrics(5, 6) == short_run.metrics(5, 6)
    # the file is a plain NPZ: arrays and a JSON meta entry, loadable without pickle
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(bytes(data["meta"]).decode())
    assert meta["format"] == "velscale.SimResult"
    assert meta["scenario"]["method"] == "II"
    assert not list(tmp_path.glob(".run.npz.*"))  # no temporary file left behind


def test_save_load_experiment_with_noise(tmp_path):
    r = simulate(paper_experiment("I", t_end=1.0, t_start=0.5, seed=4))
    again = SimResult.load(r.save(tmp_path / "exp.npz"))
    np.testing.assert_array_equal(again.eta_meas, r.eta_meas)
    assert again.scenario.noise.position_std == 1e-3
    assert again.scenario.jitter.kind == "normal"


def test_load_rejects_other_files(tmp_path):
    np.savez(tmp_path / "x.npz", a=np.zeros(3))
    with pytest.raises(ValidationError, match="not a velscale result"):
        SimResult.load(tmp_path / "x.npz")
    bad = tmp_path / "y.npz"
    meta = {"format": "velscale.SimResult", "format_version": 99}
    np.savez(bad, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8))
    with pytest.raises(ValidationError, match="format_version = 99"):
        SimResult.load(bad)
    assert zipfile.is_zipfile(bad)


def test_summary_and_metrics_defaults(short_run):
    s = short_run.summary()
    assert s["method"] == "II"
    assert s["n_samples"] == 601
    assert "5_6" in s["metrics"]
    assert len(s["max_abs_rate_nubar_s"]) == 4
    m = short_run.metrics()
    assert (m.T1, m.T2) == (5.0, 6.0)
    json.dumps(s)


def _entries(path):
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _meta_bytes(meta):
    return np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)


@pytest.fixture
def saved(tmp_path, short_run):
    return _entries(short_run.save(tmp_path / "run.npz"))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            lambda e: {"eta": e["eta"][:, :3]},
            r"eta must have shape \(N, 6\) with N = len\(t\) = 601, got \(601, 3\)",
        ),
        (
            lambda e: {"t": e["t"][:-1]},
            r"dt must have shape \(N,\) with N = len\(t\) = 600, got \(601,\)",
        ),
        (lambda e: {"t": e["t"][:, None]}, r"t must have shape \(N,\)"),
        (lambda e: {"nubar_s": e["nubar_s"][:10]}, r"nubar_s must have shape \(N, 4\)"),
        (lambda e: {"s_v": np.array(["a"] * 601)}, r"s_v must hold numbers, got dtype <U1"),
        (lambda e: {"amp_mask": e["s_v"]}, r"amp_mask must hold integers, got dtype float64"),
        (lambda e: {"meta": np.frombuffer(b"{x", dtype=np.uint8)}, r"meta is not UTF-8 JSON"),
        (lambda e: {"meta": np.frombuffer(b"\xff\xfe", dtype=np.uint8)}, r"meta is not UTF-8 JSON"),
    ],
)
def test_load_checks_every_array_and_the_meta(tmp_path, saved, change, message):
    path = tmp_path / "bad.npz"
    np.savez(path, **{**saved, **change(saved)})
    with pytest.raises(ValidationError, match=message) as info:
        SimResult.load(path)
    assert str(info.value).startswith(f"{path}: ")


@pytest.mark.parametrize("key", ["status", "message", "scenario"])
def test_load_names_a_missing_meta_field(tmp_path, saved, key):
    meta = json.loads(bytes(saved["meta"]).decode())
    del meta[key]
    path = tmp_path / "bad.npz"
    np.savez(path, **{**saved, "meta": _meta_bytes(meta)})
    with pytest.raises(ValidationError, match=rf"bad\.npz: meta\.{key} must be .*, got missing"):
        SimResult.load(path)


def test_load_wraps_a_bad_scenario_with_the_file(tmp_path, saved):
    meta = json.loads(bytes(saved["meta"]).decode())
    meta["scenario"]["name"] = "../escape"
    meta["scenario"]["limits"]["nu_max"] = [1e-310, 1, 1, 1]
    path = tmp_path / "bad.npz"
    np.savez(path, **{**saved, "meta": _meta_bytes(meta)})
    with pytest.raises(
        ValidationError, match=r"bad\.npz: meta\.scenario: limits\.nu_max\[0\] = 1e-310"
    ):
        SimResult.load(path)


def test_load_rejects_non_npz_files_clearly(tmp_path, short_run):
    text = tmp_path / "notes.npz"
    text.write_text("hello\n", encoding="utf-8")
    with pytest.raises(
        ValidationError, match=r"notes\.npz: not a velscale result \(not an NPZ archive\)"
    ):
        SimResult.load(text)
    npy = tmp_path / "a.npy"
    np.save(npy, np.zeros(3))
    with pytest.raises(ValidationError, match="not an NPZ archive"):
        SimResult.load(npy)
    good = short_run.save(tmp_path / "run.npz").read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good[: len(good) // 2])
    with pytest.raises(ValidationError, match=r"cut\.npz: not a readable velscale result"):
        SimResult.load(cut)
    with pytest.raises(FileNotFoundError):
        SimResult.load(tmp_path / "missing.npz")
    with pytest.raises(IsADirectoryError):
        SimResult.load(tmp_path)
