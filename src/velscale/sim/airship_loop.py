"""The airship controller and plant of the control-loop studies (paper §5): Table 3 and the real-time loop.

`Bench` is one airship controller (`velscale.control.CascadeController` of
`velscale.sim.paper_experiment`) beside its simulated plant (`velscale.sim.stepping.Plant`, spec §3
step 6): ``control`` is the part a loop times, ``advance`` the world between two samples.
`measure_table3` times the whole controller step back to back per variant, the variants taken in
turn (`velscale.realtime.time_interleaved`): the achievable loop frequency f and the σ of the step
time of Table 3. `run_loop` runs the controller at a fixed rate against wall-clock time
(`velscale.realtime.run_fixed_rate`). The CLI commands ``table3`` and ``loop``
(`velscale.cli.experiment_cmds`) call them; the wall clock is read only in `velscale.realtime` and
through the ``clock`` of `run_loop`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from velscale.errors import DivergenceError, ValidationError
from velscale.realtime import LoopReport, StepTiming, run_fixed_rate, time_interleaved

__all__ = [
    "PAPER_TABLE3",
    "TABLE3_VARIANTS",
    "Bench",
    "measure_table3",
    "prepare_variant",
    "run_loop",
    "table3_json",
]

#: The paper's Table 3: loop frequency f (Hz) and std of the sampling time σ_s (s).
PAPER_TABLE3: dict[str, dict[str, float]] = {
    "I": {"f_hz": 164.52, "sigma_s": 0.0003},
    "II": {"f_hz": 84.57, "sigma_s": 0.0023},
}
#: Table 3's variants. "I-blocks" is method I through the same composition of the public blocks as
#: "II-qp" (a hooked scaler, `CascadeController.step(scaler=...)`), so II-qp / I-blocks is the cost of
#: the QP alone; I and II run the compiled sample.
TABLE3_VARIANTS = ("I", "II", "I-blocks", "II-qp")


class Bench:
    """One airship controller and plant: ``control(t)`` is the timed part, ``advance(dt)`` is not.

    The plant is the scenario's vehicle, `velscale.sim.stepping.Plant` (the simulator's RK4 kernel,
    τ held over each interval, spec §3 step 6); the controller (`CascadeController.step`, with the
    QP through the composition of the blocks) sees η plus motion-capture noise.
    """

    def __init__(self, variant: str, *, noise: bool = True, seed: int = 0) -> None:
        from velscale.scaling import canonical_method
        from velscale.sim import controller_for, paper_experiment
        from velscale.sim.stepping import Plant

        key = variant.strip().lower() if isinstance(variant, str) else ""
        use_qp = key in ("ii-qp", "qp")
        use_blocks = key == "i-blocks"
        try:
            base = "II" if use_qp else "I" if use_blocks else canonical_method(variant)
        except ValidationError:
            raise ValidationError(
                f"method = {variant!r} must be one of I, II, I-blocks, II-qp, saturation, none"
            ) from None
        sc = paper_experiment(base, noise=noise, seed=seed)
        self.scenario = sc
        self.ctrl = controller_for(sc)
        self.scaler = None
        if use_blocks:
            from velscale.scaling import scale_method_one

            lim = sc.limits

            def method_one(nubar_c: Any, prev: Any, dt: float) -> Any:
                return scale_method_one(nubar_c, prev, lim, dt)

            self.scaler = method_one
        if use_qp:
            from velscale.scaling import scale_method_two_qp

            limits = sc.limits

            def qp(nubar_c: Any, prev: Any, dt: float) -> Any:
                return scale_method_two_qp(nubar_c, prev, limits, dt)

            # fail now, with a clear message, if DAQP is missing
            qp(np.zeros(4), np.zeros(4), sc.dt)
            self.scaler = qp
        self.rng = np.random.default_rng(seed)
        self.noise_std = np.r_[np.full(3, sc.noise.position_std), np.full(3, sc.noise.angle_std)]
        self.plant = Plant(sc.vehicle, sc.eta0, sc.nu0, sc.n_sub)
        self.tau = np.zeros(6)
        self.tau_dist = np.ascontiguousarray(np.broadcast_to(sc.tau_dist, (6,)), dtype=np.float64)
        self.t = 0.0
        self.t_prev = 0.0
        self._traj = sc.trajectory
        self.log_t: list[float] = []
        self.log_ep: list[float] = []

    def reference(self, t: float) -> tuple[Any, Any, Any]:
        ref = self._traj(t)
        return ref.p[0], ref.dp[0], ref.ddp[0]

    def measure(self) -> Any:
        return self.plant.eta + self.noise_std * self.rng.standard_normal(6)

    def control(self, t: float, eta_m: Any, ref: tuple[Any, Any, Any]) -> None:
        step = self.ctrl.step(t, eta_m, *ref, scaler=self.scaler)
        self.tau[:] = step.tau

    def advance(self, dt: float) -> None:
        p = self.plant
        p.advance(self.tau, self.tau_dist, dt)  # |θ| at the guard: the controller raises
        self.t += dt
        if not (np.isfinite(p.eta).all() and np.isfinite(p.nu).all()):
            raise DivergenceError(
                f"the simulated plant diverged at t = {self.t:.4f} s: eta = {p.eta.tolist()}, "
                f"nu = {p.nu.tolist()}",
                t=self.t,
            )


def prepare_variant(
    variant: str, iterations: int
) -> tuple[Callable[[int], None], Callable[[int], None]]:
    """A controller of one variant run past the dormant phase: its timed ``step(k)`` and untimed
    ``between(k)`` (plant advanced by τ_s, new noisy measurement), for k = 0 … iterations−1.

    References and noisy measurements are prepared outside the timed region.
    """
    b = Bench(variant)
    dt = b.scenario.dt
    # start timing after the dormant phase (T_start) so that every timed step does the full work
    warm = int(np.ceil(b.scenario.t_start / dt)) + 10
    t_grid = np.arange(1, warm + iterations + 1) * dt
    ref = b.scenario.trajectory(t_grid)
    meas = [b.measure()]

    def step(k: int) -> None:
        j = k + warm
        b.control(float(t_grid[j]), meas[0], (ref.p[j], ref.dp[j], ref.ddp[j]))

    def between(k: int) -> None:
        b.advance(dt)
        meas[0] = b.measure()

    for k in range(-warm, 0):
        step(k)
        between(k)
    return step, between


def measure_table3(
    iterations: int, *, variants: tuple[str, ...] = TABLE3_VARIANTS, block: int = 500
) -> dict[str, StepTiming]:
    """Time `iterations` controller steps per variant, the variants taken in turn in blocks."""
    if iterations < 100:
        raise ValidationError(f"iterations = {iterations} must be >= 100")
    from velscale._memory import check_fits  # time grid, references, timings: ~100 B per step

    check_fits(
        100.0 * iterations * len(variants),
        f"table3 ({iterations} iterations per method)",
        hint="lower --iterations",
    )
    contenders = {v: prepare_variant(v, iterations) for v in variants}
    return time_interleaved(contenders, iterations, block=block)


def table3_json(timings: dict[str, StepTiming]) -> dict[str, Any]:
    """``{"methods": {variant: {"f_hz", "sigma_s", ...}}}`` plus the paper's values."""
    methods = {
        k: {
            "f_hz": v.f_hz,
            "sigma_s": v.std_s,
            "mean_s": v.mean_s,
            "median_s": v.median_s,
            "p99_s": v.p99_s,
            "max_s": v.max_s,
            "n": v.n,
        }
        for k, v in timings.items()
    }
    ratios = {}
    if "I" in timings:
        for k, v in timings.items():
            ratios[k] = v.f_hz / timings["I"].f_hz
    return {"methods": methods, "ratio_to_I": ratios, "paper": PAPER_TABLE3}


def run_loop(
    variant: str, *, rate: float, duration: float, noise: bool = True, seed: int = 0, **kw: Any
) -> tuple[LoopReport, dict[str, Any]]:
    """Run the airship controller at `rate` Hz for `duration` s against the simulated plant.

    Each release at measured time t advances the plant from the previous release to t with the held
    τ, measures η (with noise), evaluates the reference and runs the controller with that time, so
    the scaler sees the real interval (eq. 13). Extra keywords (``clock``, ``sleep``) go to
    `run_fixed_rate`. Returns the loop report and the tracking result of the run.
    """
    # warm up on a throw-away copy: loading the compiled kernels takes ~0.1 s on the first call,
    # which would otherwise be the first (overrun) step of the real-time run
    w = Bench(variant, noise=noise, seed=seed)
    for k in range(1, 4):
        w.control(k * w.scenario.dt, w.measure(), w.reference(k * w.scenario.dt))
        w.advance(w.scenario.dt)
    b = Bench(variant, noise=noise, seed=seed)
    clock = kw.get("clock") or time.perf_counter
    e_p: list[float] = []
    t_log: list[float] = []
    ctrl_s: list[float] = []

    def step(t: float) -> None:
        if t > b.t_prev:
            b.advance(t - b.t_prev)  # the world between two samples (not the controller's cost)
        b.t_prev = t
        ref = b.reference(t)
        eta_m = b.measure()
        c0 = clock()
        b.control(t, eta_m, ref)
        ctrl_s.append(clock() - c0)
        e_p.append(float(np.linalg.norm(ref[0] - b.plant.eta[:3])))
        t_log.append(t)

    report = run_fixed_rate(step, rate=rate, duration=duration, **kw)
    tracking = {
        "simulated_s": t_log[-1] if t_log else 0.0,
        "e_p_final_m": e_p[-1] if e_p else float("nan"),
        "e_p_max_m": max(e_p) if e_p else float("nan"),
        # the controller alone; the loop's step time also holds the simulated plant and reference
        "controller_mean_s": float(np.mean(ctrl_s)) if ctrl_s else float("nan"),
        "controller_max_s": float(np.max(ctrl_s)) if ctrl_s else float("nan"),
    }
    return report, tracking
