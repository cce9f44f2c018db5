"""The exception hierarchy of velscale.

Every error a user can cause derives from `VelscaleError`; bad input is a `ValidationError`, which is
also a `ValueError`, so ``except ValueError`` keeps working. Messages name the field, the index, the
value, the rule and the unit, e.g. ``a_max[2] = -0.4 must be finite and > 0 (rad/s^2)``.
"""

from __future__ import annotations

from typing import Any


class VelscaleError(Exception):
    """Base class of all errors raised by velscale."""


class ValidationError(VelscaleError, ValueError):
    """An input value, shape, time stamp or option is invalid."""


class ConfigError(ValidationError):
    """A scenario or configuration file (TOML) is invalid; the message names the key."""


class MissingExtraError(VelscaleError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""


class SingularityError(VelscaleError, ArithmeticError):
    """The Euler-angle kinematics is (nearly) singular: |θ| reached the guard near ±π/2 (paper Remark 1)."""


class DivergenceError(VelscaleError, ArithmeticError):
    """A simulation produced a non-finite or out-of-domain state.

    Attributes
    ----------
    t : float
        Time of the failure, s.
    partial : object or None
        The result up to the last good sample (a `velscale.sim.SimResult` for simulations).
    """

    def __init__(self, message: str, *, t: float = float("nan"), partial: Any = None) -> None:
        super().__init__(message)
        self.t = t
        self.partial = partial
