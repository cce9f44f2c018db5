"""The cascade of the paper's Fig. 2 composed from the public blocks: the readable reference path.

One sample at time t_k (spec §3), each stage one call:

1. observe — `ADRController.estimate`: the ESO and η_ν advance over t_k − t_{k−1} with the data of
   sample k−1 (spec §3 step 7, deferred until the interval is known), then ν̂_k (spec §6);
2. VFO — `VFOController.step` → ν_c,k and ν̄_c,k = ν_c[[0, 3, 4, 5]] (spec §4);
3. scale — the scaling block (`velscale.scaling.VelocityScaler`, or any callable through
   `FunctionScaler`) → ν̄_s,k (spec §5, paper eq. 13-22); dormant (t_k < T_start): ν̄_s = 0. The
   start-up rule of spec §3 is a reset of the block's memory at the first active sample: to 0, or to
   clip(ν̂ reduced, D_ν) with ``bumpless``;
4. ADR — `ADRController.step` → ν_s,k and τ_k (spec §6).

`velscale.control._kernels.cascade_step` is the same composition of the same kernels in one compiled
call; ``tests/unit/test_control_composition.py`` pins the two together bit for bit.
`CascadeController.step(..., scaler=f)` runs this function with the controller's own blocks.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from velscale._validate import FloatArray
from velscale.control._common import ro
from velscale.control.adr import ADRController
from velscale.control.vfo import VFOController
from velscale.errors import ValidationError
from velscale.scaling._axes import to_reduced

__all__ = [
    "CascadeBlocks",
    "CascadeStep",
    "FunctionScaler",
    "ScalingBlock",
    "cascade_sample",
    "start_memory",
]

#: ``scaler(nubar_c, nubar_prev, dt)`` with ν̄_c (4,), the memory ν̄_s(t − τ_s) (4,) and the interval
#: dt (s); returns ν̄_s (4,) as an array, or an object with an attribute ``nu_s`` (e.g.
#: `velscale.scaling.ScalingStep`) or ``nubar_s``.
Scaler = Callable[[FloatArray, FloatArray, float], Any]


class ScalingBlock(Protocol):
    """What the composition needs of a scaling block (`velscale.scaling.VelocityScaler` has it)."""

    def reset(self, t0: float, nubar_s0: Any = None) -> None:
        """Set the memory ν̄_s(t0) = nubar_s0 at time t0 (s)."""

    def step(self, t: float, nubar_c: Any) -> Any:
        """ν̄_s at time t (s), dt = t − t_prev; a record with ``nu_s`` (or ``nubar_s``)."""


@dataclass(frozen=True, slots=True, eq=False)
class CascadeStep:
    """One sample of the cascade (a new record; arrays are read-only copies).

    Attributes
    ----------
    t, dt : float
        Sample time and the interval used by the scaling and the observer, s.
    active : bool
        False while dormant (t < T_start).
    nubar_c, nubar_s : numpy.ndarray, shape (4,)
        Commanded and scaled reduced velocities [u, p, q, r], m/s and rad/s.
    nu_c, nu_s : numpy.ndarray, shape (6,)
        The same as 6-vectors with v = w = 0.
    tau : numpy.ndarray, shape (6,)
        Generalised forces, N and N m.
    nu_hat : numpy.ndarray, shape (6,)
        ESO velocity estimate ν̂.
    s_v, s_a : float
        Scaling factors of eq. 14 and 17 (1.0 for laws without them and while dormant).
    amp_mask, rate_mask : int
        Bits of the reduced axes whose amplitude / rate limit was active (see `velscale.scaling`).
    theta_a, psi_a : float
        VFO auxiliary angles, rad.
    vfo_flags : int
        VFO guard bits (1 ψ_a held, 2 both held, 4 θ_a clamped, 8 |θ| > θ_max).
    """

    t: float
    dt: float
    active: bool
    nubar_c: FloatArray
    nubar_s: FloatArray
    nu_c: FloatArray
    nu_s: FloatArray
    tau: FloatArray
    nu_hat: FloatArray
    s_v: float
    s_a: float
    amp_mask: int
    rate_mask: int
    theta_a: float
    psi_a: float
    vfo_flags: int


class FunctionScaler:
    """A `ScalingBlock` around a function ``scaler(nubar_c, nubar_prev, dt)`` (see `Scaler`).

    Parameters
    ----------
    scaler : callable
        The law, called with copies of ν̄_c and of the memory and the interval dt = t − t_prev (s).
    memory : numpy.ndarray, shape (4,), optional
        The array that holds ν̄_s(t − τ_s) (updated in place; default a new zero array).
    t_prev : float
        Time of the previous sample, s.
    """

    __slots__ = ("memory", "scaler", "t_prev")

    def __init__(self, scaler: Scaler, memory: FloatArray | None = None, t_prev: float = 0.0):
        self.scaler = scaler
        self.memory = np.zeros(4) if memory is None else memory
        self.t_prev = float(t_prev)

    def reset(self, t0: float, nubar_s0: Any = None) -> None:
        """Memory ν̄_s(t0) = nubar_s0 (default 0) at time `t0` s."""
        self.t_prev = float(t0)
        self.memory[:] = 0.0 if nubar_s0 is None else nubar_s0

    def step(self, t: float, nubar_c: Any) -> Any:
        """``scaler(nubar_c, memory, t − t_prev)``; the memory becomes its ν̄_s."""
        out = self.scaler(np.array(nubar_c, dtype=np.float64), self.memory.copy(), t - self.t_prev)
        self.memory[:] = scaled_command(out)
        self.t_prev = float(t)
        return out


@dataclass(slots=True, eq=False)
class CascadeBlocks:
    """The blocks of one cascade and its start-up state (spec §3).

    Attributes
    ----------
    vfo : VFOController
    scaler : ScalingBlock
        E.g. `velscale.scaling.VelocityScaler` or `FunctionScaler`.
    adr : ADRController
        Its ``T_start`` ends the dormant phase; its ``dt`` is the interval of the very first sample.
    nu_max : numpy.ndarray, shape (4,)
        ν_im (m/s, rad/s), the box D_ν of the bumpless start.
    bumpless : bool
        Reset the memory to clip(ν̂[[0, 3, 4, 5]], D_ν) instead of 0 at T_start (spec §3).
    started : numpy.ndarray, shape (1,)
        1 once the scaler's memory was reset at T_start, 0 while dormant.
    nu_min : numpy.ndarray, shape (4,), optional
        The lower side of D_ν for the bumpless start (issue 8's asymmetric box); default −nu_max.
    """

    vfo: VFOController
    scaler: ScalingBlock
    adr: ADRController
    nu_max: FloatArray
    bumpless: bool = False
    started: FloatArray = field(default_factory=lambda: np.zeros(1))
    nu_min: FloatArray | None = None


def start_memory(
    nu_hat: FloatArray, nu_max: FloatArray, bumpless: bool, nu_min: FloatArray | None = None
) -> FloatArray:
    """The scaling memory at T_start (spec §3): 0, or with `bumpless` clip(ν̂[[0, 3, 4, 5]], D_ν),
    D_ν = [nu_min, nu_max] (nu_min default −nu_max, the paper's box)."""
    if not bumpless:
        return np.zeros(4)
    lo = -nu_max if nu_min is None else nu_min
    return np.minimum(np.maximum(to_reduced(nu_hat), lo), nu_max)


def scaled_command(out: Any) -> FloatArray:
    """ν̄_s (4,) from what a scaler returned: an array ((4,) or (6,)) or a record with ``nu_s``."""
    val = getattr(out, "nu_s", None)
    if val is None:
        val = getattr(out, "nubar_s", out)
    arr = np.asarray(val, dtype=np.float64)
    if arr.shape == (6,):
        arr = to_reduced(arr)
    if arr.shape != (4,) or not all(map(math.isfinite, arr.tolist())):
        raise ValidationError(
            f"scaler returned {arr!r}: must be a finite (4,) array [u, p, q, r] (m/s, rad/s)"
        )
    return arr


def cascade_sample(
    t: float, eta_m: Any, p_d: Any, dp_d: Any, ddp_d: Any, blocks: CascadeBlocks
) -> CascadeStep:
    """One control sample at time `t` s: observe → VFO → scale → ADR (paper Fig. 2, spec §3).

    Parameters
    ----------
    t : float
        Sample time, s (strictly increasing).
    eta_m : array_like, shape (6,)
        Measured configuration, m and rad.
    p_d, dp_d, ddp_d : array_like, shape (3,)
        Reference position (m), velocity (m/s) and acceleration (m/s²) at `t` (spec §7).
    blocks : CascadeBlocks
        Advanced in place.

    Returns
    -------
    CascadeStep
    """
    vfo, scaler, adr = blocks.vfo, blocks.scaler, blocks.adr
    t_prev = adr.t_prev
    dt = t - t_prev if t > t_prev else adr.dt
    nu_hat = adr.estimate(t, eta_m)  # 1. observe (spec §6)
    v = vfo.step(t, eta_m, nu_hat, p_d, dp_d, ddp_d)  # 2. VFO (spec §4)
    active = t >= adr.T_start
    s_v, s_a, amp, rate = 1.0, 1.0, 0, 0
    if not active:
        blocks.started[0] = 0.0
        nubar_s = np.zeros(4)
    else:
        if blocks.started[0] == 0.0:  # the start-up rule: a memory reset at T_start (spec §3)
            blocks.started[0] = 1.0
            scaler.reset(
                t_prev if t > t_prev else t - adr.dt,
                start_memory(nu_hat, blocks.nu_max, blocks.bumpless, blocks.nu_min),
            )
        out = scaler.step(t, v.nubar_c)  # 3. scale (spec §5)
        nubar_s = scaled_command(out)
        s_v = float(getattr(out, "s_v", 1.0))
        s_a = float(getattr(out, "s_a", 1.0))
        amp = int(getattr(out, "amp_mask", 0))
        rate = int(getattr(out, "rate_mask", 0))
    a = adr.step(t, eta_m, nubar_s)  # 4. ADR (spec §6)
    return CascadeStep(
        float(t),
        float(dt),
        bool(active),
        v.nubar_c,
        ro(nubar_s),
        v.nu_c,
        a.nu_s,
        a.tau,
        ro(nu_hat),
        s_v,
        s_a,
        amp,
        rate,
        v.theta_a,
        v.psi_a,
        v.flags,
    )
