r"""The velocity-scaling block (Łakomy & Michałek, §2.2-3, eq. 9-22): limits, laws, stateful block.

Theory
------
The kinematic controller commands ν̄_c = [u_c, p_c, q_c, r_c] (eq. 6-8). The block returns a scaled
ν̄_s that respects, on each reduced axis i, the amplitude limit |ν_is| ≤ ν_im (eq. 9, ν̄_s ∈ D_ν) and
the rate limit |dν_is/dt| ≤ a_im (eq. 10), over one sampling interval τ_s
|ν_is(t) − ν_is(t − τ_s)| ≤ ν̃_i = a_im τ_s (eq. 12-13, the box D_a).

Both methods first prescale ν̄*_c = s_v ν̄_c ∈ D_ν (eq. 14-15). **Method I** shrinks the change
Δ* = ν̄*_c − ν̄_s(t − τ_s) by one factor s_a until it fits in D_a (eq. 16-19), keeping its direction.
**Method II** takes the point of D_ν ∩ (ν̄_s(t − τ_s) + D_a) nearest to ν̄*_c (eq. 20-22 as corrected
in the controller spec §5.3), a per-axis clip (proof in `scale_method_two`). **Saturation** clips
each axis to D_ν and ignores the rate (the paper's baseline).

API
---
`ScalingLimits`, `NormGroup`, `limits_from_mapping`
    Validated, frozen ν_m and a_m, with issue 8's options (asymmetric box, deceleration limit,
    deadband, norm groups, named axes).
`scale_saturation`, `scale_method_one`, `scale_method_two`, `scale_method_two_qp`, `scale_law`
    Pure laws ``law(nubar_c, nubar_s_prev, limits, dt) -> ScalingStep`` on rows or batches.
`VelocityScaler`
    The stateful block: ``reset(t0, nubar_s0)``, ``step(t, nubar_c)`` with absolute time, ``run``.
`ScalingStep`
    The immutable record of a step: ``nu_s``, ``s_v``, ``s_a``, masks of active limits, ``dt``,
    ``held``, ``faults``.
`register_law`, `get_law`, `canonical_method`, `law_names`, `Law`, `LawBlock`
    The registry (`velscale.scaling.registry`): a law is a value, found by name or alias.
`scale_jerk`, `JerkLimits`
    The jerk-limited law "I-jerk" (issue 11, not in the paper; `velscale.scaling.jerk`).

The maths of each law exists once, as a compiled kernel (`velscale.scaling._kernels`); this package
imports nothing from the rest of velscale except errors and validation.
"""

from velscale.scaling.laws import scale_law, scale_method_one, scale_method_two, scale_saturation
from velscale.scaling.limits import NormGroup, ScalingLimits, limits_from_mapping
from velscale.scaling.qp import scale_method_two_qp
from velscale.scaling.registry import (
    Law,
    LawBlock,
    canonical_method,
    get_law,
    law_names,
    register_law,
)
from velscale.scaling.scaler import VelocityScaler
from velscale.scaling.step import ScalingStep

from velscale.scaling.jerk import JerkLimits, scale_jerk  # isort: skip (after ScalingLimits)

__all__ = [
    "JerkLimits",
    "Law",
    "LawBlock",
    "NormGroup",
    "ScalingLimits",
    "ScalingStep",
    "VelocityScaler",
    "canonical_method",
    "get_law",
    "law_names",
    "limits_from_mapping",
    "register_law",
    "scale_jerk",
    "scale_law",
    "scale_method_one",
    "scale_method_two",
    "scale_method_two_qp",
    "scale_saturation",
]
