"""Sweep specs: parsing, the runs they make, stable run ids, and one-line errors naming the key."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from velscale.errors import ConfigError
from velscale.sweep import _adapter as ad
from velscale.sweep.spec import parse_spec

BASE = {"base": "paper-simulation", "controller": {"t_start": 1.0}, "time": {"t_end": 3.0}}


def spec(**kw):
    data = {"name": "t", "scenario": BASE, "methods": ["I"], "windows": [[1.0, 3.0]]}
    data.update(kw)
    return parse_spec(data)


def test_lists_and_grids_make_the_product_times_methods():
    s = spec(
        methods=["I", "II", "sat"],
        vary=[{"path": "eta0[0]", "values": [-6.0, -3.0]},
              {"path": "vehicle.B_f", "grid": {"start": 40.0, "stop": 48.0, "num": 3}}],
    )  # fmt: skip
    runs = s.runs()
    assert s.methods == ("I", "II", "saturation")
    assert len(runs) == 2 * 3 * 3
    assert sorted({r.varied["vehicle.B_f"] for r in runs}) == [40.0, 44.0, 48.0]
    r = runs[0]
    assert r.document["initial"]["eta0"][0] == -6.0
    assert r.document["vehicle"]["B_f"] == 40.0
    # one setup, three methods: same setup id, distinct run ids
    assert len({x.setup_id for x in runs[:3]}) == 1
    assert len({x.run_id for x in runs}) == len(runs)


def test_same_spec_same_runs_and_ids_independent_of_int_or_float():
    a = spec(vary=[{"path": "adr_gains.omega_o", "values": [30, 40]}])
    b = spec(vary=[{"path": "gains.omega_o", "values": [30.0, 40.0]}])
    assert [r.run_id for r in a.runs()] == [r.run_id for r in b.runs()]
    # the run id is the hash of the full scenario document
    r = a.runs()[1]
    assert r.run_id == ad.digest(r.document)
    assert r.document["gains"]["omega_o"] == 40.0


def test_distributions_are_seeded_and_in_range():
    vary = [
        {"path": "eta0[1]", "dist": "uniform", "low": -8.0, "high": -4.0},
        {"path": "gains.k_p", "dist": "log-uniform", "low": 0.5, "high": 2.0},
        {"path": "vehicle.B_f", "dist": "normal", "mean": 45.0, "std": 1.0},
        {"path": "controller.sigma", "dist": "choice", "values": [1, -1]},
        {"path": "limits.a_max", "op": "scale", "dist": "uniform", "low": 0.5, "high": 1.5},
    ]
    s1, s2 = spec(vary=vary, samples=50, seed=7), spec(vary=vary, samples=50, seed=7)
    assert [r.run_id for r in s1.runs()] == [r.run_id for r in s2.runs()]
    assert [r.run_id for r in spec(vary=vary, samples=50, seed=8).runs()] != [
        r.run_id for r in s1.runs()
    ]
    runs = s1.runs()
    assert len(runs) == 50
    y = np.array([r.varied["eta0[1]"] for r in runs])
    assert ((y >= -8) & (y < -4)).all()
    # stream of entry j is default_rng([seed, j])
    np.testing.assert_array_equal(y, np.random.default_rng([7, 0]).uniform(-8.0, -4.0, 50))
    k = np.array([r.varied["gains.k_p"] for r in runs])
    assert ((k >= 0.5) & (k <= 2.0)).all()
    assert {r.varied["controller.sigma"] for r in runs} == {1, -1}
    scale = runs[0].varied["limits.a_max"]
    assert runs[0].document["limits"]["a_max"] == pytest.approx([scale] * 4, rel=1e-15)


def test_grid_points_share_the_draws():
    s = spec(
        vary=[{"path": "eta0[0]", "values": [-6.0, -3.0]},
              {"path": "gains.k_p", "dist": "uniform", "low": 0.5, "high": 1.5}],
        samples=4,
    )  # fmt: skip
    runs = s.runs()
    first = [r.varied["gains.k_p"] for r in runs if r.varied["eta0[0]"] == -6.0]
    second = [r.varied["gains.k_p"] for r in runs if r.varied["eta0[0]"] == -3.0]
    assert first == second
    assert len(first) == 4


def test_duplicate_setups_are_run_once():
    s = spec(vary=[{"path": "eta0[0]", "values": [-6.0, -6.0, -3.0]}])
    assert len(s.runs()) == 2


def test_spec_hash_changes_with_anything_that_changes_runs_but_not_task_size():
    a = spec(vary=[{"path": "eta0[0]", "values": [-6.0]}])
    assert a.spec_hash == spec(vary=[{"path": "eta0[0]", "values": [-6.0]}], task_size=3).spec_hash
    assert a.spec_hash != spec(vary=[{"path": "eta0[0]", "values": [-5.0]}]).spec_hash
    assert a.spec_hash != spec(vary=[{"path": "eta0[0]", "values": [-6.0]}],
                               windows=[[1.0, 2.0]]).spec_hash  # fmt: skip


def test_default_windows_follow_the_paper():
    s = parse_spec({"scenario": "paper-simulation"})
    assert s.windows == ((5.0, 50.0), (30.0, 50.0))
    assert s.methods == ("I",)
    short = parse_spec({"scenario": BASE})
    (a0, a1), (b0, b1) = short.windows
    assert (a0, a1, b1) == (1.0, 3.0, 3.0)
    assert math.isclose(b0, 1.0 + 2.0 * 5 / 9)


@pytest.mark.parametrize(
    ("vary", "extra", "message"),
    [
        (
            [{"path": "vehicle.Bf", "values": [1.0]}],
            {},
            "'vehicle.Bf' is not a field of the base scenario (did you mean 'vehicle.B_f'?)",
        ),
        ([{"path": "adr_gains.omega_0", "values": [1.0]}], {}, "did you mean 'adr_gains.omega_o'?"),
        ([{"path": "eta0[6]", "values": [1.0]}], {}, "'eta0[6]' is not a field"),
        ([{"path": "limits", "values": [1.0]}], {}, "is a table"),
        ([{"path": "method", "values": ["II"]}], {}, "use the spec's 'methods' list"),
        ([{"path": "eta0[0]", "values": []}], {}, "vary[0].values is empty"),
        (
            [{"path": "eta0[0]", "grid": {"start": 0.0, "stop": 1.0, "num": 0}}],
            {},
            "vary[0].grid.num = 0 must be an integer >= 1",
        ),
        (
            [{"path": "eta0[0]", "dist": "uniform", "low": 1.0, "high": 1.0}],
            {"samples": 3},
            "vary[0]: low = 1.0 must be < high = 1.0",
        ),
        (
            [{"path": "eta0[0]", "dist": "normal", "mean": 1.0, "std": -1.0}],
            {"samples": 3},
            "vary[0].std = -1.0 must be > 0",
        ),
        (
            [{"path": "gains.k_p", "dist": "log-uniform", "low": -1.0, "high": 1.0}],
            {"samples": 3},
            "vary[0].low = -1.0 must be > 0",
        ),
        (
            [{"path": "gains.k_p", "dist": "uniform", "low": 0.0, "high": math.inf}],
            {"samples": 3},
            "vary[0].high = inf must be a finite number",
        ),
        (
            [{"path": "gains.k_p", "dist": "gamma", "low": 0.0}],
            {"samples": 3},
            "vary[0].dist = 'gamma' must be one of",
        ),
        (
            [{"path": "gains.k_p", "dist": "uniform", "mean": 0.0, "std": 1.0}],
            {"samples": 3},
            "vary[0].mean is not a parameter of dist = 'uniform'",
        ),
        (
            [{"path": "gains.k_p", "dist": "choice", "values": []}],
            {"samples": 3},
            "vary[0].values = [] must be a non-empty list",
        ),
        (
            [{"path": "gains.k_p", "dist": "uniform", "low": 0.0, "high": 1.0}],
            {},
            "samples is missing",
        ),
        ([{"path": "gains.k_p", "values": [1.0]}], {"samples": 3}, "samples is set but no"),
        ([{"path": "gains.k_p", "values": [1.0], "grid": {}}], {}, "give exactly one of"),
        ([{"path": "gains.k_p", "values": ["a"]}], {}, "vary[0].values[0] = 'a' must be a finite"),
        ([{"path": "eta0", "values": [[1.0, 2.0]]}], {}, "must be a list of 6 numbers"),
        (
            [{"path": "gains.k_p", "values": [1.0]}, {"path": "gains.k_p", "values": [2.0]}],
            {},
            "vary[1].path = 'gains.k_p' is varied twice",
        ),
        ([{"path": "gains.k_p", "op": "times", "values": [1.0]}], {}, "vary[0].op = 'times'"),
        ([], {"methods": []}, "methods = [] must be a non-empty list"),
        ([], {"methods": ["III"]}, "methods[0]"),
        ([], {"windows": [[3.0, 1.0]]}, "windows[0] = [3.0, 1.0] must satisfy 0 <= T1 < T2"),
        ([], {"colour": 1}, "unknown key 'colour'"),
        (
            [],
            {"windows": [[1.0, 4.0]]},
            "windows[0] ends at 4 s, after the base scenario's t_end = 3 s",
        ),
    ],
)
def test_bad_specs_are_one_line_errors_naming_the_key(vary, extra, message):
    with pytest.raises(ConfigError) as err:
        spec(vary=vary, **extra)
    text = str(err.value)
    assert message in text
    assert "\n" not in text


def test_unknown_base_scenario_file(tmp_path):
    with pytest.raises(ConfigError, match="neither a built-in scenario"):
        parse_spec({"scenario": "nope.toml"}, where=tmp_path)


def test_scenario_file_relative_to_the_spec(tmp_path):
    (tmp_path / "s.toml").write_text('base = "paper-simulation"\n[time]\nt_end = 7.0\n')
    s = parse_spec({"scenario": "s.toml", "windows": [[5.0, 7.0]]}, where=tmp_path)
    assert s.base["time"]["t_end"] == 7.0
    assert s.base_label == "s.toml"


def test_valid_paths_cover_both_spellings():
    doc, _ = ad.base_document("paper-simulation")
    paths = set(ad.valid_paths(doc))
    for p in ("eta0[0]", "initial.eta0[0]", "vehicle.B_f", "adr_gains.omega_o", "gains.omega_o",
              "limits.a_max[1]", "t_end", "time.t_end", "trajectory.a_x"):  # fmt: skip
        assert p in paths, p
        ad.resolve_path(doc, p)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    x0=st.floats(-20.0, 20.0, allow_nan=False),
    omega_o=st.floats(1.0, 30.0, allow_nan=False),
    scale=st.floats(0.1, 3.0, allow_nan=False),
)
def test_run_document_is_the_full_scenario_the_simulator_sees(x0, omega_o, scale):
    """The hashed document equals the rebuilt scenario's own to_dict(): the id names what runs."""
    s = spec(
        vary=[{"path": "eta0[0]", "values": [x0]},
              {"path": "adr_gains.omega_o", "values": [omega_o]},
              {"path": "limits.nu_max", "op": "scale", "values": [scale]}],
    )  # fmt: skip
    (run,) = s.runs()
    rebuilt = ad.build_scenario(run.document).to_dict()
    assert ad.canonical_json(rebuilt) == ad.canonical_json(run.document)
    assert ad.digest(rebuilt) == run.run_id


def test_a_missing_extra_names_it(monkeypatch):
    import sys

    from velscale.errors import MissingExtraError
    from velscale.sweep.store import require

    monkeypatch.setitem(sys.modules, "pyarrow", None)  # makes `import pyarrow` fail
    with pytest.raises(MissingExtraError, match=r"pip install 'velscale\[sweep\]'"):
        require("pyarrow")


@settings(max_examples=60, deadline=None)
@given(n_runs=st.integers(1, 40), size=st.integers(1, 12), n_workers=st.integers(1, 4))
def test_tasks_hold_every_run_once_in_order_with_a_tail_of_small_tasks(n_runs, size, n_workers):
    from velscale.sweep import make_tasks

    s = spec(vary=[{"path": "eta0[0]", "values": [-10.0 + 0.1 * i for i in range(n_runs)]}])
    runs = s.runs()
    tasks = make_tasks(s, runs, task_size=size, n_workers=n_workers)
    got = [r["run_id"] for t in tasks for r in t["runs"]]
    assert got == [r.run_id for r in runs]  # every run once, in order
    sizes = [len(t["runs"]) for t in tasks]
    assert all(k >= 1 for k in sizes)
    assert len({t["task_id"] for t in tasks}) == len(tasks)
    tail = min(n_runs, n_workers * size) if n_workers > 1 else 0
    head = sizes[: (n_runs - tail + size - 1) // size] if n_runs > tail else []
    assert sum(head) == n_runs - tail
    assert all(k == size for k in head[:-1])
    small = sizes[len(head) :]
    assert sum(small) == tail
    assert all(k <= -(-size // 4) for k in small)  # the last tasks: a quarter of the size
    if n_workers == 1:
        assert sizes == [min(size, n_runs - i) for i in range(0, n_runs, size)]
