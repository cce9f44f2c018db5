"""Issue 8's limits in the closed loop (issue 7's seam): the compiled cascade runs the full
`ScalingLimits` (nu_min, a_decel, deadband) and a limit schedule, the same as the public blocks."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from velscale.control import CascadeController
from velscale.errors import ConfigError, ValidationError
from velscale.scaling import ScalingLimits, register_law
from velscale.scaling import _kernels as SK
from velscale.scaling.registry import unregister_law
from velscale.sim import Scenario, paper_simulation, simulate
from velscale.sim.stepping import simulate_stepwise
from velscale.vehicle import SIM

FIELDS = ("eta", "nu", "nubar_c", "nubar_s", "tau", "nu_hat", "s_v", "s_a", "amp_mask", "rate_mask")
#: A slow zone for the paper run (whose u_s sits at ν_1m = 1 m/s from t ≈ 6 s): ν_1m halves and the
#: surge brakes at a_decel = 0.5 m/s².
SLOW = ScalingLimits([0.5, 1.0, 1.0, 1.0], 1.0, a_decel=[0.5, 1.0, 1.0, 1.0])


def _same(a, b) -> None:  # type: ignore[no-untyped-def]
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


@pytest.mark.parametrize("method", ["I", "II", "saturation"])
def test_general_limits_run_compiled_as_in_the_public_blocks(method: str) -> None:
    lim = ScalingLimits(
        1.0, 1.0, nu_min=[-0.3, -0.6, -0.6, -0.4], a_decel=0.6, deadband=[0.0, 0.01, 0.01, 0.0]
    )
    sc = paper_simulation(method, t_end=9.0, limits=lim, bumpless=True)
    r = simulate(sc)
    _same(r, simulate_stepwise(sc, blocks=True))  # the compiled seam = VelocityScaler, bit for bit
    act = r.t >= sc.t_start
    s = r.nubar_s[act]
    assert np.all((s <= lim.nu_max) & (s >= lim.nu_min))  # the asymmetric box (9) at every sample
    assert not np.array_equal(
        s, simulate(paper_simulation(method, t_end=9.0, bumpless=True)).nubar_s[act]
    )


def test_controller_takes_limits_or_the_paper_box() -> None:
    lim = ScalingLimits([0.8, 1.0, 1.0, 0.7], [1.0, 2.0, 2.0, 1.0])
    a = CascadeController(SIM, limits=lim)
    b = CascadeController(SIM, nu_max=[0.8, 1.0, 1.0, 0.7], a_max=[1.0, 2.0, 2.0, 1.0])
    assert a.limits is lim
    np.testing.assert_array_equal(a.kernel_record().scaler.limits, b.kernel_record().scaler.limits)
    np.testing.assert_array_equal(b.nu_max, lim.nu_max)
    with pytest.raises(ValidationError, match="either limits or nu_max/a_max"):
        CascadeController(SIM, limits=lim, nu_max=1.0)
    with pytest.raises(ValidationError, match="limits must be a ScalingLimits, got dict"):
        CascadeController(SIM, limits={"nu_max": 1.0})  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="unexpected keyword 'nu_mx'"):
        CascadeController(SIM, nu_mx=1.0)
    with pytest.raises(ValidationError, match="limits must be a ScalingLimits"):
        a.set_limits(0.5)  # type: ignore[arg-type]


def test_a_user_registered_law_is_refused_by_the_compiled_path_and_runs_through_the_blocks() -> (
    None
):
    register_law("seam-clip", SK.saturation, memory=False, limit_fields=("nu_max",))
    try:
        with pytest.raises(ValidationError, match=r"'seam-clip' is a user-registered law.*scaler="):
            CascadeController(SIM, method="seam-clip")
        sc = paper_simulation("seam-clip", t_end=7.0)
        with pytest.raises(ValidationError, match="simulate_stepwise"):
            simulate(sc)
        # the same row kernel as saturation: the composition reproduces the compiled built-in law
        _same(simulate_stepwise(sc, blocks=True), simulate(sc.replace(method="saturation")))
    finally:
        unregister_law("seam-clip")


@pytest.mark.parametrize("method", ["I", "II"])
def test_slow_zone_ramps_down_at_a_decel_in_the_compiled_loop(method: str) -> None:
    t_zone = 8.0
    sc = paper_simulation(method, t_end=11.0, limit_schedule=((t_zone, SLOW),))
    r = simulate(sc)
    _same(r, simulate_stepwise(sc, blocks=True))  # the block's set_limits, the same ramp
    _same(r, simulate_stepwise(sc))  # CascadeController.set_limits between compiled steps
    k = int(np.searchsorted(r.t, t_zone))  # the first sample with t >= t_i
    plain = simulate(paper_simulation(method, t_end=11.0))
    for f in FIELDS:  # nothing changes before the zone
        np.testing.assert_array_equal(getattr(r, f)[:k], getattr(plain, f)[:k], err_msg=f)
    u = r.nubar_s[:, 0]
    assert u[k - 1] == 1.0  # cruising at the old limit
    j = k + int(np.argmax(u[k:] <= 0.5))  # the ramp reaches the new box here
    du = np.diff(u[k - 1 : j + 1])
    assert np.all(du < 0.0)  # no jump up, no sign flip: straight down toward the box
    assert np.all(-du <= 0.5 * r.dt[k : j + 1] * (1 + 1e-12))  # braking at a_decel (12)
    assert 95 <= j - k <= 101  # 0.5 m/s at 0.5 m/s² ≈ 1 s ≈ 100 samples
    assert np.all(u[j:] <= 0.5)  # (9) holds again from the sample the ramp reached the box


def test_schedule_from_toml_round_trips_and_errors_name_the_key() -> None:
    text = """
base = "paper-simulation"
[time]
t_end = 10.0
[limits]
nu_max = [1.0, 1.0, 1.0, 1.0]
[[limits.schedule]]
t = 8.0
nu_max = [0.5, 1.0, 1.0, 1.0]
a_decel = [0.5, 1.0, 1.0, 1.0]
[[limits.schedule]]
t = 9.0
deadband = 0.01
"""
    sc = Scenario.from_dict(tomllib.loads(text))
    (t0, l0), (t1, l1) = sc.limit_schedule
    assert (t0, t1) == (8.0, 9.0)
    np.testing.assert_array_equal(l0.packed, SLOW.packed)
    np.testing.assert_array_equal(l1.nu_max, SLOW.nu_max)  # an entry keeps what it does not give
    np.testing.assert_array_equal(l1.deadband, 0.01)
    back = Scenario.from_dict(sc.to_dict())
    for (ta, la), (tb, lb) in zip(back.limit_schedule, sc.limit_schedule, strict=True):
        assert ta == tb
        np.testing.assert_array_equal(la.packed, lb.packed)
    assert "schedule" not in paper_simulation("I").to_dict()["limits"]
    base = 'base = "paper-simulation"\n[limits]\n'
    for body, message in (
        ("[[limits.schedule]]\nnu_max = 0.5", r"limits\.schedule\[0\]\.t is missing"),
        ("[[limits.schedule]]\nt = 1.0\nnu_mx = 0.5", r"limits\.schedule\[0\]\.nu_mx: unknown"),
        ("[[limits.schedule]]\nt = 1.0\na_decel = 0", r"limits\.schedule\[0\]\.a_decel\[0\] = 0"),
        ("[[limits.schedule]]\nt = 1.0", r"limits\.schedule\[0\] changes no limit"),
        (
            "[[limits.schedule]]\nt = 2.0\nnu_max = 0.5\n[[limits.schedule]]\nt = 1.0\nnu_max = 0.4",
            r"limits\.schedule\[1\]\.t = 1\.0 must be > the previous entry's t = 2\.0 \(s\)",
        ),
        (
            "[[limits.schedule]]\nt = 99.0\nnu_max = 0.5",
            r"limits\.schedule\[0\]\.t = 99\.0 must be <= t_end",
        ),
        (
            "[[limits.schedule]]\nt = -1.0\nnu_max = 0.5",
            r"limits\.schedule\[0\]\.t = -1 must be >= 0",
        ),
        ("nu_min = [-1, 0.2, -1, -1]", r"limits\.nu_min\[1\] = 0\.2 must be <= 0 \(rad/s\)"),
    ):
        with pytest.raises(ConfigError, match=message):
            Scenario.from_dict(tomllib.loads(base + body))
    with pytest.raises(ValidationError, match=r"limit_schedule\[0\] = 3\.0 must be a pair"):
        paper_simulation("I", limit_schedule=(3.0,))
    with pytest.raises(ValidationError, match=r"limit_schedule\[0\]\.t = nan"):
        paper_simulation("I", limit_schedule=((math.nan, SLOW),))
