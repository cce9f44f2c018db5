"""`ScalingStep`, the record one call of a scaling law or one `VelocityScaler.step` returns."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from velscale._validate import FloatArray


def _decode(mask: Any, n: int = 4) -> NDArray[np.bool_]:
    m = np.asarray(mask).astype(np.uint64)
    return ((m[..., None] >> np.arange(n, dtype=np.uint64)) & np.uint64(1)).astype(bool)


def _axes_of(nu_s: Any) -> int:
    """Axes the masks cover: 4 for [u, p, q, r] and its 6-vector form, else the output's length."""
    n = int(np.shape(nu_s)[-1]) if np.ndim(nu_s) else 4
    return 4 if n in (4, 6) else n


class ScalingStep(NamedTuple):
    """Result of one scaling step (or of a batch or a sequence of them): a new, immutable record.

    The arrays inside belong to the caller (never kept or reused); compared by identity, not value.

    Attributes
    ----------
    nu_s : numpy.ndarray, shape (..., 4) or (..., 6)
        Scaled command ν̄_s = [u, p, q, r] (eq. 8), or ν_s = [u, 0, 0, p, q, r] when the command was a
        6-vector [u, v, w, p, q, r]; [m/s, rad/s].
    s_v : float or numpy.ndarray, shape (...)
        Amplitude factor of eq. (14) in (0, 1] (methods I and II; 1.0 for saturation and none).
    s_a : float or numpy.ndarray, shape (...)
        Rate factor of eq. (17) in (0, 1] (method I only; 1.0 otherwise: method II clips each axis).
        For "I-jerk" the planned progress σ' τ_s along Δ* (step (J2) of `velscale.scaling.jerk`),
        ≤ 0 while a rate pointing away is braked.
    amp_mask : int or numpy.ndarray of uint8, shape (...)
        Bit i set when the command violated the amplitude limit (9) on reduced axis i
        (bit 0 = u, 1 = p, 2 = q, 3 = r). See `amp_active`.
    rate_mask : int or numpy.ndarray of uint8, shape (...)
        Bit i set when the rate limit (12) bound reduced axis i. See `rate_active`. For "I-jerk":
        axis i did not reach ν̄*_ic this sample (a rate, jerk or braking bound held it); the rate
        a_s itself is `VelocityScaler.rate_s`.
    dt : float or numpy.ndarray, shape (...)
        Sampling interval τ_s used, s (NaN for a held sample whose time was invalid).
    held : bool or numpy.ndarray of bool, shape (...)
        True when the input was invalid and `VelocityScaler(on_invalid="hold")` returned the last
        valid output instead. Always False for the pure laws.
    faults : int
        Invalid inputs held by the `VelocityScaler` since its last reset (0 for the pure laws).
    timed_out : bool
        True when `VelocityScaler.tick` found no fresh command for `timeout` seconds: the target was
        0 and the output braked at the deceleration limits (always False for `step`).
    """

    nu_s: FloatArray
    s_v: Any
    s_a: Any
    amp_mask: Any
    rate_mask: Any
    dt: Any
    held: Any
    faults: int
    timed_out: bool = False

    @property
    def amp_active(self) -> NDArray[np.bool_]:
        """Per reduced axis [u, p, q, r]: did the amplitude limit (9) act? Shape (..., 4); (..., n)
        for n named axes (n ≠ 6; with 6 named axes decode ``amp_mask`` bits 0-5 directly)."""
        return _decode(self.amp_mask, _axes_of(self.nu_s))

    @property
    def rate_active(self) -> NDArray[np.bool_]:
        """Per reduced axis [u, p, q, r]: did the rate limit (12) act? Shape (..., 4); (..., n) as
        `amp_active`."""
        return _decode(self.rate_mask, _axes_of(self.nu_s))

    @property
    def limited(self) -> Any:
        """True (per sample) when a limit acted (for method "none": was violated), shape (...)."""
        return (
            (np.asarray(self.amp_mask) | np.asarray(self.rate_mask)) != 0
            if np.ndim(self.amp_mask)
            else bool(self.amp_mask | self.rate_mask)
        )

    def __eq__(self, other: object) -> bool:
        return self is other

    def __ne__(self, other: object) -> bool:
        return self is not other

    def __hash__(self) -> int:
        return id(self)
