""" "I-jerk" in the compiled cascade (issue 11): `simulate` equals the composition of the public blocks
(`VelocityScaler(method="I-jerk")` between `VFOController` and `ADRController`) bit for bit, and the
scale stage keeps the law's memory (ν̄_s, a_s) and limits."""

from __future__ import annotations

import numpy as np
import pytest
from test_sim_stepping import _same  # every logged array, bit for bit

from velscale.control import CascadeController, method_code
from velscale.errors import ValidationError
from velscale.scaling import ScalingLimits, get_law
from velscale.scaling import _jerk as JK
from velscale.scaling import _kernels as SK
from velscale.sim import paper_experiment, paper_simulation, simulate
from velscale.sim.stepping import simulate_stepwise
from velscale.vehicle import SIM


def _with_jerk(lim: ScalingLimits, t_j: float) -> ScalingLimits:
    return ScalingLimits(lim.nu_max, lim.a_max, j_max=lim.a_max / t_j)


def _paper(t_end: float, **kw):  # type: ignore[no-untyped-def]
    lim = _with_jerk(paper_simulation("I").limits, 0.5)
    return paper_simulation("I-jerk", limits=lim, t_end=t_end, **kw)


def _airship(t_end: float, **kw):  # type: ignore[no-untyped-def]
    lim = _with_jerk(paper_experiment("I").limits, 0.75)
    return paper_experiment("I-jerk", limits=lim, t_end=t_end, **kw)


def _rates(r):  # type: ignore[no-untyped-def]
    """a_s = Δν̄_s/τ_s over the active samples (from the memory 0 or ν̂ at T_start)."""
    return np.diff(r.nubar_s, axis=0) / np.diff(r.t)[:, None]


def test_the_cascade_code_of_i_jerk_is_its_blocks() -> None:
    law = get_law("jerk")
    assert law.code is None  # `apply_law` does not know it ...
    assert law.block is not None
    assert (
        method_code("I-jerk") == law.block.cascade_code == JK.CASCADE_CODE
    )  # ... the cascade does
    assert JK.CASCADE_CODE not in SK.BUILTIN_CODES.values()


def test_compiled_loop_equals_the_public_blocks_on_the_paper_run() -> None:
    sc = _paper(12.0)
    a = simulate(sc)
    _same(simulate_stepwise(sc, blocks=True), a)
    _same(simulate_stepwise(sc), a)  # the compiled controller stepped from Python
    # the law acted: the jerk bound holds and it differs from method I
    j = sc.limits.j_max
    rate = _rates(a)
    jerk = np.abs(np.diff(rate, axis=0)) / np.diff(a.t)[1:, None]
    active = a.t[2:] > sc.t_start
    assert np.all(jerk[active] <= j * (1 + 1e-9))
    assert np.abs(jerk[active]).max() > 0.5 * j.min()
    b = simulate(paper_simulation("I", t_end=12.0))
    assert not np.array_equal(a.nubar_s, b.nubar_s)


def test_compiled_loop_equals_the_public_blocks_on_the_noisy_airship() -> None:
    sc = _airship(12.0)  # motion-capture noise, sampling jitter, bumpless start
    assert sc.noise.enabled
    assert sc.jitter.enabled
    assert sc.bumpless
    _same(simulate_stepwise(sc, blocks=True), simulate(sc))


def test_bumpless_start_sets_the_velocity_from_the_estimate_and_the_rate_to_zero() -> None:
    sc = _paper(8.0, bumpless=True)
    r = simulate(sc)
    _same(simulate_stepwise(sc, blocks=True), r)
    k = int(np.argmax(r.t >= sc.t_start))  # first active sample
    nu0 = np.clip(r.nu_hat[k][[0, 3, 4, 5]], -sc.limits.nu_max, sc.limits.nu_max)
    dt = r.t[k] - r.t[k - 1]
    a = (r.nubar_s[k] - nu0) / dt  # the first rate, from a_s = 0: within one jerk step
    assert np.all(np.abs(a) <= sc.limits.j_max * dt * (1 + 1e-9))


def test_dormant_phase_and_reset_clear_the_rate_memory() -> None:
    lim = _with_jerk(ScalingLimits(np.ones(4), np.ones(4)), 0.25)
    ctrl = CascadeController(SIM, limits=lim, method="I-jerk", T_start=0.05)
    p, dp, ddp = np.array([5.0, 0.0, 0.0]), np.zeros(3), np.zeros(3)
    ctrl.reset(0.0, np.zeros(6))
    for k in range(20):
        ctrl.step(0.01 * k, np.zeros(6), p, dp, ddp)
    sc = ctrl.kernel_record().scaler
    assert np.any(sc.memory[4:] != 0.0)  # a_s
    ctrl.reset(0.0, np.zeros(6))
    assert not sc.memory.any()


def test_limit_schedule_with_i_jerk_in_both_paths() -> None:
    sc = _paper(10.0)
    lower = ScalingLimits(sc.limits.nu_max, sc.limits.a_max, j_max=0.5 * sc.limits.j_max)
    sc2 = paper_simulation("I-jerk", limits=sc.limits, t_end=10.0, limit_schedule=[(7.0, lower)])
    a = simulate(sc2)
    _same(simulate_stepwise(sc2, blocks=True), a)
    assert not np.array_equal(a.nubar_s, simulate(sc).nubar_s)


def test_i_jerk_needs_j_max_in_the_cascade() -> None:
    plain = ScalingLimits(np.ones(4), np.ones(4))
    with pytest.raises(ValidationError, match=r"method = 'I-jerk' needs a jerk bound"):
        CascadeController(SIM, limits=plain, method="I-jerk")
    with pytest.raises(ValidationError, match=r"method = 'I-jerk' needs a jerk bound"):
        CascadeController(SIM, method="jerk")  # the paper's box by keyword has no j_max
    ctrl = CascadeController(SIM, limits=_with_jerk(plain, 0.5), method="I-jerk")
    with pytest.raises(ValidationError, match=r"needs a jerk bound"):
        ctrl.set_limits(plain)
    assert ctrl.limits.j_max is not None  # unchanged
    lowered = ScalingLimits(np.ones(4), np.ones(4), nu_min=-0.5 * np.ones(4), j_max=2.0)
    ctrl.set_limits(lowered)  # issue 8's box: the memory (rest) suits it
    np.testing.assert_array_equal(ctrl.kernel_record().scaler.limits[-2], lowered.nu_min)


def test_set_limits_refuses_a_memory_the_new_limits_reject() -> None:
    lim = _with_jerk(ScalingLimits(np.ones(4), np.ones(4)), 0.25)
    ctrl = CascadeController(SIM, limits=lim, method="I-jerk", T_start=0.0)
    ctrl.reset(0.0, np.zeros(6))
    p, dp, ddp = np.array([50.0, 0.0, 0.0]), np.zeros(3), np.zeros(3)
    for k in range(60):
        ctrl.step(0.01 * k, np.zeros(6), p, dp, ddp)
    sc = ctrl.kernel_record().scaler
    assert sc.memory[0] > 0.3
    assert sc.memory[4] > 0.3  # a_s
    small = ScalingLimits(np.ones(4), np.full(4, 0.1), j_max=4.0)
    before = sc.limits.copy()
    with pytest.raises(ValidationError, match=r"rate_s\[0\] = .* must lie in"):
        ctrl.set_limits(small)
    np.testing.assert_array_equal(sc.limits, before)


def test_paper_scenarios_give_i_jerk_a_jerk_bound_of_omega_c_times_a_max() -> None:
    sc = paper_experiment("jerk")
    assert sc.method == "I-jerk"
    np.testing.assert_array_equal(sc.limits.j_max, sc.adr_gains.omega_c * sc.limits.a_max)
    sim = paper_simulation("I-jerk")
    np.testing.assert_array_equal(sim.limits.j_max, sim.adr_gains.omega_c * sim.limits.a_max)
    assert paper_experiment("I").limits.j_max is None  # the other laws' limits are the paper's


def test_scenario_with_i_jerk_needs_j_max_and_round_trips_it() -> None:
    from velscale.sim import Scenario

    sc = paper_experiment("I-jerk", t_end=8.0)
    back = Scenario.from_dict(sc.to_dict())
    np.testing.assert_array_equal(back.limits.j_max, sc.limits.j_max)
    assert back.method == "I-jerk"
    with pytest.raises(ValidationError, match=r"method = 'I-jerk' needs a jerk bound"):
        sc.replace(limits=ScalingLimits(sc.limits.nu_max, sc.limits.a_max))
    with pytest.raises(ValidationError, match=r"method = 'I-jerk' needs a jerk bound"):
        sc.replace(limit_schedule=[(6.0, ScalingLimits(sc.limits.nu_max, sc.limits.a_max))])


def test_experiment_rates_of_i_jerk_respect_the_jerk_bound() -> None:
    from velscale.cli.experiment_cmds import start_memory

    sc = paper_experiment("I-jerk", t_end=15.0)
    r = simulate(sc)
    k0 = int(np.argmax(r.t >= sc.t_start))
    prev = np.vstack([start_memory(r), r.nubar_s[k0:-1]])
    rate = np.vstack([np.zeros(4), (r.nubar_s[k0:] - prev) / r.dt[k0:, None]])  # a_s = 0 at start
    jerk = np.abs(np.diff(rate, axis=0))
    assert np.all(jerk <= sc.limits.j_max * r.dt[k0:, None] * (1 + 1e-9) + 1e-15)
    assert np.all(np.abs(rate) <= sc.limits.a_max * (1 + 1e-9))


def test_issue_8_limits_in_the_compiled_loop_equal_the_blocks() -> None:
    base = paper_experiment("I-jerk").limits
    lim = ScalingLimits(
        base.nu_max, base.a_max, j_max=base.j_max,
        nu_min=[-0.1, -0.2, -0.15, -0.2], a_decel=[0.05, 0.4, 0.3, 0.4], deadband=[0.0, 0.0, 0.01, 0.0],
    )  # fmt: skip
    sc = paper_experiment("I-jerk", limits=lim, t_end=12.0)
    r = simulate(sc)
    _same(simulate_stepwise(sc, blocks=True), r)
    assert np.all((r.nubar_s >= lim.nu_min) & (r.nubar_s <= lim.nu_max))
    k0 = int(np.argmax(r.t >= sc.t_start))
    step = np.abs(np.diff(r.nubar_s[k0:], axis=0)) / r.dt[k0 + 1 :, None]
    assert np.all(step <= np.minimum(lim.a_max, lim.a_decel) * (1 + 1e-9))


def test_toml_scenario_takes_method_i_jerk_with_j_max(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from velscale.errors import ConfigError
    from velscale.sim import Scenario

    path = tmp_path / "jerk.toml"
    path.write_text(
        'base = "paper-experiment"\nmethod = "I-jerk"\n[time]\nt_end = 8.0\n'
        "[limits]\nj_max = [0.3, 1.0, 1.0, 1.0]\n",
        encoding="utf-8",
    )
    sc = Scenario.from_toml(path)
    assert sc.method == "I-jerk"
    assert sc.limits.j_max.tolist() == [0.3, 1.0, 1.0, 1.0]
    np.testing.assert_array_equal(sc.limits.nu_max, paper_experiment("I").limits.nu_max)
    path.write_text('base = "paper-experiment"\nmethod = "jerk"\n[limits]\nnu_max = 0.3\n')
    with pytest.raises((ValidationError, ConfigError), match=r"needs a jerk bound"):
        Scenario.from_toml(path)


def test_the_record_holds_the_law_s_rows_and_memory() -> None:
    from velscale.control._records import JERK_ROWS

    assert JERK_ROWS == JK.ROWS
    lim = paper_experiment("I-jerk").limits
    sc = CascadeController(SIM, limits=lim, method="I-jerk").kernel_record().scaler
    np.testing.assert_array_equal(sc.limits[: lim.packed.shape[0]], lim.packed)
    np.testing.assert_array_equal(sc.limits[-JERK_ROWS:], get_law("I-jerk").block.limits(lim))
    assert sc.memory.shape == (8,)
