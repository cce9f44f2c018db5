"""The ESO step-size warning states the closed loop's real limit (issue 7 item 4), measured here."""

from __future__ import annotations

import warnings

import pytest

from velscale.control import CascadeController
from velscale.control._common import ESO_CLOSED_LOOP
from velscale.errors import DivergenceError
from velscale.sim import paper_simulation, simulate
from velscale.vehicle import SIM

OMEGA_O = 35.0  # the paper run's observer bandwidth (spec §6)


def _run(x: float):  # type: ignore[no-untyped-def]
    dt = x / OMEGA_O
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(paper_simulation("I", dt=dt, t_end=round(50.0 / dt) * dt))


def test_paper_run_is_stable_below_the_stated_limit() -> None:
    r = _run(ESO_CLOSED_LOOP)
    assert r.metrics(5.0, float(r.t[-1])).J_p == pytest.approx(2.02, abs=0.01)
    assert r.tau_peak < 20.0


def test_paper_run_diverges_above_it_although_the_eso_alone_is_stable() -> None:
    with pytest.raises(DivergenceError) as err:
        _run(1.05)  # τ_s = 0.03 s, far below the forward-Euler bound ω_o τ_s < 2
    assert 5.0 < err.value.t < 8.0  # soon after the dynamic controller starts at T_start = 5 s


def test_the_warning_names_the_closed_loop_limit() -> None:
    with pytest.warns(UserWarning, match=r"closed loop is not.*0\.95.*at or beyond that limit"):
        CascadeController(SIM, dt=0.03)
    with pytest.warns(UserWarning, match=r"measured limit ~ 0\.9.*error grows"):
        CascadeController(SIM, dt=0.015)
