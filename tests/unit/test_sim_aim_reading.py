"""The aim reading of e_o (issue 10 study 2) and the inferred "table1-fit" setup of the paper study."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from velscale.errors import ValidationError
from velscale.sim import paper_simulation, simulate
from velscale.sim.metrics import aim_angles, performance_indices
from velscale.sim.paper import SIMULATION_SETUPS, TABLE1_FIT, table1_fit_scenario
from velscale.sim.simulate import controller_for, loop_inputs
from velscale.sim.stepping import Plant


def _stepped_aim(sc):
    """(θ_a, ψ_a) the controller itself used at every sample (CascadeStep), stepping from Python."""
    ctrl = controller_for(sc)
    inputs, _, _ = loop_inputs(sc)
    plant = Plant(sc.vehicle, sc.eta0, sc.nu0, sc.n_sub)
    th, ps = [], []
    for k in range(inputs.t.size):
        em = plant.eta + inputs.noise[k]
        step = ctrl.step(float(inputs.t[k]), em, inputs.p_d[k], inputs.dp_d[k], inputs.ddp_d[k])
        th.append(step.theta_a)
        ps.append(step.psi_a)
        if k + 1 < inputs.t.size:
            plant.advance(step.tau, inputs.tau_dist[k], inputs.t[k + 1] - inputs.t[k])
    return np.array(th), np.array(ps)


@pytest.mark.parametrize("method", ["I", "saturation"])
def test_recomputed_aim_equals_the_vfos_own(method):
    # a large heading error and a backward yaw branch: ψ_a must follow the controller's Atan2c branch
    sc = paper_simulation(method, t_end=9.0, eta0=np.array([-6.0, -6.0, -2.0, 0.0, 0.0, 2.5]))
    res = simulate(sc)
    th, ps = _stepped_aim(sc)
    aim = res.aim_angles()
    assert np.all(aim[:, 0] == 0.0)
    np.testing.assert_allclose(aim[:, 1], th, rtol=0, atol=1e-12)
    np.testing.assert_allclose(aim[:, 2], ps, rtol=0, atol=1e-12)


def test_default_reading_is_unchanged_bit_for_bit():
    res = simulate(paper_simulation("II", t_end=10.0))
    direct = performance_indices(res.t, res.eta, res.eta_d, res.tau, 5.0, 10.0)
    assert res.metrics(5.0, 10.0) == direct
    assert res.metrics(5.0, 10.0, orientation="tangent") == direct
    _e_p, e_o = res.errors()
    np.testing.assert_array_equal(e_o, res.errors("tangent")[1])


def test_aim_reading_changes_only_J_o():
    res = simulate(paper_simulation("I", t_end=10.0))
    a, b = res.metrics(5.0, 10.0), res.metrics(5.0, 10.0, orientation="aim")
    assert (a.J_p, a.J_tau) == (b.J_p, b.J_tau)
    assert a.J_o != b.J_o
    assert b.J_o > 0
    e_o = res.errors("aim")[1]
    assert np.all(np.abs(e_o) <= math.pi)


def test_eta_od_against_a_constant_aim_is_the_wrapped_difference():
    t = np.linspace(0.0, 10.0, 1001)
    eta = np.zeros((t.size, 6))
    eta[:, 5] = 0.1 * t
    od = np.zeros((t.size, 3))
    od[:, 2] = 2 * math.pi  # the same direction as 0: e_ψ = −0.1 t wrapped
    m = performance_indices(t, eta, eta, np.zeros((t.size, 6)), 0.0, 10.0, eta_od=od)
    assert m.J_o == pytest.approx(0.5, rel=1e-12)  # mean of 0.1 t over [0, 10]
    with pytest.raises(ValidationError, match="eta_od"):
        performance_indices(t, eta, eta, np.zeros((t.size, 6)), 0.0, 10.0, eta_od=od[:5])


@settings(max_examples=40, deadline=None)
@given(hx=st.floats(-5, 5), hy=st.floats(-5, 5), hz=st.floats(-5, 5), k_p=st.floats(0.1, 3.0))
def test_aim_is_the_direction_of_h(hx, hy, hz, k_p):
    # ṗ_d = h with the vehicle on p_d: h = k_p·0 + ṗ_d, so x^B(θ_a, ψ_a) ∥ h (clamp aside)
    eta = np.zeros((1, 6))
    aim = aim_angles(eta, np.zeros((1, 3)), np.array([[hx, hy, hz]]), k_p=k_p, theta_max=1.5)
    rho = math.hypot(hx, hy)
    if math.sqrt(rho**2 + hz**2) < 1e-6 or rho < 1e-6 + 1e-3 * math.sqrt(rho**2 + hz**2):
        return  # held branches: tested against the controller above
    th, ps = aim[0, 1], aim[0, 2]
    if abs(th) >= 1.5:
        return
    xb = np.array([math.cos(ps) * math.cos(th), math.sin(ps) * math.cos(th), -math.sin(th)])
    h = np.array([hx, hy, hz])
    np.testing.assert_allclose(xb, h / np.linalg.norm(h), atol=1e-9)


def test_unknown_reading_is_a_clear_error():
    res = simulate(paper_simulation("I", t_end=6.0))
    with pytest.raises(ValidationError, match=r"orientation = 'tang'.*'tangent', 'aim'"):
        res.metrics(5.0, 6.0, orientation="tang")


def test_setups():
    assert SIMULATION_SETUPS == ("spec", "table1-fit")
    spec = paper_simulation("I")
    assert paper_simulation("I", setup="spec").to_dict() == spec.to_dict()
    fit = paper_simulation("II", setup="table1-fit")
    assert fit.to_dict() == table1_fit_scenario("II").to_dict()
    assert fit.name == "paper-simulation-table1-fit"
    assert fit.method == "II"
    assert fit.dt == 0.001
    assert fit.vehicle.W - fit.vehicle.B_f == pytest.approx(TABLE1_FIT["net"])
    assert fit.adr_gains.omega_o == TABLE1_FIT["omega_o"]
    assert paper_simulation("I", setup="table1-fit", t_end=7.0).t_end == 7.0
    with pytest.raises(ValidationError, match="setup = 'fit'"):
        paper_simulation("I", setup="fit")
    with pytest.raises(ValidationError, match="unknown parameter 'mass'"):
        table1_fit_scenario("I", mass=3.0)


def test_table1_fit_initial_pose_is_d_from_the_reference_at_T_start():
    sc = table1_fit_scenario("I", d=10.0, beta=0.3, dz=1.0, dpsi=-0.5)
    p5 = sc.trajectory(np.array([5.0])).p[0]
    off = p5 - sc.eta0[:3]
    assert off[2] == pytest.approx(1.0)
    assert math.hypot(off[0], off[1]) == pytest.approx(10.0)
    assert math.atan2(off[1], off[0]) == pytest.approx(0.3)
    assert sc.eta0[5] == pytest.approx(-0.2)


def _search_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "sweeps" / "table1_fit_search.py"
    spec = importlib.util.spec_from_file_location("table1_fit_search", path)
    assert spec is not None
    assert spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_search_objective_counts_violated_relations_and_peaks():
    from velscale.cli.simulation_cmds import PAPER_TABLE1

    mod = _search_module()
    assert set(mod.START) == set(TABLE1_FIT)
    assert set(mod.BOX) | {"bumpless"} == set(TABLE1_FIT)
    paper = {m: {**PAPER_TABLE1[m], "tau_peak": mod.PAPER_PEAKS[m]} for m in PAPER_TABLE1}
    mod.PENALTY, mod.PEAK_WEIGHT = 1.0, 0.5
    assert mod.objective(0.0, paper) == 0.0  # the paper itself keeps every relation
    swapped = {**paper, "II": {**paper["II"], "J_p_5_50": 3.0}}  # II above I in J_p
    assert mod.objective(0.0, swapped) == 1.0
    louder = {**paper, "I": {**paper["I"], "tau_peak": 10.0 * math.e**3}}
    assert mod.objective(0.25, louder) == pytest.approx(0.25 + 0.5 * 3.0 / 3.0)
    assert mod.objective(math.inf, paper) == math.inf
