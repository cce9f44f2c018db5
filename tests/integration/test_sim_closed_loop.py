"""Closed-loop runs of the paper's simulation study with assertions (spec §8 relations 1-5, §9).

The runs are compiled and cheap (≈0.05 s for 50 s); they are shared between tests by module fixtures.
"""

from __future__ import annotations

import numpy as np
import pytest

from velscale.errors import DivergenceError
from velscale.scaling import scale_method_one, scale_method_two
from velscale.sim import SamplingJitter, SimResult, paper_experiment, paper_simulation, simulate

METHODS = ("I", "II", "saturation")
TOL = 1e-12


def _table(**overrides):
    return {m: simulate(paper_simulation(m, **overrides)) for m in METHODS}


@pytest.fixture(scope="module")
def paper():
    return _table()


ROBUST_CASES = {
    "mass_0.7": {"nominal_mass_scale": 0.7},
    "mass_1.3": {"nominal_mass_scale": 1.3},
    "disturbance": {"tau_dist": [1.0, 0.5, 0.0, 0.0, 0.0, 0.2]},
}


@pytest.fixture(scope="module", params=list(ROBUST_CASES))
def robust(request):
    return request.param, _table(**ROBUST_CASES[request.param])


def _active_steps(r: SimResult):
    """(ν̄_s,k, ν̄_s,k−1, dt_k) for every sample k with the controller active at k."""
    k = np.flatnonzero(r.active)
    k = k[k >= 1]
    return r.nubar_s[k], r.nubar_s[k - 1], r.dt[k], k


# ------------------------------------------------------------------ relation 1: the invariants
@pytest.mark.parametrize("method", ["I", "II"])
def test_limits_hold_at_every_sample(paper, method):
    r = paper[method]
    lim = r.scenario.limits
    assert r.status == "ok"
    assert np.isfinite(r.eta).all()
    cur, prev, dt, _ = _active_steps(r)
    assert np.all(np.abs(r.nubar_s) <= lim.nu_max + TOL)
    assert np.all(np.abs(cur - prev) <= lim.a_max * dt[:, None] + TOL)
    # the limits are actually reached (the test is not vacuous)
    assert np.abs(r.nubar_s[:, 0]).max() == pytest.approx(lim.nu_max[0])
    assert (np.abs(cur - prev) / dt[:, None]).max() == pytest.approx(lim.a_max.max())


def test_dormant_phase_holds_everything_at_zero(paper):
    for r in paper.values():
        dormant = ~r.active
        assert dormant.sum() == 500  # t = 0 … 4.99 s
        assert np.all(r.nubar_s[dormant] == 0.0)
        assert np.all(r.tau[dormant] == 0.0)
        # the vehicle is neutrally buoyant and at rest: it stays put while dormant (spec §3)
        np.testing.assert_allclose(r.eta[dormant], r.eta[:1].repeat(dormant.sum(), 0), atol=1e-12)


def test_method_one_step_is_parallel_to_delta_star(paper):
    r = paper["I"]
    cur, prev, _, k = _active_steps(r)
    delta_star = r.s_v[k, None] * r.nubar_c[k] - prev
    np.testing.assert_allclose(cur - prev, r.s_a[k, None] * delta_star, atol=1e-12, rtol=0)
    assert (r.s_a[k] < 1).any()
    assert (r.s_v[k] < 1).any()


def test_logged_steps_equal_the_public_scaling_laws(paper):
    """The compiled loop and velscale.scaling agree sample by sample (one implementation per law)."""
    for method, law in (("I", scale_method_one), ("II", scale_method_two)):
        r = paper[method]
        cur, prev, dt, k = _active_steps(r)
        step = law(r.nubar_c[k], prev, r.scenario.limits, dt)
        np.testing.assert_allclose(step.nu_s, cur, atol=1e-12, rtol=0)


def test_method_two_step_is_the_clip(paper):
    r = paper["II"]
    lim = r.scenario.limits
    cur, prev, dt, k = _active_steps(r)
    c = r.s_v[k, None] * r.nubar_c[k]
    d = lim.a_max * dt[:, None]
    want = np.clip(c, np.maximum(-lim.nu_max, prev - d), np.minimum(lim.nu_max, prev + d))
    np.testing.assert_allclose(cur, want, atol=1e-12, rtol=0)


def test_saturation_respects_only_the_amplitude(paper):
    r = paper["saturation"]
    lim = r.scenario.limits
    cur, prev, dt, _ = _active_steps(r)
    assert np.all(np.abs(r.nubar_s) <= lim.nu_max + TOL)
    rate = np.abs(cur - prev) / dt[:, None]
    assert rate[:, 0].max() >= 50.0  # u_s jumps at T_start (spec §8.1: ≈100 m/s²)


# ------------------------------------------------------------------ relations 2-5
def _check_relations(runs, label):
    m = {k: r.metrics(5.0, 50.0) for k, r in runs.items()}
    s = {k: r.metrics(30.0, 50.0) for k, r in runs.items()}
    # 2. transient errors: Sat < II < I
    assert m["saturation"].J_p < m["II"].J_p < m["I"].J_p, label
    assert m["saturation"].J_o < m["II"].J_o < m["I"].J_o, label
    gap = (m["I"].J_p - m["II"].J_p) / m["I"].J_p
    assert 0.0 < gap < 0.05, (label, gap)
    # 3. the same steady state for every method, within 1 %
    for key in ("J_p", "J_o"):
        vals = np.array([getattr(s[k], key) for k in METHODS])
        assert vals.max() / vals.min() - 1.0 < 0.01, (label, key, vals)
        assert vals.max() < 0.01, (label, key, vals)
    # 4. control cost: saturation well above I and II (I ≈ II, sign not tested)
    assert m["saturation"].J_tau >= 1.5 * max(m["I"].J_tau, m["II"].J_tau), label
    assert abs(m["I"].J_tau - m["II"].J_tau) / m["I"].J_tau < 0.1, label
    # 5. peak force: saturation ≥ 5× methods I and II
    peak = {k: r.tau_peak for k, r in runs.items()}
    assert peak["saturation"] >= 5.0 * max(peak["I"], peak["II"]), (label, peak)


def test_spec_relations_paper_scenario(paper):
    _check_relations(paper, "paper")


def test_paper_scenario_numbers(paper):
    """Pinned against the spec's prototype (spec §8, second table) to 1 % — an independent oracle."""
    proto = {"I": (2.016, 0.612, 11.89, 10.6), "II": (1.980, 0.602, 11.88, 10.5),
             "saturation": (1.621, 0.508, 27.50, 111.0)}  # fmt: skip
    for k, (jp, jo, jt, peak) in proto.items():
        m = paper[k].metrics(5.0, 50.0)
        assert m.J_p == pytest.approx(jp, rel=0.01)
        assert m.J_o == pytest.approx(jo, rel=0.01)
        assert m.J_tau == pytest.approx(jt, rel=0.01)
        assert paper[k].tau_peak == pytest.approx(peak, rel=0.01)
        ss = paper[k].metrics(30.0, 50.0)
        assert ss.J_p == pytest.approx(1.33e-3, rel=0.02)
        assert ss.J_o == pytest.approx(2.51e-3, rel=0.02)


def test_robustness_stable_and_orderings_kept(robust):
    label, runs = robust
    for r in runs.values():
        assert r.status == "ok"
        assert np.isfinite(r.eta).all()
        assert np.isfinite(r.tau).all()
    _check_relations(runs, label)
    for method in ("I", "II"):
        r = runs[method]
        cur, prev, dt, _ = _active_steps(r)
        assert np.all(np.abs(cur - prev) <= r.scenario.limits.a_max * dt[:, None] + TOL)


# ------------------------------------------------------------------ divergence, noise, jitter
def test_divergence_raises_with_partial_result():
    sc = paper_simulation("I", t_end=10.0, tau_dist=[0.0, 0.0, 0.0, 0.0, 400.0, 0.0])
    with pytest.raises(DivergenceError, match=r"diverged at t = \d+\.\d+ s: \|theta\|") as info:
        simulate(sc)
    err = info.value
    part = err.partial
    assert isinstance(part, SimResult)
    assert part.status == "diverged"
    assert 0 < part.n < sc.n_samples_nominal
    assert part.t[-1] < err.t <= part.t[-1] + sc.dt + 1e-12
    assert np.isfinite(part.eta).all()
    assert "eta = [" in str(err)


def test_divergence_partial_reports_progress():
    seen = []
    sc = paper_simulation("I", t_end=10.0, tau_dist=[0.0, 0.0, 0.0, 0.0, 400.0, 0.0])
    with pytest.raises(DivergenceError):
        simulate(sc, progress=lambda done, n: seen.append((done, n)))
    assert seen
    assert seen[-1][0] < sc.n_samples_nominal


def test_progress_chunks_give_the_same_result(paper):
    seen = []
    r = simulate(paper_simulation("I"), progress=lambda done, n: seen.append(done))
    assert seen[-1] == r.n
    assert len(seen) == 51
    np.testing.assert_array_equal(r.eta, paper["I"].eta)
    np.testing.assert_array_equal(r.tau, paper["I"].tau)


def test_noise_and_jitter_are_reproducible_from_the_seed():
    a = simulate(paper_experiment("I", seed=7, t_end=8.0))
    b = simulate(paper_experiment("I", seed=7, t_end=8.0))
    c = simulate(paper_experiment("I", seed=8, t_end=8.0))
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.eta_meas, b.eta_meas)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert not np.array_equal(a.t, c.t)
    noise = a.eta_meas - a.eta
    assert noise[:, :3].std() == pytest.approx(1e-3, rel=0.1)
    assert noise[:, 3:].std() == pytest.approx(np.radians(0.2), rel=0.1)
    assert a.dt[1:].std() == pytest.approx(3e-4, rel=0.15)


@pytest.mark.parametrize("method", ["I", "II"])
def test_rate_limit_uses_the_measured_interval(method):
    sc = paper_simulation(method, t_end=12.0, jitter=SamplingJitter(kind="uniform", scale=0.004))
    r = simulate(sc)
    assert r.dt[1:].min() < 0.0065
    assert r.dt[1:].max() > 0.0135
    cur, prev, dt, _ = _active_steps(r)
    assert np.all(np.abs(cur - prev) <= sc.limits.a_max * dt[:, None] + TOL)
    # against the nominal interval the bound would be broken on the long intervals
    assert np.any(np.abs(cur - prev) > sc.limits.a_max * sc.dt + 1e-6)


def test_airship_experiment_shape():
    """Spec §8.7 in short: u_s ramps at a_1m to ν_1m and cruises; no sway force is ever commanded."""
    r = simulate(paper_experiment("I", noise=False))
    act = r.active
    u = r.nubar_s[:, 0]
    assert r.tau[:, 1].max() == 0.0
    assert r.tau[:, 1].min() == 0.0
    k_top = np.flatnonzero(u >= 0.25 - 1e-12)
    assert k_top.size > 0
    t_top = r.t[k_top[0]]
    assert t_top - 5.0 == pytest.approx(2.5, abs=0.1)  # 0.25 m/s at 0.1 m/s²
    assert np.all(np.abs(np.diff(u[act])) <= 0.1 * r.dt[act][1:] + TOL)
    assert r.metrics(50.0, 60.0).J_p < 0.05


def test_non_finite_state_is_a_divergence():
    sc = paper_simulation("I", t_end=2.0, t_start=0.0, tau_dist=[1e300, 0, 0, 0, 0, 0])
    with pytest.raises(DivergenceError, match="non-finite state") as info:
        simulate(sc)
    assert info.value.partial.n == 1
    assert info.value.t == pytest.approx(0.01)


def test_unstable_observer_sampling_is_rejected_before_running():
    with pytest.raises(ValueError, match=r"omega_o \* dt"):
        simulate(paper_simulation("I", dt=0.1, t_end=1.0, t_start=0.5))


def test_nominal_vehicle_equals_mass_scale_for_a_uniform_scale(paper):
    """M̂ from a nominal vehicle with every inertia ×1.3 equals nominal_mass_scale = 1.3."""
    from velscale.vehicle import SIM

    k = 1.3
    heavy = SIM.replace(m=k * SIM.m, I_b=k * np.asarray(SIM.I_b), M_A=k * np.asarray(SIM.M_A))
    a = simulate(paper_simulation("I", t_end=12.0, nominal_vehicle=heavy))
    b = simulate(paper_simulation("I", t_end=12.0, nominal_mass_scale=k))
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-9, atol=1e-9)
