"""Issue 7 item 4: Trajectory.evaluate public; TOML kinds helix, waypoints, table; user classes
save and load again (stored as their evaluated reference)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from velscale.errors import ConfigError, ValidationError
from velscale.sim import (
    HelixTrajectory,
    SampledTrajectory,
    SimResult,
    TableTrajectory,
    Trajectory,
    WaypointsTrajectory,
    load_scenario,
    paper_simulation,
    simulate,
)
from velscale.sim.trajectories import trajectory_from_dict

T = np.linspace(0.0, 20.0, 401)


def _central(traj: Trajectory, t: np.ndarray, h: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    up, dn = traj(t + h), traj(t - h)
    return (up.p - dn.p) / (2 * h), (up.dp - dn.dp) / (2 * h)


def test_helix_closed_form_and_derivatives() -> None:
    tr = HelixTrajectory(
        radius=1.5, w=0.4, phase=0.3, center_x=1.0, center_y=-2.0, z0=0.5, v_z=-0.1
    )
    ref = tr(np.array([0.0]))
    np.testing.assert_allclose(ref.p[0], [1.0 + 1.5 * np.cos(0.3), -2.0 + 1.5 * np.sin(0.3), 0.5])
    np.testing.assert_allclose(np.linalg.norm(ref.ddp[0, :2]), 1.5 * 0.4**2)  # centripetal r w²
    dp, ddp = _central(tr, T)
    np.testing.assert_allclose(tr(T).dp, dp, atol=1e-8)
    np.testing.assert_allclose(tr(T).ddp, ddp, atol=1e-8)
    with pytest.raises(ValidationError, match="radius"):
        HelixTrajectory(radius=0.0)


def test_waypoints_pass_through_the_points_with_continuous_acceleration() -> None:
    t = [0.0, 5.0, 9.0, 15.0]
    pts = [[0.0, 0.0, 0.0], [2.0, 1.0, -0.5], [3.0, -1.0, -1.0], [0.0, 0.0, 0.0]]
    tr = WaypointsTrajectory(t=t, points=pts)
    np.testing.assert_allclose(tr(np.array(t)).p, pts, atol=1e-12)
    np.testing.assert_allclose(tr(np.array([0.0, 15.0])).dp, 0.0, atol=1e-12)  # clamped
    # p̈_d is continuous at the inner knots (C² spline)
    eps = 1e-7
    for tk in t[1:-1]:
        a = tr(np.array([tk - eps, tk + eps])).ddp
        np.testing.assert_allclose(a[0], a[1], atol=1e-5)
    dp, ddp = _central(tr, np.linspace(0.5, 14.5, 57))
    ref = tr(np.linspace(0.5, 14.5, 57))
    np.testing.assert_allclose(ref.dp, dp, atol=1e-7)
    np.testing.assert_allclose(ref.ddp, ddp, atol=1e-6)
    # outside the waypoints the reference holds the end point
    out = tr(np.array([-1.0, 20.0]))
    np.testing.assert_array_equal(out.p, [pts[0], pts[-1]])
    assert not out.dp.any()
    assert not out.ddp.any()


def test_waypoint_errors_name_the_index() -> None:
    with pytest.raises(ValidationError, match=r"t\[2\] = 1.0 must be > t\[1\] = 2.0"):
        WaypointsTrajectory(t=[0.0, 2.0, 1.0], points=np.zeros((3, 3)))
    with pytest.raises(ConfigError, match=r"trajectory.points must have shape \(2, 3\)"):
        trajectory_from_dict({"kind": "waypoints", "t": [0, 1], "points": [[0, 0, 0]]})
    with pytest.raises(ConfigError, match=r"trajectory\.bc"):
        trajectory_from_dict({"kind": "waypoints", "t": [0, 1], "points": np.zeros((2, 3)).tolist(),
                              "bc": "periodic"})  # fmt: skip


def test_table_kind_reads_a_csv_and_equals_the_waypoints(tmp_path: Path) -> None:
    csv = tmp_path / "ref.csv"
    csv.write_text("# a reference\nt,x,y,z\n0,0,0,0\n4,1,2,-0.5\n10,3,0,-1\n", encoding="utf-8-sig")
    tab = trajectory_from_dict({"kind": "table", "path": str(csv)})
    assert isinstance(tab, TableTrajectory)
    way = WaypointsTrajectory(t=[0, 4, 10], points=[[0, 0, 0], [1, 2, -0.5], [3, 0, -1]])
    a, b = tab(T), way(T)
    np.testing.assert_array_equal(a.p, b.p)
    np.testing.assert_array_equal(a.ddp, b.ddp)
    # the rows are kept: the saved form rebuilds without the file
    d = tab.to_dict()
    csv.unlink()
    np.testing.assert_array_equal(trajectory_from_dict(d)(T).p, a.p)
    with pytest.raises(ConfigError, match=r"trajectory\.path"):
        trajectory_from_dict({"kind": "table", "path": str(csv)})


def test_table_csv_errors_name_line_and_column(tmp_path: Path) -> None:
    csv = tmp_path / "bad.csv"
    csv.write_text("t,x,y,z\n0,0,0,0\n1,0,abc,0\n")
    with pytest.raises(ValidationError, match=r"line 3, column y = 'abc' must be a number"):
        TableTrajectory.from_csv(csv)


def test_helix_and_waypoints_from_toml_run_in_the_closed_loop(tmp_path: Path) -> None:
    toml = tmp_path / "helix.toml"
    toml.write_text(
        'base = "paper-simulation"\n[time]\nt_end = 8.0\n'
        '[trajectory]\nkind = "helix"\nradius = 2.0\nw = 0.2\nv_z = -0.05\n'
    )
    r = simulate(load_scenario(toml))
    assert np.isfinite(r.tau).all()
    toml.write_text(
        'base = "paper-simulation"\n[time]\nt_end = 8.0\n[trajectory]\nkind = "waypoints"\n'
        "t = [0.0, 4.0, 8.0]\npoints = [[-6, -6, -2], [-4, -5, -2], [-2, -5, -1.5]]\n"
    )
    sc = load_scenario(toml)
    r = simulate(sc)
    assert r.metrics(5.0, 8.0).J_p < 10.0


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Lemniscate(Trajectory):
    """A user's own reference (not registered): a figure eight."""

    kind: ClassVar[str] = "my-lemniscate"
    a: float = 2.0
    w: float = 0.2

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, w = self.a, self.w
        s, c = np.sin(w * t), np.cos(w * t)
        s2, c2 = np.sin(2 * w * t), np.cos(2 * w * t)
        z = np.zeros_like(t)
        p = np.stack([a * s, a * s2 / 2, z], axis=1)
        dp = np.stack([a * w * c, a * w * c2, z], axis=1)
        ddp = np.stack([-a * w * w * s, -2 * a * w * w * s2, z], axis=1)
        return p, dp, ddp


def test_a_result_with_a_user_trajectory_saves_and_loads(tmp_path: Path) -> None:
    sc = paper_simulation("II", t_end=6.0, trajectory=Lemniscate())
    r = simulate(sc)
    path = r.save(tmp_path / "lem.npz")
    back = SimResult.load(path)
    assert isinstance(back.scenario.trajectory, SampledTrajectory)
    assert back.scenario.trajectory.source == "Lemniscate"
    np.testing.assert_array_equal(back.scenario.trajectory(r.t).p, Lemniscate()(r.t).p)
    np.testing.assert_array_equal(back.tau, r.tau)
    # the loaded scenario runs again to the same result (same sample times, same reference)
    again = simulate(back.scenario)
    np.testing.assert_array_equal(again.tau, r.tau)


def test_evaluate_contract_is_checked() -> None:
    class Bad(Trajectory):
        kind = "bad"

        def evaluate(self, t):  # type: ignore[no-untyped-def]
            return np.zeros((t.size, 2)), np.zeros((t.size, 3)), np.zeros((t.size, 3))

    with pytest.raises(ValidationError, match=r"Bad.evaluate: p_d must have shape \(3, 3\)"):
        Bad()(np.arange(3.0))
    with pytest.raises(NotImplementedError, match="evaluate"):
        Trajectory()(0.0)
