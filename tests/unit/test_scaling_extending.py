"""docs/extending_law.md: its example law runs end to end (registered, scaled, in the closed loop)."""

from __future__ import annotations

import contextlib
import io
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from velscale.control import CascadeController
from velscale.errors import ValidationError
from velscale.scaling import VelocityScaler, get_law, scale_law
from velscale.scaling.registry import unregister_law
from velscale.vehicle import SIM

DOC = Path(__file__).resolve().parents[2] / "docs" / "extending_law.md"


@pytest.fixture(scope="module")
def example() -> Iterator[dict[str, Any]]:
    """Run the first python block of the doc exactly as written; unregister its law afterwards."""
    block = re.search(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    assert block is not None
    code = block.group(1)
    assert len(code.strip().splitlines()) <= 40  # issue 7: a new law in at most 40 lines
    ns: dict[str, Any] = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(DOC), "exec"), ns)
    ns["printed"] = out.getvalue()
    yield ns
    unregister_law("per-axis")


def test_the_documented_example_prints_what_it_says(example: dict[str, Any]) -> None:
    step = example["step"]
    np.testing.assert_allclose(step.nu_s, [0.02, 0.02, 0.0, -0.02], rtol=1e-15)
    assert step.rate_active.tolist() == [True, True, False, True]
    assert "[ 0.02  0.02  0.   -0.02] [ True  True False  True]" in example["printed"]
    assert get_law("PAC").name == "per-axis"
    with pytest.raises(ValidationError, match="is taken by the registered law 'per-axis'"):
        example["register_law"]("Per-Axis", example["per_axis_clip"])


def test_the_registered_law_runs_in_every_entry_point(example: dict[str, Any]) -> None:
    limits = example["limits"]
    rng = np.random.default_rng(3)
    c = rng.normal(scale=1.5, size=(200, 4)) * limits.nu_max
    t = np.cumsum(rng.uniform(0.005, 0.02, 200))
    block = VelocityScaler(limits, "per-axis")
    run = block.run(t, c)
    # the same by hand (eq. 9, 12-13): clip to prev ± a dt, then to D_ν
    prev, dt_prev = np.zeros(4), 0.0
    for k in range(200):
        d = limits.a_max * (t[k] - dt_prev)
        want = np.clip(np.clip(c[k], prev - d, prev + d), -limits.nu_max, limits.nu_max)
        np.testing.assert_array_equal(run.nu_s[k], want)
        prev, dt_prev = want, t[k]
    steps = VelocityScaler(limits, "pac")
    for k in range(200):
        assert np.array_equal(steps.step(float(t[k]), c[k]).nu_s, run.nu_s[k])
    prevs = np.vstack([np.zeros(4), run.nu_s[:-1]])
    batch = scale_law("per-axis", c, prevs, limits, np.diff(t, prepend=0.0))
    np.testing.assert_array_equal(batch.nu_s, run.nu_s)
    np.testing.assert_array_equal(batch.rate_mask, run.rate_mask)
    with pytest.raises(ValidationError, match=r"nubar_s_prev\[1\] = 0.7 must lie in the amplitude"):
        scale_law("per-axis", c[0], [0, 0.7, 0, 0], limits, 0.01)  # memory=True: validated


def test_the_registered_law_closes_the_loop(example: dict[str, Any]) -> None:
    limits = example["limits"]
    w, dt, t_start = 2 * math.pi / 40.0, 0.01, 0.3

    def ref(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # paper eq. 24 (spec §7)
        s, c, s2, c2 = math.sin(w * t), math.cos(w * t), math.sin(2 * w * t), math.cos(2 * w * t)
        return (
            np.array([2 * c, 4 * s, s2]),
            np.array([-2 * w * s, 4 * w * c, 2 * w * c2]),
            np.array([-2 * w * w * c, -4 * w * w * s, -4 * w * w * s2]),
        )

    def scaler(c: np.ndarray, prev: np.ndarray, d: float) -> Any:
        return scale_law("per-axis", c, prev, limits, d)

    runs = {}
    for name, kw in (("per-axis", {"scaler": scaler}), ("I", {})):
        ctrl = CascadeController(
            SIM, nu_max=limits.nu_max, a_max=limits.a_max, method="I", T_start=t_start
        )
        eta, nu = np.array([-1.0, -1.0, -0.5, 0.0, 0.0, 0.3]), np.zeros(6)
        ctrl.reset(0.0, eta)
        out = []
        for k in range(151):
            st = ctrl.step(k * dt, eta, *ref(k * dt), **kw)
            out.append(st)
            eta, nu = SIM.step_rk4(eta, nu, st.tau, dt)
        assert np.isfinite(eta).all()
        assert np.isfinite(nu).all()
        runs[name] = out
    active = np.array([st.nubar_s for st in runs["per-axis"] if st.active])
    assert len(active) > 100
    assert np.all(np.abs(active) <= limits.nu_max)  # (9) at every sample
    steps = np.diff(np.vstack([np.zeros(4), active]), axis=0)
    assert np.all(np.abs(steps) <= limits.a_max * dt * (1 + 1e-12))  # (12) at every sample
    assert any(st.rate_mask for st in runs["per-axis"])  # the law acted (and reported it)
    other = np.array([st.nubar_s for st in runs["I"] if st.active])
    assert not np.array_equal(active, other)  # a different law than method I, in the same loop
