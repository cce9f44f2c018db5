"""Method II posed to a real QP solver (DAQP, optional extra ``qp``): the oracle and the general form.

The closed form in `scale_method_two` is exact; this module states the same problem the way a
solver sees it, so that it can be checked independently and extended later (weights, couplings):

    minimise   ½ xᵀ x − ν̄*_cᵀ x                      (= ½‖x − ν̄*_c‖² + const, eq. 21 corrected)
    subject to −ν_m ≤ x ≤ ν_m                          (D_ν, eq. 9; simple bounds)
               ν̄_s(t−τ_s) − ν̃ ≤ I x ≤ ν̄_s(t−τ_s) + ν̃  (the rate box, eq. 12 and 22 corrected)

with ν̄*_c = s_v ν̄_c (eq. 14-15) and ν̃ = a_m τ_s (eq. 13). The prescale and the bounds are formed here
(`_row_problem`), not by the law's kernel, so the oracle shares no maths with the law it checks.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from velscale._jit import njit
from velscale._validate import FloatArray
from velscale.errors import MissingExtraError, ValidationError, VelscaleError
from velscale.scaling import _entries as E
from velscale.scaling import _kernels as K
from velscale.scaling._axes import expand
from velscale.scaling.laws import prepare
from velscale.scaling.limits import ScalingLimits
from velscale.scaling.registry import get_law
from velscale.scaling.step import ScalingStep

__all__ = ["scale_method_two_qp"]

_F64 = np.dtype(np.float64)
_EYES: dict[int, Any] = {}  # the identity (cost and constraint matrix) per number of axes


def _daqp() -> Any:
    try:
        import daqp
    except ImportError as exc:
        raise MissingExtraError(
            "scale_method_two_qp needs the DAQP solver, which is not installed; install the 'qp' "
            "extra: pip install 'velscale[qp]'"
        ) from exc
    return daqp


@njit
def _row_problem(
    c: FloatArray,
    prev: FloatArray,
    m: FloatArray,
    a: FloatArray,
    dt: float,
    target: FloatArray,
    upper: FloatArray,
    lower: FloatArray,
) -> tuple[float, int]:
    """The QP data of one row, written into `target`, `upper`, `lower`: returns (s_v, amp).

    Not the law's kernel: s_v = 1/max(1, max_i |c_i|/m_i) (eq. 14), the linear term −s_v c of the
    cost (eq. 15), ν̃ = dt a (eq. 13), the bounds [m; prev + ν̃] and [−m; prev − ν̃] (simple bounds
    D_ν, then the rate rows I x); amp from |c_i| > m_i, as the law's mask.
    """
    n = c.shape[0]
    r = 1.0
    amp = 0
    for i in range(n):
        r = max(r, abs(c[i]) / m[i])
        amp |= (abs(c[i]) > m[i]) << i
    s_v = 1.0 / r
    for i in range(n):
        target[i] = -(s_v * c[i])
        w = dt * a[i]
        upper[i], lower[i] = m[i], -m[i]
        upper[n + i], lower[n + i] = prev[i] + w, prev[i] - w
    return s_v, amp


@njit
def _rate_mask(lam: FloatArray, n: int) -> int:
    """Bit i set where the multiplier of the rate row i (after the n simple bounds) is non-zero."""
    rate = 0
    for i in range(n):
        rate |= (lam[n + i] != 0.0) << i
    return rate


def _solve(
    daqp: Any, c: Any, prev: Any, limits: ScalingLimits, dt: float, k: int = 0
) -> tuple[Any, float, int, int]:
    """One valid row's QP solved by DAQP: (x, s_v, amp, rate); rate from the solver's multipliers."""
    n = c.shape[0]
    target, upper, lower = np.empty(n), np.empty(2 * n), np.empty(2 * n)
    s_v, amp = _row_problem(c, prev, limits.nu_max, limits.a_max, dt, target, upper, lower)
    eye = _EYES.get(n)
    if eye is None:
        eye = _EYES[n] = np.eye(n)
    x, _fval, flag, info = daqp.solve(eye, target, eye, upper, lower)
    if flag != 1:
        raise VelscaleError(f"DAQP did not solve the method-II QP of row {k} (exitflag {flag})")
    return x, s_v, amp, _rate_mask(info["lam"], n)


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
    if isinstance(limits, ScalingLimits) and (limits.groups or limits.custom):
        raise ValidationError(
            "scale_method_two_qp solves the paper's QP on [u, p, q, r] (a box and one rate bound "
            "per axis); limits with named axes or norm groups (balls: not a QP) need "
            "scale_method_two, the exact projection"
        )
    if (  # one float64 row: straight to the solver (benchmarks/bench_fast_paths.py)
        type(nubar_c) is np.ndarray
        and type(nubar_s_prev) is np.ndarray
        and type(dt) is float
        and type(limits) is ScalingLimits
        and nubar_c.dtype is _F64
        and nubar_s_prev.dtype is _F64
        and nubar_c.shape == nubar_s_prev.shape == limits.nu_max.shape
        and not E.check_row(K.MEMORY, nubar_c, nubar_s_prev, limits.packed, dt)
    ):
        x, s_v, amp, rate = _solve(daqp, nubar_c, nubar_s_prev, limits, dt)
        return ScalingStep(x, s_v, 1.0, amp, rate, dt, False, 0)
    b = prepare(get_law("II"), nubar_c, nubar_s_prev, limits, dt)
    _, c, p, d = b.flat()
    # the laws' own validation (finite, prev inside D_ν, the dt rule), without their maths
    k, st = E.check_batch(K.MEMORY, c, p, b.limits.kernel, d)
    if st:
        raise b.error(st, k)
    rows = [_solve(daqp, c[k], p[k], b.limits, float(d[k]), k) for k in range(c.shape[0])]
    x = np.array([r[0] for r in rows]).reshape((*b.shape, 4))
    kinds = ((1, np.float64), (2, np.uint8), (3, np.uint8))  # s_v, amp, rate
    diag: list[Any] = [np.array([r[j] for r in rows], kind).reshape(b.shape) for j, kind in kinds]
    s_a: Any = np.ones(b.shape)
    if b.shape == ():
        diag, s_a = [float(diag[0]), int(diag[1]), int(diag[2])], 1.0
    s_v, amp, rate = diag
    return ScalingStep(expand(x, b.six[0]), s_v, s_a, amp, rate, b.dt_out(), False, 0)
