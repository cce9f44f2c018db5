"""``velscale experiment --compare``: each scaling law against method I (issue 11).

J_p (eq. 29) and the high-frequency content of τ and of the commanded rates a_s = Δν̄_s/τ_s, from the
runs' logs; pure functions of `velscale.sim.SimResult` records (no files, no clocks).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["TAU_ACTUATED", "compare_to_method_one", "format_comparison", "start_memory"]

#: The actuated axes of τ on the airship (surge X, moments M, N; no sway force, roll passive).
TAU_ACTUATED = (0, 4, 5)


def _hf_rms(t: Any, x: Any, window: float) -> Any:
    """RMS per column of x minus its centred moving average over `window` s (the definition of
    `velscale.analysis.experiment_summary`'s ``hf_rms_tau``)."""
    from velscale.analysis import moving_average

    n = max(round(window / float(np.median(np.diff(t)))), 1)
    return np.sqrt(np.mean((x - moving_average(x, n)) ** 2, axis=0))


def compare_to_method_one(
    results: dict[str, Any], memories: dict[str, Any], hf_window: float = 0.5
) -> dict[str, Any]:
    """Each law of `results` against method I over [T_start, t_end] (issue 11).

    Per law: J_p (eq. 29); the high-frequency RMS of τ on the actuated axes X, M, N and of the
    commanded rates a_s,k = (ν̄_s,k − ν̄_s,k−1)/τ_s,k (the first from the scaler's memory at T_start,
    ``memories[name]``, `start_memory`) on u, p, q, r; HF = the signal minus its centred moving average over
    `hf_window` s, as ``hf_rms_tau`` of `velscale.analysis.experiment_summary`. Ratios to method I
    are per axis and their mean. Empty without a method-I run.
    """
    if "I" not in results:
        return {}
    rows: dict[str, Any] = {}
    for name, r in results.items():
        sc = r.scenario
        k0 = int(np.argmax(r.t >= sc.t_start))
        t = r.t[k0:]
        prev = np.vstack([memories[name], r.nubar_s[k0:-1]])
        rate = (r.nubar_s[k0:] - prev) / r.dt[k0:, None]
        rows[name] = {
            "J_p": r.metrics(sc.t_start, float(r.t[-1])).J_p,
            "hf_rms_tau": _hf_rms(t, r.tau[k0:][:, TAU_ACTUATED], hf_window).tolist(),
            "hf_rms_rate": _hf_rms(t, rate, hf_window).tolist(),
        }
    base = rows["I"]
    for row in rows.values():
        row["J_p_ratio"] = row["J_p"] / base["J_p"]
        for key in ("hf_rms_tau", "hf_rms_rate"):
            ratios = np.divide(row[key], base[key])
            row[key + "_ratio"] = ratios.tolist()
            row[key + "_ratio_mean"] = float(np.mean(ratios))
    return {"hf_window_s": hf_window, "tau_axes": ["X", "M", "N"], "laws": rows}


def format_comparison(comparison: dict[str, Any]) -> str:
    """A markdown table of `compare_to_method_one`."""
    lines = [
        f"Against method I (HF = residual of a {comparison['hf_window_s']:g}-s moving average, RMS "
        "over [T_start, t_end])",
        "| method | J_p [m] | J_p / I | HF RMS τ X, M, N | HF τ / I (mean) | "
        "HF RMS a_s u, p, q, r | HF a_s / I (mean) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in comparison["laws"].items():
        tau = ", ".join(f"{v:.3g}" for v in r["hf_rms_tau"])
        rate = ", ".join(f"{v:.3g}" for v in r["hf_rms_rate"])
        lines.append(
            f"| {name} | {r['J_p']:.4f} | {r['J_p_ratio']:.3f} | {tau} | "
            f"{r['hf_rms_tau_ratio_mean']:.3f} | {rate} | {r['hf_rms_rate_ratio_mean']:.3f} |"
        )
    return "\n".join(lines)


def start_memory(result: Any) -> Any:
    """The scaler's previous output at the first active sample of `result` (spec §3).

    clip(ν̂ reduced, D_ν) for a bumpless start of a method with memory (I, II, I-jerk); otherwise 0
    (a zero start, or saturation / none, whose last applied command before T_start was 0).
    """
    from velscale.control.composition import start_memory as bumpless_memory
    from velscale.scaling import get_law

    sc = result.scenario
    active = np.flatnonzero(result.t >= sc.t_start)
    if not (sc.bumpless and get_law(sc.method).memory) or active.size == 0:
        return np.zeros(4)
    return bumpless_memory(result.nu_hat[active[0]], sc.limits.nu_max, True)
