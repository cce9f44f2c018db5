"""`velscale.sweep.report` on hand-made columns: the Table 1 ranking and the relation counts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from velscale.cli.simulation_cmds import PAPER_TABLE1
from velscale.sweep.report import closest_to_table1, relations

KEYS = ("J_p_5_50", "J_o_5_50", "J_p_30_50", "J_o_30_50", "J_tau_5_50")
METHODS = ("I", "II", "saturation")


def columns(factors):
    """Setup s has every Table 1 entry times factors[s]; tau_peak 10 (I, II) and 100 (sat)."""
    rows = [(f"s{s}", m, f) for s, f in enumerate(factors) for m in METHODS]
    cols = {
        "setup_id": np.array([r[0] for r in rows], dtype=object),
        "method": np.array([r[1] for r in rows], dtype=object),
        "status": np.array(["ok"] * len(rows), dtype=object),
        "x": np.array([float(i) for i in range(len(rows))]),
        "tau_peak": np.array([100.0 if r[1] == "saturation" else 10.0 for r in rows]),
    }
    for k in KEYS:
        cols[k] = np.array([PAPER_TABLE1[m][k] * f for _, m, f in rows])
    return cols


def test_closest_to_table1_ranks_by_rms_log_ratio():
    cols = columns([2.0, 1.0, 0.5, 1.1])
    ranked = closest_to_table1(cols, k=3, params=("x",))
    assert [e["setup_id"] for e in ranked] == ["s1", "s3", "s0"]
    assert ranked[0]["distance"] == pytest.approx(0.0, abs=1e-12)
    assert ranked[1]["distance"] == pytest.approx(math.log(1.1), rel=1e-12)
    assert ranked[2]["distance"] == pytest.approx(math.log(2.0), rel=1e-12)
    assert ranked[0]["I"]["J_tau_5_50"] == PAPER_TABLE1["I"]["J_tau_5_50"]
    assert ranked[0]["varied"] == {"x": 3.0}


def test_a_failed_method_drops_its_setup():
    cols = columns([1.0, 2.0])
    cols["status"][0] = "diverged"
    assert [e["setup_id"] for e in closest_to_table1(cols)] == ["s1"]
    rel = relations(cols, [[5.0, 50.0], [30.0, 50.0]])
    assert rel["J_p: Sat < II < I"] == {"holds": 1, "n": 1, "share": 1.0}  # the paper's ordering
    assert rel["tau_peak: Sat > I, II"]["holds"] == 1
    # the paper's steady states are equal (0.0002 for all three methods)
    assert rel["J_p steady state equal"]["holds"] == 1


def test_closest_to_table1_needs_the_papers_windows():
    cols = columns([1.0])
    del cols["J_p_30_50"]
    with pytest.raises(ValueError, match=r"windows \[5, 50\] and \[30, 50\]"):
        closest_to_table1(cols)


def test_ratio_quantiles_against_a_direct_computation():
    from velscale.sweep.report import ratio_quantiles

    cols = columns([1.0, 2.0, 0.5, 3.0])
    cols["tau_peak"][2::3] = [100.0, 50.0, 80.0, 120.0]  # saturation's peak per setup; I, II: 10
    cols["status"][3] = "error"  # setup s1 (method I) failed: left out
    r = ratio_quantiles(cols, [[5.0, 50.0], [30.0, 50.0]])
    assert r["tau_peak Sat/I"]["n"] == 3
    assert r["tau_peak Sat/I"]["q0.5"] == pytest.approx(float(np.median([10.0, 8.0, 12.0])))
    sat_i = PAPER_TABLE1["saturation"]["J_p_5_50"] / PAPER_TABLE1["I"]["J_p_5_50"]
    assert r["J_p Sat/I"]["q0.05"] == pytest.approx(sat_i, rel=1e-12)  # the factor cancels
    assert r["J_tau Sat/I"]["q0.95"] == pytest.approx(
        PAPER_TABLE1["saturation"]["J_tau_5_50"] / PAPER_TABLE1["I"]["J_tau_5_50"], rel=1e-12
    )
