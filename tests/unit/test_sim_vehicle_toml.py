"""Issue 7 item 4: a complete vehicle in TOML (every parameter of spec §2), errors naming the key."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from velscale.errors import ConfigError
from velscale.sim import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "custom_vehicle.toml"


def test_the_complete_vehicle_example_loads_every_parameter() -> None:
    sc = load_scenario(EXAMPLE)
    v = sc.vehicle
    assert v.m == 8.0
    np.testing.assert_array_equal(np.diag(v.I_b), [0.6, 3.0, 3.0])
    np.testing.assert_array_equal(np.diag(v.M_A), [0.8, 6.0, 6.0, 0.0, 1.5, 1.5])
    np.testing.assert_array_equal(v.d_l, [3.0, 12.0, 12.0, 0.8, 3.0, 3.0])
    np.testing.assert_array_equal(v.d_q, [4.0, 14.0, 14.0, 0.8, 4.0, 4.0])
    assert (v.B_f, v.BG, v.g) == (76.0, 0.04, 9.81)
    np.testing.assert_array_equal(np.diag(v.S_act), [1.0, 1.0, 1.0, 1.0, 1.0, 0.6])
    assert pytest.approx(78.48) == v.W
    # the controller's nominal model is the vehicle itself (no [nominal_vehicle])
    assert sc.nominal_vehicle is None


def test_the_complete_vehicle_runs_in_the_closed_loop() -> None:
    sc = load_scenario(EXAMPLE).replace(t_end=10.0)
    r = simulate(sc)
    assert np.isfinite(r.eta).all()
    assert np.abs(r.nubar_s).max() <= 1.0 + 1e-12  # ν_im = 1 of the base scenario
    assert r.metrics(5.0, 10.0).J_p < r.metrics(0.0, 5.0).J_p  # tracking once active


def _write(tmp_path: Path, vehicle: str) -> Path:
    p = tmp_path / "v.toml"
    p.write_text('base = "paper-simulation"\n[vehicle]\n' + vehicle)
    return p


FULL = (
    "m = 8.0\nI_b = [0.6, 3.0, 3.0]\nM_A = [0.8, 6.0, 6.0, 0.0, 1.5, 1.5]\n"
    "d_l = [3.0, 12.0, 12.0, 0.8, 3.0, 3.0]\nd_q = [4.0, 14.0, 14.0, 0.8, 4.0, 4.0]\n"
    "B_f = 76.0\nBG = 0.04\nS_act = [1.0, 1.0, 1.0, 1.0, 1.0, 0.6]\n"
)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("d_l = [3.0, 12.0, 12.0, 0.8, 3.0, 3.0]", "d_l = [3.0, 12.0, -1.0, 0.8, 3.0, 3.0]"),
         r"vehicle\.d_l\[2\] = -1\.0 must be"),
        (("m = 8.0", "m = -8.0"), r"vehicle\.m = -8\.0 must be .*\(kg\)"),
        (("BG = 0.04", "BG = 'high'"), r"vehicle\.BG"),
        (("S_act = [1.0, 1.0, 1.0, 1.0, 1.0, 0.6]", "S_act = [1.0, 1.0]"), r"vehicle\.S_act"),
        (("m = 8.0", "mass = 8.0"), r"vehicle\.mass"),
    ],
)  # fmt: skip
def test_vehicle_errors_name_the_key(tmp_path: Path, change: tuple[str, str], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_scenario(_write(tmp_path, FULL.replace(*change)))


def test_a_vehicle_without_base_or_preset_lists_the_missing_keys(tmp_path: Path) -> None:
    p = tmp_path / "v.toml"
    p.write_text("[vehicle]\nm = 8.0\n[limits]\nnu_max = 1.0\na_max = 1.0\n"
                 '[trajectory]\nkind = "eq24"\n')  # fmt: skip
    with pytest.raises(ConfigError, match=r"vehicle: give preset .* or all of \['I_b', 'M_A'"):
        load_scenario(p)
