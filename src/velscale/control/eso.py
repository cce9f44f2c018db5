"""Extended state observer (ESO): n decoupled Luenberger observers, forward Euler (spec §6).

Third order (the output-feedback ADR): for each component i the plant ÿ_i = −b_i + F_i (b known, F
the total disturbance) is observed with all poles at −ω_o (bandwidth tuning, src:S2, S3):

    e = y − ẑ₁;  ẑ₁ += dt(ẑ₂ + 3ω_o e);  ẑ₂ += dt(ẑ₃ − b + 3ω_o² e);  ẑ₃ += dt ω_o³ e      (spec §6)

Second order (the state-feedback ADR, spec §6 end): ẏ_i = −b_i + F_i with gains 2ω_o, ω_o².

Forward Euler is stable for ω_o dt < 2 (an error here, for the nominal `dt` and for every measured
interval); ω_o dt ≤ 0.35 is recommended (a warning, for the nominal `dt` at construction only: a
jittered interval above it now and then is accepted silently).
The update from t_k to t_{k+1} uses the data of sample k (y_k, b_k), i.e. it is done at the next sample,
once the interval t_{k+1} − t_k is known (spec §3 step 7): ẑ(t_k) is a one-step prediction from the
samples up to t_{k−1}. The law is `velscale.control._kernels.eso_update` / `eso2_update`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from velscale._validate import FloatArray, finite_scalar
from velscale.control import _kernels as K
from velscale.control._common import check_eso_dt, check_time, positive_int, vec
from velscale.errors import ValidationError


@dataclass(frozen=True, slots=True, eq=False)
class ESOStep:
    """One observer sample (a new record; `z` read-only).

    Attributes
    ----------
    t : float
        Sample time, s.
    dt : float
        Interval of the update just done, s (0 at the first sample).
    z : numpy.ndarray, shape (order, n)
        ẑ₁ ≈ y, ẑ₂ ≈ ẏ (order 3) or F (order 2), ẑ₃ ≈ F (order 3), at `t`.
    """

    t: float
    dt: float
    z: FloatArray


class ExtendedStateObserver:
    """n decoupled linear ESOs of order 3 (default) or 2, forward Euler [spec §6]; see module docstring.

    Parameters
    ----------
    omega_o : float
        Observer bandwidth ω_o, rad/s (all poles at −ω_o).
    dt : float
        Nominal sampling period τ_s, s; ω_o τ_s ≥ 2 is an error, > 0.35 a warning. A measured interval
        in `step` is checked against 2 only (an error).
    order : {3, 2}
        Observer order.
    n : int
        Number of decoupled channels (6 for a rigid body); an integer ≥ 1 (bools, nan and
        non-integral values are a `ValidationError`).
    """

    __slots__ = ("_b", "_t0", "_t_done", "_y", "_z", "dt", "n", "omega_o", "order")

    def __init__(self, omega_o: float, dt: float, *, order: int = 3, n: int = 6) -> None:
        self.omega_o = finite_scalar("omega_o", omega_o, unit="rad/s", positive=True)
        self.dt = finite_scalar("dt", dt, unit="s", positive=True)
        if isinstance(order, bool | np.bool_) or order not in (2, 3):
            raise ValidationError(f"order = {order!r} must be 2 or 3")
        self.order = int(order)
        self.n = positive_int("n", n)
        check_eso_dt(self.omega_o, self.dt, where="ExtendedStateObserver")
        self._z = np.zeros((self.order, self.n))
        self._y = np.zeros(self.n)
        self._b = np.zeros(self.n)
        self._t0 = 0.0
        self._t_done = -math.inf
        self.reset(0.0)

    def reset(self, t0: float = 0.0, y0: Any = None) -> None:
        """Restart at `t0` s with ẑ = 0 (ẑ₁ = y0 when given); the stored sample is (y0 or 0, b = 0)."""
        self._t0 = check_time("t0", t0, -math.inf, allow_equal=True)
        self._t_done = -math.inf
        self._z[:] = 0.0
        self._b[:] = 0.0
        self._y[:] = 0.0
        if y0 is not None:
            y = vec("y0", y0, self.n, "")
            self._z[0] = y
            self._y[:] = y

    @property
    def z(self) -> FloatArray:
        """A copy of the current state ẑ, shape (order, n)."""
        return self._z.copy()

    def step(self, t: float, y: Any, b: Any = None) -> ESOStep:
        """Advance to `t` with the previous sample's (y, b), then store this sample's (y, b).

        Parameters
        ----------
        t : float
            Sample time, s (≥ t0 at the first call, then strictly increasing).
        y : array_like, shape (n,)
            Measured output at `t`.
        b : array_like, shape (n,), optional
            Known input term at `t` (ÿ = −b + F, or ẏ = −b + F for order 2); default 0.

        Returns
        -------
        ESOStep
            ẑ at `t` (predicted from the samples before `t`).
        """
        t_last = self._t_done if self._t_done > -math.inf else self._t0
        t = check_time("t", t, t_last, allow_equal=self._t_done == -math.inf)
        yv = vec("y", y, self.n, "")
        bv = np.zeros(self.n) if b is None else vec("b", b, self.n, "")
        dt = t - t_last
        if dt > 0.0:
            if self.omega_o * dt >= 2.0:
                check_eso_dt(self.omega_o, dt, where="ExtendedStateObserver.step")
            if self.order == 3:
                K.eso_update(self._y, self._b, self.omega_o, dt, self._z)
            else:
                K.eso2_update(self._y, self._b, self.omega_o, dt, self._z)
        self._y[:] = yv
        self._b[:] = bv
        self._t_done = t
        z = self._z.copy()
        z.setflags(write=False)
        return ESOStep(t, dt, z)
