"""The composition of the public blocks = the compiled cascade, on whole runs (issue 7 item 2)."""

from __future__ import annotations

import numpy as np
import pytest

from velscale.scaling import ScalingLimits, scale_method_two
from velscale.sim import paper_experiment, paper_simulation, simulate
from velscale.sim.stepping import simulate_stepwise

FIELDS = (
    "eta",
    "nu",
    "eta_meas",
    "nubar_c",
    "nubar_s",
    "tau",
    "nu_hat",
    "s_v",
    "s_a",
    "amp_mask",
    "rate_mask",
)


def _same(a, b) -> None:  # type: ignore[no-untyped-def]
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


@pytest.mark.parametrize("method", ["I", "II"])
def test_public_blocks_equal_the_compiled_loop_on_the_paper_run(method: str) -> None:
    sc = paper_simulation(method, t_end=12.0)
    _same(simulate_stepwise(sc, blocks=True), simulate(sc))


def test_public_blocks_equal_the_compiled_loop_on_the_noisy_airship() -> None:
    sc = paper_experiment("II", t_end=12.0)  # motion-capture noise and sampling jitter
    assert sc.noise.enabled
    assert sc.jitter.enabled
    _same(simulate_stepwise(sc, blocks=True), simulate(sc))


def test_bumpless_start_is_a_memory_reset_in_both_paths() -> None:
    sc = paper_simulation("I", t_end=8.0, bumpless=True)
    _same(simulate_stepwise(sc, blocks=True), simulate(sc))


def test_custom_scaler_through_the_composition_equals_the_compiled_law() -> None:
    sc = paper_experiment("II", t_end=10.0)
    lim = ScalingLimits(nu_max=sc.limits.nu_max, a_max=sc.limits.a_max)
    calls = []

    def scaler(c, prev, dt):  # type: ignore[no-untyped-def]
        calls.append(dt)
        return scale_method_two(c, prev, lim, dt)

    a = simulate_stepwise(sc, scaler=scaler)
    b = simulate(sc)
    assert len(calls) == int(np.sum(b.t >= sc.t_start))
    _same(a, b)  # the public wrapper runs the same row kernel: identical bit for bit


def test_compiled_controller_stepped_from_python_equals_the_loop() -> None:
    sc = paper_simulation("II", t_end=6.0)
    _same(simulate_stepwise(sc), simulate(sc))
