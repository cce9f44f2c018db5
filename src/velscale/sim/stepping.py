"""The closed loop one sample at a time from Python: the readable reference path of `simulate`.

`simulate_stepwise` reads the same pre-generated inputs as `velscale.sim.simulate` (`loop_inputs`) and
runs, per sample, the measurement η_m = η + noise, one controller sample — `CascadeController.step`
(compiled, or with ``scaler=`` through the composition of the blocks), or the composition of the
public blocks themselves (`velscale.control.cascade_sample` over `VFOController`, `VelocityScaler`,
`ADRController`) — and the plant step of `Plant` (spec §3). ``tests/unit/test_sim_stepping.py`` pins it
to the compiled loop bit for bit. `Plant` is also the simulated vehicle of the real-time harnesses
(`velscale.realtime`, ``velscale table3`` / ``loop``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.control import (
    ADRController,
    CascadeBlocks,
    Scaler,
    VFOController,
    cascade_sample,
)
from velscale.sim import _loop
from velscale.sim.results import SimResult
from velscale.sim.scenario import Scenario
from velscale.sim.simulate import (
    controller_for,
    empty_logs,
    finish,
    loop_inputs,
    schedule_samples,
)
from velscale.vehicle import THETA_GUARD
from velscale.vehicle._kernels import plant_step_rk4
from velscale.vehicle.model import RigidBody

__all__ = ["Plant", "blocks_for", "simulate_stepwise"]


class Plant:
    """The simulated vehicle advanced from Python, τ held over each interval (spec §2, §3 step 6).

    Parameters
    ----------
    vehicle : RigidBody
    eta0, nu0 : array_like, shape (6,)
        Initial configuration (m, rad) and body velocities (m/s, rad/s).
    n_sub : int
        RK4 substeps per interval.
    """

    __slots__ = ("eta", "model", "n_sub", "nu")

    def __init__(self, vehicle: RigidBody, eta0: Any, nu0: Any, n_sub: int) -> None:
        self.model = vehicle.kernel_record()
        self.eta = np.array(eta0, dtype=np.float64)
        self.nu = np.array(nu0, dtype=np.float64)
        self.n_sub = int(n_sub)

    def advance(self, tau: Any, tau_dist: Any, dt: float) -> bool:
        """Advance η, ν over `dt` s (`plant_step_rk4`); False when the state is then non-finite,
        |θ| ≥ THETA_GUARD (paper Remark 1) or τ is non-finite (the checks of the compiled loop)."""
        tau = np.ascontiguousarray(tau, dtype=np.float64)
        dist = np.ascontiguousarray(tau_dist, dtype=np.float64)
        plant_step_rk4(self.eta, self.nu, tau, dist, float(dt), self.n_sub, self.model)
        ok = abs(self.eta[4]) < THETA_GUARD
        ok = ok and all(math.isfinite(v) for v in (*self.eta, *self.nu, *tau))
        return bool(ok)


def blocks_for(sc: Scenario) -> CascadeBlocks:
    """The public blocks of the scenario's cascade (the same gains, limits and start-up as
    `controller_for`), reset to t = 0 at η₀: `VFOController`, `VelocityScaler`, `ADRController`."""
    from velscale.scaling import VelocityScaler

    vfo = VFOController(sc.vfo_gains, sigma=sc.sigma)
    adr = ADRController(
        sc.vehicle if sc.nominal_vehicle is None else sc.nominal_vehicle,
        sc.adr_gains,
        dt=sc.dt,
        T_start=sc.t_start,
        mass_scale=sc.nominal_mass_scale,
    )
    scaler = VelocityScaler(sc.limits, sc.method)
    vfo.reset(0.0, sc.eta0)
    adr.reset(0.0, sc.eta0)
    lim = sc.limits
    return CascadeBlocks(
        vfo, scaler, adr, np.array(lim.nu_max), sc.bumpless, nu_min=np.array(lim.nu_min)
    )


def simulate_stepwise(
    scenario: Scenario, *, scaler: Scaler | None = None, blocks: bool = False
) -> SimResult:
    """`velscale.sim.simulate` one sample at a time from Python (same inputs, same result).

    Parameters
    ----------
    scenario : Scenario
    scaler : callable, optional
        Passed to `CascadeController.step` (see `velscale.control.Scaler`).
    blocks : bool
        Run the composition of the public blocks (`blocks_for`, `cascade_sample`) instead of a
        `CascadeController`; `scaler` must then be None.

    Returns
    -------
    SimResult
        As `simulate`; raises `velscale.errors.DivergenceError` the same way.
    """
    sc = scenario
    inputs, eta_d, dt_log = loop_inputs(sc)
    t = inputs.t
    n = t.size
    logs = empty_logs(n)
    plant = Plant(sc.vehicle, sc.eta0, sc.nu0, sc.n_sub)
    control: Callable[..., Any]
    set_limits: Callable[[Any], None]
    if blocks:
        b = blocks_for(sc)

        def control(tk: float, e: FloatArray, p: Any, dp: Any, ddp: Any) -> Any:
            return cascade_sample(tk, e, p, dp, ddp, b)

        def set_limits(lim: Any) -> None:
            from velscale.scaling import VelocityScaler

            assert isinstance(b.scaler, VelocityScaler)  # made by `blocks_for`
            b.scaler.set_limits(lim)
            b.nu_max, b.nu_min = np.array(lim.nu_max), np.array(lim.nu_min)
    else:
        ctrl = controller_for(sc)

        def control(tk: float, e: FloatArray, p: Any, dp: Any, ddp: Any) -> Any:
            return ctrl.step(tk, e, p, dp, ddp, scaler=scaler)

        set_limits = ctrl.set_limits

    changes = schedule_samples(sc, t)
    status = _loop.OK
    for k in range(n):
        for lim in changes.get(k, ()):  # the limit schedule, as in `simulate`
            set_limits(lim)
        eta_m = plant.eta + inputs.noise[k]
        st = control(float(t[k]), eta_m, inputs.p_d[k], inputs.dp_d[k], inputs.ddp_d[k])
        logs.eta[k] = plant.eta
        logs.nu[k] = plant.nu
        logs.eta_meas[k] = eta_m
        logs.tau[k] = st.tau
        logs.nu_hat[k] = st.nu_hat
        logs.nubar_c[k] = st.nubar_c
        logs.nubar_s[k] = st.nubar_s
        logs.s_v[k] = st.s_v
        logs.s_a[k] = st.s_a
        logs.amp_mask[k] = st.amp_mask
        logs.rate_mask[k] = st.rate_mask
        if k + 1 < n and not plant.advance(st.tau, inputs.tau_dist[k], t[k + 1] - t[k]):
            status = k + 1
            break
    state = _loop.PlantState(plant.eta, plant.nu, np.empty(6))
    return finish(sc, t, dt_log, eta_d, logs, state, status)
