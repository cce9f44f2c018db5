"""Method II posed to a real QP solver (DAQP, optional extra ``qp``): the oracle and the general form.

The closed form in `scale_method_two` is exact; this module states the same problem the way a
solver sees it, so that it can be checked independently and extended later (weights, couplings):

    minimise   ½ xᵀ x − ν̄*_cᵀ x                      (= ½‖x − ν̄*_c‖² + const, eq. 21 corrected)
    subject to −ν_m ≤ x ≤ ν_m                          (D_ν, eq. 9; simple bounds)
               ν̄_s(t−τ_s) − ν̃ ≤ I x ≤ ν̄_s(t−τ_s) + ν̃  (the rate box, eq. 12 and 22 corrected)

with ν̄*_c = s_v ν̄_c (eq. 14-15) and ν̃ = a_m τ_s (eq. 13). The prescale is computed here with NumPy,
not with the compiled kernel, so the oracle shares no code with the law it checks.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from velscale._validate import finite_array
from velscale.errors import MissingExtraError, ValidationError, VelscaleError
from velscale.scaling import _kernels as K
from velscale.scaling.laws import _as_dt, _check_limits, _dt_error, _expand, _vector
from velscale.scaling.limits import AXES, VELOCITY_UNITS, ScalingLimits
from velscale.scaling.step import ScalingStep

__all__ = ["scale_method_two_qp"]

_EYE4 = np.eye(4)


def _daqp() -> Any:
    try:
        import daqp
    except ImportError as exc:
        raise MissingExtraError(
            "scale_method_two_qp needs the DAQP solver, which is not installed; install the 'qp' "
            "extra: pip install 'velscale[qp]'"
        ) from exc
    return daqp


def _solve_row(
    daqp: Any, c: Any, prev: Any, limits: ScalingLimits, dt: float, k: int
) -> tuple[Any, float, int, int]:
    """One QP: (x, s_v, amp_mask, rate_mask); `k` names the row in an error."""
    m = limits.nu_max
    ratio = np.abs(c) / m
    s_v = 1.0 / max(1.0, float(ratio.max()))  # eq. (14)
    target = s_v * c  # eq. (15)
    width = limits.a_max * dt  # eq. (13)
    upper = np.concatenate([m, prev + width])  # simple bounds (D_ν), then I x ≤ prev + ν̃
    lower = np.concatenate([-m, prev - width])
    x, _fval, flag, info = daqp.solve(_EYE4, -target, _EYE4, upper, lower)
    if flag != 1:
        raise VelscaleError(f"DAQP did not solve the method-II QP of row {k} (exitflag {flag})")
    amp = int(np.packbits(ratio > 1.0, bitorder="little")[0])
    rate = int(np.packbits(np.asarray(info["lam"])[4:] != 0.0, bitorder="little")[0])
    return np.asarray(x, dtype=np.float64), s_v, amp, rate


def scale_method_two_qp(
    nubar_c: Any, nubar_s_prev: Any, limits: ScalingLimits, dt: Any
) -> ScalingStep:
    """Method II (eq. 20-22, corrected in spec §5.3) solved as a QP by DAQP, one solve per row.

    Same signature, validation and result as `scale_method_two` (which it must match to round-off);
    slower by two orders of magnitude, so meant for checking and as a base for variants.

    Parameters
    ----------
    nubar_c : array_like, shape (..., 4) or (..., 6)
        Commanded velocity ν̄_c(t), [m/s, rad/s].
    nubar_s_prev : array_like, shape (..., 4) or (..., 6)
        Previous scaled output ν̄_s(t − τ_s), inside D_ν, [m/s, rad/s].
    limits : ScalingLimits
        ν_m and a_m.
    dt : float or array_like, shape (...)
        Interval τ_s(t) > 0, s.

    Returns
    -------
    ScalingStep
        ``nu_s`` (the solver's x), ``s_v``, ``s_a = 1``, ``amp_mask``, and ``rate_mask`` from the
        non-zero multipliers of the rate constraints.

    Raises
    ------
    velscale.errors.MissingExtraError
        DAQP is not installed (extra ``qp``).
    velscale.errors.ValidationError
        Bad input, as for `scale_method_two`.
    velscale.errors.VelscaleError
        The solver did not report an optimal solution.
    """
    daqp = _daqp()
    if (
        type(nubar_c) is np.ndarray
        and type(nubar_s_prev) is np.ndarray
        and type(dt) is float
        and type(limits) is ScalingLimits
        and nubar_c.shape == (4,)
        and nubar_s_prev.shape == (4,)
        and nubar_c.dtype == np.float64
        and nubar_s_prev.dtype == np.float64
        and K.check_row(K.METHOD_TWO, nubar_c, nubar_s_prev, limits.nu_max, limits.a_max, dt) == 0
    ):
        # one row, valid (checked by the compiled validator, not by the law): skip broadcasting
        x, s_v, amp, rate = _solve_row(daqp, nubar_c, nubar_s_prev, limits, dt, 0)
        return ScalingStep(x, s_v, 1.0, amp, rate, dt, False, 0)
    limits = _check_limits(limits)
    c, six = _vector("nubar_c", nubar_c)
    p, _ = _vector("nubar_s_prev", nubar_s_prev)
    finite_array("nubar_c", c)
    finite_array("nubar_s_prev", p)
    d = _as_dt(dt)
    if not (np.isfinite(d).all() and (d > 0).all()):
        raise _dt_error(d)
    try:
        shape = np.broadcast_shapes(c.shape[:-1], p.shape[:-1], d.shape)
    except ValueError:
        raise ValidationError(
            f"cannot broadcast nubar_c {c.shape[:-1]}, nubar_s_prev {p.shape[:-1]} and dt "
            f"{d.shape} to one batch shape"
        ) from None
    m = limits.nu_max
    outside = np.abs(p) > m
    if outside.any():
        idx = tuple(int(i) for i in np.argwhere(outside)[0])
        i = idx[-1]
        raise ValidationError(
            f"nubar_s_prev[{', '.join(map(str, idx))}] = {float(p[idx])!r} must lie in the "
            f"amplitude box [-{float(m[i])!r}, {float(m[i])!r}] ({AXES[i]}, {VELOCITY_UNITS[i]}; eq. 9)"
        )
    cb = np.broadcast_to(c, (*shape, 4)).reshape(-1, 4)
    pb = np.broadcast_to(p, (*shape, 4)).reshape(-1, 4)
    db = np.broadcast_to(d, shape).reshape(-1)
    n = cb.shape[0]
    out = np.empty((n, 4))
    s_v_b = np.empty(n)
    amp_b = np.zeros(n, dtype=np.uint8)
    rate_b = np.zeros(n, dtype=np.uint8)
    for k in range(n):
        out[k], s_v_b[k], amp_b[k], rate_b[k] = _solve_row(
            daqp, cb[k], pb[k], limits, float(db[k]), k
        )
    nu_s = out.reshape((*shape, 4))
    if six:
        nu_s = _expand(nu_s)
    if shape == ():
        return ScalingStep(
            nu_s, float(s_v_b[0]), 1.0, int(amp_b[0]), int(rate_b[0]), float(d), False, 0
        )
    return ScalingStep(
        nu_s,
        s_v_b.reshape(shape),
        np.ones(shape),
        amp_b.reshape(shape),
        rate_b.reshape(shape),
        np.broadcast_to(d, shape).copy(),
        False,
        0,
    )
