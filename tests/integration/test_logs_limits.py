"""Issue 8's limits in issue 9's tools: the limits file and ``velscale scale`` take nu_min, a_decel
and deadband (read by `limits_from_mapping`), the what-if report counts the asymmetric box and the
deceleration limit (checked against an independent row-by-row computation), the restart after a gap
clips into the asymmetric box, and the guard brakes with the block's own timeout at a_decel."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from velscale.cli import main
from velscale.errors import ConfigError, ValidationError
from velscale.guard import GuardCore
from velscale.logs import whatif
from velscale.logs.block import block_spec, load_block_toml, make_block, spec_from_options
from velscale.scaling import ScalingLimits, VelocityScaler
from velscale.scaling.limits import limits_from_mapping

REPO = Path(__file__).resolve().parents[2]
AXES4 = ["vx", "vy", "vz", "yaw_rate"]
RATE, TIMEOUT = 20.0, 0.5


def _readme_guard_toml() -> str:
    """The first TOML block of the README section "Guarding a PX4 offboard link"."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("## Guarding a PX4 offboard link", 1)[1].split("\n## ", 1)[0]
    m = re.search(r"```toml\n(.*?)```", section, re.S)
    assert m is not None, "no TOML block in the guard section"
    return m.group(1)


def _rule_need(p: float, n: float, a: float, d: float) -> float:
    """Time the rate rule of issue 8 item 3 needs for a step p -> n (written out case by case)."""
    if p * n < 0.0:
        return abs(p) / d + abs(n) / a
    if abs(n) >= abs(p):
        return abs(n - p) / a
    return abs(p - n) / d


# -------------------------------------------------------------------------------------------------
def test_limits_file_reads_nu_min_a_decel_deadband_through_the_one_reader(tmp_path: Path) -> None:
    table = {
        "axes": AXES4,
        "units": ["m/s", "m/s", "m/s", "rad/s"],
        "nu_max": [3.0, 3.0, 2.0, 1.0],
        "nu_min": [-3.0, -3.0, -1.0, -1.0],
        "a_max": [2.0, 2.0, 1.0, 2.0],
        "a_decel": [3.0, 3.0, 1.5, 3.0],
        "deadband": [0.05, 0.05, 0.0, 0.01],
    }
    spec = block_spec({"method": "II", "timeout": 0.5, "limits": table})
    ref = limits_from_mapping({k: v for k, v in table.items() if k not in ("axes", "units")})
    for key in ("nu_max", "nu_min", "a_max", "a_decel", "deadband"):
        np.testing.assert_array_equal(getattr(spec.limits, key), getattr(ref, key))
    assert spec.limits.kernel.general
    np.testing.assert_array_equal(spec.lower, table["nu_min"])
    np.testing.assert_array_equal(spec.decel, table["a_decel"])
    # a stream of 2 fields: the block runs on those two named axes (no padding)
    two = block_spec(
        {
            "limits": {
                "axes": ["vz", "yaw_rate"],
                "nu_max": [2.0, 1.0],
                "nu_min": [-1.0, -1.0],
                "a_max": 1.0,
                "a_decel": 1.5,
            }
        }
    )
    assert two.limits.axes == ("vz", "yaw_rate")
    np.testing.assert_array_equal(two.limits.nu_min, [-1.0, -1.0])
    np.testing.assert_array_equal(two.limits.a_decel, [1.5, 1.5])
    np.testing.assert_array_equal(two.limits.deadband, 0.0)
    # the same keys from a file
    f = tmp_path / "lim.toml"
    f.write_text(
        'timeout = 0.5\n[limits]\naxes = ["u"]\nnu_max = 2.0\nnu_min = -1.0\n'
        "a_max = 1.0\na_decel = 4.0\ndeadband = 0.1\n",
        encoding="utf-8",
    )
    one = load_block_toml(f)
    assert (one.lower.tolist(), one.decel.tolist(), one.band.tolist()) == ([-1.0], [4.0], [0.1])


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            {"groups": [{"axes": ["vx", "vq"], "nu_max": 2.0, "a_max": 2.5}]},
            r"lim\.toml: limits\.groups\[0\]\.axes\[1\] = 'vq' is not an axis of the limits",
        ),
        (
            {
                "groups": [
                    {"axes": ["vx", "vy"], "nu_max": 2.0, "a_max": 2.5},
                    {"axes": ["vy", "vz"], "nu_max": 1.0, "a_max": 1.0},
                ]
            },
            r"limits\.groups\[1\]\.axes\[0\] = 'vy' is already in groups\[0\]",
        ),
        (
            {"groups": [{"axes": ["vx", "vy"], "nu_max": -2.0, "a_max": 2.5}]},
            r"limits\.groups\[0\]\.nu_max = -2\.0 must be finite and > 0 \(vx, vy; m/s\)",
        ),
        ({"groups": 3}, r"limits\.groups = 3 must be \[\[limits\.groups\]\] tables"),
        (
            {"axes": [f"a{i}" for i in range(64)]},
            r"limits\.axes has 64 names; the block scales 1 to 63",
        ),
        ({"nu_min": [-3, -3, 0.5, -1]}, r"limits\.nu_min\[2\] = 0\.5 must be <= 0 \(vz, m/s\)"),
        ({"nu_min": [-3, -3]}, r"limits\.nu_min has 2 value\(s\) but there are 4 axes"),
        (
            {"a_decel": [3, 0, 1, 1]},
            r"limits\.a_decel\[1\] = 0\.0 must be finite and > 0 "
            r"\(vy, m/s\^2\)",
        ),
        (
            {"deadband": [0, 0, 0, 1.0]},
            r"limits\.deadband\[3\] = 1\.0 must be >= 0 and < "
            r"min\(nu_max\[3\], -nu_min\[3\]\) = 1\.0 \(yaw_rate, rad/s\)",
        ),
        ({"deadband": True}, r"limits\.deadband = True must be numbers, not booleans"),
        ({"nu_min": [-3, -3, float("nan"), -1]}, r"limits\.nu_min\[2\] = nan must be finite"),
    ],
)
def test_limits_file_errors_name_the_key_index_and_axis(
    extra: dict[str, Any], message: str
) -> None:
    base = {"axes": AXES4, "nu_max": [3, 3, 2, 1], "a_max": [2, 2, 1, 2]}
    with pytest.raises(ConfigError, match=message):
        block_spec({"limits": {**base, **extra}}, source="lim.toml")


def test_readme_guard_limits_file_loads_with_its_horizontal_speed_group(tmp_path: Path) -> None:
    text = _readme_guard_toml()
    f = tmp_path / "guard.toml"
    f.write_text(text, encoding="utf-8")
    spec = load_block_toml(f)
    assert spec.axes == tuple(AXES4)
    np.testing.assert_array_equal(spec.lower, [-3.0, -3.0, -1.0, -1.0])  # climb 1, descend 2
    np.testing.assert_array_equal(spec.decel, [3.0, 3.0, 1.5, 3.0])
    assert spec.timeout == 0.5
    (group,) = spec.limits.groups  # issue 9's horizontal-speed group, as in the README
    assert (group.index, group.nu_max, group.a_max) == ((0, 1), 2.0, 2.5)
    assert spec.limit_table()["groups"] == [{"axes": ["vx", "vy"], "nu_max": 2.0, "a_max": 2.5}]


def test_options_nu_min_a_decel_deadband_name_the_option_and_field() -> None:
    axes = ("u", "p", "q")
    spec = spec_from_options(
        axes, [2.0], [1.0], "I", nu_min=[-1.0, -0.5, -0.5], a_decel=[3.0], deadband=[0.1]
    )
    np.testing.assert_array_equal(spec.limits.nu_min, [-1.0, -0.5, -0.5])
    np.testing.assert_array_equal(spec.limits.a_decel, [3.0, 3.0, 3.0])
    for kw, message in (
        (
            {"nu_min": [0.5]},
            r"--nu-min: nu_min\[0\] = 0\.5 must be finite and <= 0 \(m/s\) for "
            r"field u",
        ),
        (
            {"a_decel": [1.0, -1.0, 1.0]},
            r"--a-decel: a_decel\[1\] = -1\.0 must be finite and > 0 "
            r"\(rad/s\^2\) for field p",
        ),
        ({"deadband": [1, 2]}, r"--deadband = '1,2' must have 1 or 3 value\(s\), got 2"),
        (
            {"deadband": [0.0, 5.0, 0.0]},
            r"--deadband: deadband\[1\] = 5\.0 must be >= 0 and < "
            r"min\(nu_max\[1\], -nu_min\[1\]\) = 2\.0 \(p, rad/s\)",
        ),
    ):
        with pytest.raises(ValidationError, match=message):
            spec_from_options(axes, [2.0], [1.0], "I", **kw)  # type: ignore[arg-type]


# -------------------------------------------------------------------------------------------------
def _stream(tmp_path: Path, seed: int = 3, n: int = 400) -> tuple[Path, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.005, 0.03, n))
    c = np.column_stack(
        [
            np.repeat(rng.uniform(-4.0, 4.0, n // 20), 20) + rng.normal(0, 0.02, n),
            np.where(rng.random(n) < 0.3, rng.uniform(-0.08, 0.08, n), rng.uniform(-2, 2, n)),
        ]
    )
    src = tmp_path / "in.csv"
    rows = "".join(
        f"{tk!r},{a!r},{b!r}\n" for tk, (a, b) in zip(t.tolist(), c.tolist(), strict=True)
    )
    src.write_text("t,vz,yaw_rate\n" + rows, encoding="utf-8")
    return src, t, c


def test_scale_with_nu_min_a_decel_deadband_report_against_an_independent_count(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src, t, c = _stream(tmp_path)
    nu_max, nu_min, a_max, a_dec, db = [2.0, 1.0], [-1.0, -1.0], [1.0, 2.0], [3.0, 6.0], [0.0, 0.1]
    out, rep = tmp_path / "out.csv", tmp_path / "rep"
    code = main(
        [
            "scale",
            str(src),
            "--fields",
            "vz,yaw_rate",
            "-o",
            str(out),
            "--nu-max",
            "2,1",
            "--nu-min",
            "-1",
            "--a-max",
            "1,2",
            "--a-decel",
            "3,6",
            "--deadband",
            "0,0.1",
            "--max-gap",
            "0",
            "--report",
            str(rep),
            "--json",
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["nu_min"] == nu_min
    assert summary["a_decel"] == a_dec
    assert summary["deadband"] == db
    assert summary["limits_hold"] is True
    # the output is the library's block with the same limits (the adapter pads 2 -> 4 exactly)
    lim = ScalingLimits(
        [*nu_max, 1, 1],
        [*a_max, 1, 1],
        nu_min=[*nu_min, -1, -1],
        a_decel=[*a_dec, 1, 1],
        deadband=[*db, 0, 0],
    )
    t0 = t[0] - (t[1] - t[0])
    c4 = np.zeros((len(t), 4))
    c4[:, :2] = c
    ref = VelocityScaler(lim, "I", t0=t0).run(t, c4).nu_s[:, :2]
    got = np.loadtxt(out, delimiter=",", skiprows=1, usecols=(1, 2))
    np.testing.assert_array_equal(got, ref)
    dt = np.diff(np.r_[t0, t])
    for i, ax in enumerate(summary["axes"]):
        # independent counts, row by row with the rule written out
        for when, v in (("before", c[:, i]), ("after", ref[:, i])):
            prev = np.r_[0.0, v[:-1]]
            use = (
                np.array(
                    [_rule_need(p, x, a_max[i], a_dec[i]) for p, x in zip(prev, v, strict=True)]
                )
                / dt
            )
            tol = 0.0 if when == "before" else 1e-9
            brake = (prev * v < 0) | (np.abs(v) < np.abs(prev))
            assert ax[f"over_nu_max_{when}"] == int(np.count_nonzero(v > nu_max[i] * (1 + tol)))
            assert ax[f"under_nu_min_{when}"] == int(np.count_nonzero(v < nu_min[i] * (1 + tol)))
            assert ax[f"over_a_max_{when}"] == int(np.count_nonzero(use > 1 + tol))
            assert ax[f"over_a_decel_{when}"] == int(np.count_nonzero((use > 1 + tol) & brake))
        assert ax["under_nu_min_before"] > 0
        assert ax["over_nu_max_before"] > 0
        assert ax["over_a_decel_before"] > 0
        # braking really used a_decel > a_max: some shrinking steps are faster than a_max allows
        prev = np.r_[0.0, ref[:-1, i]]
        shrink = (prev * ref[:, i] >= 0) & (np.abs(ref[:, i]) < np.abs(prev))
        rate = np.abs(ref[:, i] - prev) / dt
        assert rate[shrink].max() > a_max[i] * 1.5
        assert rate[shrink].max() <= a_dec[i] * (1 + 1e-9)
        assert ref[:, i].min() >= nu_min[i] - 1e-12
    # the deadband: small yaw-rate commands from rest never move the output off zero by themselves
    report = json.loads((rep / "report.json").read_text(encoding="utf-8"))
    assert report["axes"][1]["deadband"] == 0.1


def test_scale_refuses_group_beside_a_limits_file_and_a_limits_file_with_limit_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src, _, _ = _stream(tmp_path, n=40)
    args = [
        "scale",
        str(src),
        "--fields",
        "vz,yaw_rate",
        "-o",
        str(tmp_path / "o.csv"),
        "--nu-max",
        "1",
        "--a-max",
        "1",
    ]
    limits = tmp_path / "lim.toml"
    limits.write_text("[limits]\nnu_max = 1.0\na_max = 1.0\n", encoding="utf-8")
    file_args = [a for a in args if a not in ("--nu-max", "--a-max", "1")]
    assert main([*file_args, "--limits", str(limits), "--group", "vz,yaw_rate:1:1"]) == 2
    assert "norm groups either in the limits file" in capsys.readouterr().err
    assert main([*args, "--nu-min", "0.5"]) == 2
    assert "--nu-min: nu_min[0] = 0.5 must be finite and <= 0 (m/s) for field vz" in (
        capsys.readouterr().err
    )
    lim = tmp_path / "l.toml"
    lim.write_text("[limits]\nnu_max = 1.0\na_max = 1.0\n", encoding="utf-8")
    assert (
        main(
            [
                "scale",
                str(src),
                "--fields",
                "vz,yaw_rate",
                "-o",
                str(tmp_path / "o.csv"),
                "--limits",
                str(lim),
                "--a-decel",
                "2",
            ]
        )
        == 2
    )
    assert "give either --limits FILE.toml or --a-decel, not both" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()


def test_restart_after_a_gap_clips_into_the_asymmetric_box() -> None:
    # axis 0: box [-2, 1] (the block's reset checks |x| <= nu_max: -1.5 needs the adapter's hull)
    spec = spec_from_options(("a", "b"), [1.0, 2.0], [1.0], "I", nu_min=[-2.0, -0.5])
    t = np.array([0.1, 0.2, 2.0, 2.1, 4.0, 4.1])
    c = np.array([[0.0, 0.0], [0.0, 0.0], [-1.5, -3.0], [-1.5, -3.0], [5.0, 1.5], [5.0, 1.5]])
    w = whatif.run_whatif(spec, t, c, where=str, max_gap=0.5)
    assert [r["row"] for r in w.restarts] == [2, 4]
    np.testing.assert_array_equal(w.nu_s[2], [-1.5, -0.5])  # -1.5 is inside [-2, 1]; -3 -> -0.5
    np.testing.assert_array_equal(w.nu_s[4], [1.0, 1.5])
    assert w.amp_mask[2] == 0b10  # only axis b was outside its box
    assert w.amp_mask[4] == 0b01
    (ra, rb) = whatif.axis_report(spec, w)
    assert (ra["under_nu_min_before"], ra["over_nu_max_before"]) == (0, 2)
    assert (rb["under_nu_min_before"], rb["over_nu_max_before"]) == (2, 0)
    assert whatif.limits_hold([ra, rb])


def test_initial_output_outside_the_asymmetric_box_is_an_error() -> None:
    spec = spec_from_options(("a",), [2.0], [1.0], "I", nu_min=[-1.0])
    with pytest.raises(
        ValidationError,
        match=r"initial\[0\] = -1\.5 must lie in the amplitude box "
        r"\[-1\.0, 2\.0\]",
    ):
        make_block(spec, initial=np.array([-1.5]))
    assert make_block(spec, initial=np.array([1.5])).nubar_s[0] == 1.5


# -------------------------------------------------------------------------------------------------
def _guard_spec(**limits: Any) -> Any:
    base = {"axes": AXES4, "nu_max": [3.0, 3.0, 2.0, 1.0], "a_max": [2.0, 2.0, 1.0, 2.0]}
    return block_spec({"method": "I", "timeout": TIMEOUT, "limits": {**base, **limits}})


def _brake_all(core: GuardCore, until: float) -> tuple[np.ndarray, np.ndarray]:
    due = core.due()
    ts, vs = [], []
    while due is not None and due < until:
        ts.append(due)
        vs.append(core.brake(due).nu_s.copy())
        due = core.due()
    return np.array(ts), np.array(vs)


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["positive", "negative"])
def test_guard_brakes_at_a_decel_and_never_overshoots_zero(sign: float) -> None:
    core = GuardCore(
        _guard_spec(a_decel=[3.0, 3.0, 1.5, 3.0], nu_min=[-3.0, -3.0, -1.0, -1.0]),
        rate=RATE,
        timeout=TIMEOUT,
    )
    t = 0.0
    cmd = sign * np.array([3.0, 1.0, 1.0, 0.5])
    for _ in range(200):
        t += 0.02
        held = core.setpoint(t, cmd).nu_s
    np.testing.assert_allclose(held, np.clip(cmd, [-3, -3, -1, -1], [3, 3, 2, 1]))
    assert core.due() == pytest.approx(t + TIMEOUT)
    ts, vs = _brake_all(core, t + 6.0)
    assert ts[0] == pytest.approx(t + TIMEOUT)
    np.testing.assert_allclose(np.diff(ts), 1.0 / RATE)
    decel = np.array([3.0, 3.0, 1.5, 3.0])
    # from the held output, at a_decel (not a_max), one period per sample; method I keeps the
    # direction: one factor for all axes, set by the axis whose a_decel binds first (eq. 17)
    x, expect = held.copy(), []
    for _ in ts:
        nz = x != 0.0
        f = min(1.0, float(np.min(decel[nz] / RATE / np.abs(x[nz])))) if nz.any() else 0.0
        x = x * (1.0 - f)
        expect.append(x.copy())
    np.testing.assert_allclose(vs, np.array(expect), atol=1e-12)
    change = np.abs(np.diff(np.vstack([held, vs]), axis=0))
    assert np.any(change > np.array([2.0, 2.0, 1.0, 2.0]) / RATE + 1e-9)  # faster than a_max
    assert np.all(vs * np.sign(held) >= 0.0)  # never changes sign
    assert np.all(change <= decel / RATE + 1e-12)  # a_decel is used
    np.testing.assert_array_equal(vs[-10:], 0.0)  # holds zero
    assert core.episodes == 1
    # a fresh setpoint resumes from the current (zero) output at a_max, direction kept (eq. 17)
    resumed = core.setpoint(ts[-1] + 0.02, cmd).nu_s
    s_a = float(np.min(np.array([2.0, 2.0, 1.0, 2.0]) * 0.02 / np.abs(cmd)))
    np.testing.assert_allclose(resumed, s_a * cmd, rtol=1e-12)


def test_guard_brakes_from_the_held_output_not_the_last_command() -> None:
    # the last setpoint was rate-limited: the autopilot held its output, braking starts there
    core = GuardCore(_guard_spec(a_decel=4.0), rate=RATE, timeout=TIMEOUT)
    core.setpoint(0.02, np.zeros(4))
    held = core.setpoint(0.04, np.array([3.0, 0.0, 0.0, 0.0])).nu_s
    assert held[0] == pytest.approx(2.0 * 0.02)
    _ts, vs = _brake_all(core, 0.04 + TIMEOUT + 0.2)
    assert vs[0, 0] == 0.0  # 0.04 braked at 4 m/s^2 over one period (0.2 m/s) reaches 0
    assert np.all(vs[:, 0] >= 0.0)


def test_guard_resumes_mid_braking_from_the_current_output() -> None:
    core = GuardCore(_guard_spec(a_decel=3.0), rate=RATE, timeout=TIMEOUT)
    t = 0.0
    for _ in range(150):
        t += 0.02
        core.setpoint(t, np.array([3.0, 0, 0, 0]))
    ts, vs = _brake_all(core, t + TIMEOUT + 0.21)
    assert len(ts) == 5
    now = vs[-1, 0]
    assert now == pytest.approx(3.0 - 5 * 3.0 / RATE)
    resumed = core.setpoint(ts[-1] + 0.02, np.array([3.0, 0, 0, 0])).nu_s[0]
    assert resumed == pytest.approx(now + 2.0 * 0.02)  # from the braked output at a_max, no jump
    assert core.due() == pytest.approx(ts[-1] + 0.02 + TIMEOUT)
    _, again = _brake_all(core, ts[-1] + 0.02 + TIMEOUT + 0.06)
    assert core.episodes == 2
    assert again[0, 0] == pytest.approx(resumed - 3.0 / RATE)


def test_guard_brakes_from_a_held_output_inside_the_deadband() -> None:
    # ramping down toward 0 the output passes 0.1, inside the deadband 0.2; the autopilot holds
    # 0.1 over the silence, so braking starts there (the hold is not a command to zero)
    core = GuardCore(_guard_spec(a_max=1.0, a_decel=1.0, deadband=0.2), rate=RATE, timeout=TIMEOUT)
    t = 0.0
    for _ in range(100):
        t += 0.02
        core.setpoint(t, np.array([0.5, 0.0, 0.0, 0.0]))
    for _ in range(20):
        t += 0.02
        held = core.setpoint(t, np.zeros(4)).nu_s
    assert held[0] == pytest.approx(0.1)
    _, vs = _brake_all(core, t + TIMEOUT + 0.3)
    np.testing.assert_allclose(vs[:3, 0], [0.05, 0.0, 0.0], atol=1e-12)


def test_scale_with_the_jerk_law_equals_the_registered_block(tmp_path):
    """``scale --method I-jerk --j-max`` (issue 11): the output is `VelocityScaler(method="I-jerk")`
    run over the same log, and the jerk bound holds between consecutive rows."""
    import numpy as np

    from velscale.cli import main
    from velscale.scaling import ScalingLimits, VelocityScaler

    t = np.arange(200) * 0.01
    u = np.where(t > 0.2, 1.0, 0.0)
    r = np.where(t > 1.0, 0.5, 0.0)
    rows = "\n".join(
        f"{a!r},{b!r},0,0,{c!r}" for a, b, c in zip(t.tolist(), u.tolist(), r.tolist(), strict=True)
    )
    (tmp_path / "in.csv").write_text("t,u,p,q,r\n" + rows + "\n")
    out = tmp_path / "out.csv"
    args = [
        "scale",
        str(tmp_path / "in.csv"),
        "-o",
        str(out),
        "--method",
        "I-jerk",
        "--nu-max",
        "1",
        "--a-max",
        "1",
        "--j-max",
        "2",
    ]
    assert main(args) == 0
    got = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:5]
    lim = ScalingLimits(1.0, 1.0, j_max=2.0)
    block = VelocityScaler(lim, method="I-jerk")
    block.reset(t[0] - 0.01)  # the block starts one interval before the first row
    want = block.run(t, np.column_stack([u, 0 * u, 0 * u, r])).nu_s
    np.testing.assert_array_equal(got, want)
    acc = np.diff(np.vstack([np.zeros(4), got]), axis=0) / 0.01
    assert np.all(np.abs(np.diff(acc, axis=0)) <= 2.0 * 0.01 * (1 + 1e-9))
    assert main([*args[:-2]]) == 2  # I-jerk without --j-max: a one-line error
