r"""The velocity-scaling block (Łakomy & Michałek, §2.2-3, eq. 9-22): limits, laws, stateful block.

Theory
------
The kinematic controller commands ν̄_c = [u_c, p_c, q_c, r_c] (eq. 6-8). The block must return a
scaled ν̄_s that respects, on each reduced axis i,

* the amplitude limit |ν_is| ≤ ν_im (eq. 9), i.e. ν̄_s ∈ D_ν = ×_i [−ν_im, ν_im];
* the rate limit |dν_is/dt| ≤ a_im (eq. 10), which over one sampling interval τ_s becomes
  |ν_is(t) − ν_is(t − τ_s)| ≤ ν̃_i = a_im τ_s (eq. 12-13), i.e. ν̄_s(t) − ν̄_s(t − τ_s) ∈ D_a.

Both methods first prescale ν̄*_c = s_v ν̄_c ∈ D_ν with one factor s_v (eq. 14-15). **Method I**
then shrinks the whole change Δ* = ν̄*_c − ν̄_s(t − τ_s) by one factor s_a until it fits in D_a
(eq. 16-19): the direction of the step is kept. **Method II** takes the point of D_ν ∩ (ν̄_s(t − τ_s)
+ D_a) nearest to ν̄*_c (eq. 20-22, read as corrected in the project's controller spec §5.3); that QP
has the closed-form solution of a per-axis clip (proof in `scale_method_two`). **Saturation** clips
each axis to D_ν and ignores the rate (the paper's baseline).

API
---
`ScalingLimits`, `NormGroup`
    Validated, frozen ν_m and a_m; with issue 8's options (asymmetric box, deceleration limit,
    deadband), norm groups (balls on sets of axes) and any named axes (``axes=``, n entries).
`scale_saturation`, `scale_method_one`, `scale_method_two`, `scale_method_two_qp`
    Pure laws ``law(nubar_c, nubar_s_prev, limits, dt) -> ScalingStep``; batches of shape (..., 4).
`VelocityScaler`
    The stateful block: ``reset(t0, nubar_s0)``, ``step(t, nubar_c)`` with absolute time, ``run``.
`ScalingStep`
    The immutable record of a step: ``nu_s`` and the diagnostics ``s_v``, ``s_a``, masks of active
    limits, ``dt``, ``held``, ``faults``.
`register_law`, `get_law`, `canonical_method`, `law_names`, `scale_law`
    The registry of laws (`velscale.scaling.registry`): a law is a value, found by its name or an
    alias ("I", "ii", "2", "sat", "jerk", ...); `register_law` adds one, which every caller then
    accepts.
`scale_jerk`, `JerkLimits`
    The jerk-limited law "I-jerk" (issue 11, `velscale.scaling.jerk`; not in the paper): method I's
    direction with |a_is(t) − a_is(t − τ_s)| ≤ j_im τ_s; memory (ν̄_s, a_s). In the block:
    ``VelocityScaler(ScalingLimits(..., j_max=...), "I-jerk")``.

The maths of each law exists once, as a compiled kernel in `velscale.scaling._kernels`; everything
here calls it. This package imports nothing from the rest of velscale except errors and validation.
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
