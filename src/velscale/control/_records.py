"""The named records that the compiled cascade reads and writes (paper Fig. 2, spec §3-6).

Each block of the cascade keeps its gains and memory in one `typing.NamedTuple` of floats and arrays,
which Numba compiles in nopython mode; the kernels in `velscale.control._kernels` read fields by name
(``vfo.k_p``, ``obs.z``, ``scaler.memory``). Scalars that change from sample to sample are one-element
arrays (``obs.t_prev[0]``), because a NamedTuple itself is immutable. All arrays are float64 and
C-contiguous. The Python blocks (`VFOController`, `ADRController`, `CascadeController`) own these
records; a compiled loop that is handed a record advances that block.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Bits of `VFOGuide.flags` (spec §4.6).
FLAG_PSI_HELD = 1  #: ψ_a held (ρ < ε_ρ)
FLAG_BOTH_HELD = 2  #: both auxiliary angles held (‖h‖ < ε_h)
FLAG_THETA_CLAMPED = 4  #: θ_a clamped to ±θ_max
FLAG_THETA_LARGE = 8  #: |θ| > θ_max


class Reference(NamedTuple):
    """The reference at one sample (spec §7): p_d (m), ṗ_d (m/s), p̈_d (m/s²), each (3,)."""

    p: FloatArray
    dp: FloatArray
    ddp: FloatArray


class VFOState(NamedTuple):
    """Gains (spec §4, `VFOGains`) and memory of the VFO kinematic controller."""

    k_p: float  #: position gain, 1/s
    k_a: float  #: orientation gain, 1/s
    k_phi: float  #: roll gain, 1/s
    sigma: float  #: motion strategy ±1 (spec §4.2)
    theta_max: float  #: clamp of θ_a, rad
    eps_h: float  #: ‖h‖ below which both angles are held, m/s
    psi_a: FloatArray  #: (1,) ψ_a of the last sample, rad (continuous)
    theta_a: FloatArray  #: (1,) θ_a of the last sample, rad
    initialised: FloatArray  #: (1,) 0 until the first sample set ψ_a, θ_a (then 1)


class VFOGuide(NamedTuple):
    """What one VFO sample computed besides ν_c (returned by `vfo_core`; spec §4.2-4.6)."""

    theta_a: float  #: rad
    psi_a: float  #: rad
    dtheta_a: float  #: rad/s (0 while held or clamped)
    dpsi_a: float  #: rad/s
    h_norm: float  #: ‖h‖, m/s
    rho: float  #: ‖h_xy‖, m/s
    u_c: float  #: pushing command, m/s
    flags: int  #: FLAG_* bits


class ObserverState(NamedTuple):
    """The output-feedback ADR's ESO and virtual configuration η_ν (spec §6)."""

    omega_o: float  #: observer bandwidth, rad/s
    B_hat: FloatArray  #: (6, 6) nominal input matrix B̂ = M̂⁻¹ S_act
    z: FloatArray  #: (3, 6) ẑ₁ ≈ ξ, ẑ₂ ≈ ξ̇, ẑ₃ ≈ F, one column per component of ξ
    eta_v: FloatArray  #: (6,) η_ν
    eta_prev: FloatArray  #: (6,) η measured at the previous sample
    t_prev: FloatArray  #: (1,) time of the previous sample, s
    dt_last: FloatArray  #: (1,) interval of the last observer update, s
    #: B̂ has only zeros off the diagonal (every preset): B̂τ skips the products with them
    #: (`velscale.vehicle._kernels.matrix_product`, bit for bit the full product)
    diagonal: bool = False


class ADRLaw(NamedTuple):
    """The error-based ADR law τ = B̂⁺J⁻¹(η)(ω_c ẑ₂ + ẑ₃) (spec §6)."""

    omega_c: float  #: controller bandwidth, rad/s
    B_pinv: FloatArray  #: (6, 6) B̂⁺
    diagonal: bool = False  #: B̂⁺ has only zeros off the diagonal (as `ObserverState.diagonal`)


class SFADRState(NamedTuple):
    """The state-feedback ADR of spec §6 (end): its gains, 2nd-order ESO and last error."""

    omega_c: float  #: controller bandwidth, rad/s
    omega_o: float  #: observer bandwidth, rad/s
    B_hat: FloatArray  #: (6, 6) B̂
    B_pinv: FloatArray  #: (6, 6) B̂⁺
    z: FloatArray  #: (2, 6) ẑ₁ ≈ e, ẑ₂ ≈ F_ν
    t_prev: FloatArray  #: (1,) time of the previous sample, s
    e: FloatArray  #: (6,) e = ν_s − ν measured at the previous sample, m/s and rad/s


class ScalerState(NamedTuple):
    """The velocity-scaling block inside the cascade (spec §5): its law, limits and memory.

    ``code`` is the law's code (`velscale.scaling.get_law(name).code` of a built-in law, or the
    `LawBlock.cascade_code` of "I-jerk"; looked up once by `velscale.control.cascade.method_code`);
    ``limits`` is `ScalingLimits.packed`, which the compiled stage turns into the laws' `KernelLimits`
    record (`velscale.scaling._kernels.unpack_limits`); ``memory`` is ν̄_s(t − τ_s). "I-jerk"
    (issue 11) also keeps its previous rate a_s(t − τ_s) in ``memory[4:8]`` and reads its own
    packed limits (`velscale.scaling._jerk_support.block_limits`), the last `JERK_ROWS` rows of
    ``limits``; for the other laws both stay zero and are not read. (Packed into the existing
    arrays, not two more fields: every array of the record costs the per-sample call, measured
    2-3 % of a paper run with two more, `benchmarks/bench_jerk_loop.py`.)
    """

    code: int  #: law code of `velscale.scaling._kernels.apply_law`, or `_jerk.CASCADE_CODE`
    bumpless: bool  #: at T_start the memory starts from clip(ν̄̂, D_ν) instead of 0 (spec §3)
    #: (P + JERK_ROWS, 4): `ScalingLimits.packed` (P = `PACKED_ROWS` rows), then "I-jerk"'s
    limits: FloatArray
    memory: FloatArray  #: (8,) ν̄_s, then a_s ("I-jerk"; 0 at T_start) of the previous sample
    started: FloatArray  #: (1,) 1 once the memory was reset at T_start, 0 while dormant


#: Rows of "I-jerk"'s packed limits at the end of `ScalerState.limits` ([ν_m; a; j_m; ν_min;
#: deadband], `velscale.scaling._jerk.ROWS`).
JERK_ROWS = 5


class CascadeBuffers(NamedTuple):
    """The cascade's output arrays; after every sample they hold that sample's values.

    A compiled loop copies them into its logs. Do not keep references across samples expecting old
    values.
    """

    nubar_c: FloatArray  #: (4,) ν̄_c = [u_c, p_c, q_c, r_c], m/s, rad/s
    nubar_s: FloatArray  #: (4,) ν̄_s (0 while dormant)
    nu_c: FloatArray  #: (6,) ν_c = [u_c, 0, 0, p_c, q_c, r_c]
    nu_s: FloatArray  #: (6,) ν_s = [u_s, 0, 0, p_s, q_s, r_s] applied to the ADR (0 while dormant)
    tau: FloatArray  #: (6,) τ, N and N m (0 while dormant)
    nu_hat: FloatArray  #: (6,) ν̂ from the ESO, m/s and rad/s


class CascadeState(NamedTuple):
    """The whole cascade of Fig. 2: the records of its blocks, its outputs and scratch."""

    t_start: float  #: end of the dormant phase, s (absolute time)
    dt_nominal: float  #: nominal τ_s, the interval of the very first sample, s
    vfo: VFOState
    observer: ObserverState
    scaler: ScalerState
    adr: ADRLaw
    out: CascadeBuffers
    work: FloatArray  #: (8, 6) scratch rows of the kernels (6-7: `vehicle._kernels.keep_attitude`)


class CascadeSample(NamedTuple):
    """What `cascade_step` returns besides the buffers: the scalars of one sample."""

    dt: float  #: interval used by the observer and the scaling, s
    active: bool  #: t ≥ T_start
    s_v: float  #: eq. 14 factor (1 for laws without it and while dormant)
    s_a: float  #: eq. 17 factor
    amp_mask: int  #: bits of the reduced axes whose amplitude limit was active
    rate_mask: int  #: bits of the reduced axes whose rate limit was active
    theta_a: float  #: VFO auxiliary pitch, rad
    psi_a: float  #: VFO auxiliary yaw, rad
    vfo_flags: int  #: `VFOGuide.flags`


def plain(record: tuple[Any, ...]) -> tuple[Any, ...]:
    """`record` with every nested NamedTuple turned into a plain tuple (the same arrays).

    Numba types a plain tuple in C (from a fingerprint) but a NamedTuple in Python, which for a
    `CascadeState` costs more than the rest of the call (figures: ``benchmarks/bench_architecture.py``);
    `velscale.control._kernels.cascade_step_plain` rebuilds the record in compiled code. Used only by
    the per-sample Python call `CascadeController.step`.
    """
    return tuple(plain(v) if isinstance(v, tuple) else v for v in record)
