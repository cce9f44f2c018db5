"""The cascade's controllers: VFO kinematic loop (spec §4), ESO and error-based ADR (spec §6), and the
cascade with the velocity-scaling block between them (paper Fig. 2, spec §3).

Every block has ``reset(t0, ...)`` and ``step(t, ...)`` with absolute time and returns a new frozen
record. The laws are compiled kernels in `velscale.control._kernels` reading named records
(`velscale.control._records`); `CascadeController.kernel_record` hands the simulator the record that
``cascade_step`` advances from its own compiled loop. `cascade_sample` composes the public blocks the
same way (the readable reference path)::

    from velscale.control import CascadeController
    from velscale.vehicle import SIM
    ctrl = CascadeController(SIM, method="I", nu_max=1.0, a_max=1.0)
    ctrl.reset(0.0, eta0)
    out = ctrl.step(t, eta_meas, p_d, dp_d, ddp_d)   # out.tau, out.nubar_s, ...
"""

from velscale.control.adr import ADRController, ADRStep, StateFeedbackADR
from velscale.control.cascade import (
    CascadeBuffers,
    CascadeController,
    CascadeStep,
    Scaler,
    method_code,
)
from velscale.control.composition import (
    CascadeBlocks,
    FunctionScaler,
    ScalingBlock,
    cascade_sample,
    start_memory,
)
from velscale.control.eso import ESOStep, ExtendedStateObserver
from velscale.control.gains import (
    ADR_AIRSHIP,
    ADR_SIM,
    VFO_AIRSHIP,
    VFO_SIM,
    ADRGains,
    VFOGains,
)
from velscale.control.vfo import VFOController, VFOStep

__all__ = [
    "ADR_AIRSHIP",
    "ADR_SIM",
    "VFO_AIRSHIP",
    "VFO_SIM",
    "ADRController",
    "ADRGains",
    "ADRStep",
    "CascadeBlocks",
    "CascadeBuffers",
    "CascadeController",
    "CascadeStep",
    "ESOStep",
    "ExtendedStateObserver",
    "FunctionScaler",
    "Scaler",
    "ScalingBlock",
    "StateFeedbackADR",
    "VFOController",
    "VFOGains",
    "VFOStep",
    "cascade_sample",
    "method_code",
    "start_memory",
]
