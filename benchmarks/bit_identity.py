"""Bit-identity of this checkout against a base commit: the same runs, every logged array compared.

Run: ``.venv/bin/python benchmarks/bit_identity.py --base /tmp/base-cascade``
(``git worktree add /tmp/base-cascade 4b737ff`` makes the base checkout).

Each checkout runs the same script in its own process (``PYTHONPATH=<checkout>/src``) and dumps, to an
NPZ, every logged array of: ``simulate`` of the paper run for I, II, saturation and none (50 s), with the
bumpless start (I, II, 20 s), the noisy airship experiment (I, II, saturation) and without noise;
and 400 samples of ``CascadeController.step`` (compiled, and with ``scaler=`` a custom law), with and
without the bumpless start, on a vehicle that sinks while dormant. Prints the arrays that differ
(there must be none) and exits non-zero if any does.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from _base import HERE, add_base_option, base_tree, run_in

DUMP = r"""
import sys, math
import numpy as np
from velscale.sim import simulate, paper_simulation, paper_experiment
from velscale.control import CascadeController
from velscale.vehicle import SIM
from velscale.scaling import ScalingLimits, scale_method_one
out = {}
def put(prefix, r):
    for f in ("t", "eta", "nu", "eta_meas", "nubar_c", "nubar_s", "tau", "nu_hat", "s_v", "s_a", "amp_mask", "rate_mask"):
        out[f"{prefix}.{f}"] = np.asarray(getattr(r, f))
for m in ("I", "II", "saturation", "none"):
    put(f"sim{m}", simulate(paper_simulation(m)))
put("simI_bump", simulate(paper_simulation("I", bumpless=True, t_end=20.0)))
put("simII_heavy_bump", simulate(paper_simulation("II", bumpless=True, t_end=20.0)))
for m in ("I", "II", "saturation"):
    put(f"exp{m}", simulate(paper_experiment(m)))
put("exp_nonoise", simulate(paper_experiment("II", noise=False)))
# the jerk-limited law (issue 11): closed loop, and the pure law on a seeded batch
put("simI-jerk", simulate(paper_simulation("I-jerk")))
put("expI-jerk", simulate(paper_experiment("I-jerk")))
from velscale.scaling.jerk import JerkLimits, scale_jerk
rng = np.random.default_rng(11)
jl = JerkLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=[1.0, 2.0, 2.0, 2.0], j_max=20.0)
js = scale_jerk(rng.normal(scale=1.5, size=(500, 4)), rng.uniform(-0.4, 0.4, (500, 4)), np.zeros(4), jl, 0.01)
for f in ("nu_s", "a_s", "s_v", "s_a", "amp_mask", "rate_mask"):
    out[f"jerk_batch.{f}"] = np.asarray(getattr(js, f))
# Python step path with and without scaler
W = math.pi / 25
def ref(t):
    s, c = math.sin(W*t), math.cos(W*t); s2, c2 = math.sin(2*W*t), math.cos(2*W*t)
    return (np.array([2*c, 4*s, s2]), np.array([-2*W*s, 4*W*c, 2*W*c2]), np.array([-2*W*W*c, -4*W*W*s, -4*W*W*s2]))
lim = ScalingLimits(nu_max=np.ones(4), a_max=np.ones(4))
for tag, kw, bl in (("step", {}, False), ("stepfn", {"scaler": lambda c, p, dt: scale_method_one(c, p, lim, dt)}, False), ("stepbump", {}, True), ("stepfnbump", {"scaler": lambda c, p, dt: scale_method_one(c, p, lim, dt)}, True)):
    heavy = SIM.replace(B_f=0.8 * SIM.W)
    ctrl = CascadeController(heavy, T_start=1.0, bumpless=bl)
    eta = np.array([-1.0, -1.0, -0.5, 0.0, 0.0, 0.3]); nu = np.zeros(6)
    ctrl.reset(0.0, eta)
    rows = []
    for k in range(400):
        t = k * 0.01
        st = ctrl.step(t, eta, *ref(t), **kw)
        rows.append(np.r_[st.tau, st.nubar_s, st.nu_hat, st.s_v, st.s_a, st.amp_mask, st.rate_mask, st.dt])
        eta, nu = heavy.step_rk4(eta, nu, st.tau, 0.01, n_sub=5) if hasattr(heavy, "step_rk4") else (eta, nu)
    out[tag] = np.array(rows)
np.savez(sys.argv[1], **out)
print(len(out), "arrays")
"""


def _differs(x: np.ndarray, y: np.ndarray) -> bool:
    """True unless `x` and `y` have the same shape and the same values (NaN equal to NaN)."""
    return x.shape != y.shape or not np.array_equal(x, y, equal_nan=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_base_option(ap)
    ap.add_argument("--quick", action="store_true", help="CI smoke (allows no --base)")
    args = ap.parse_args()
    base = base_tree(ap, args)
    with tempfile.TemporaryDirectory() as tmp:
        a, b = Path(tmp) / "base.npz", Path(tmp) / "new.npz"
        run_in(base, ["-c", DUMP, str(a)])
        run_in(HERE, ["-c", DUMP, str(b)])
        x, y = np.load(a), np.load(b)
        bad = [k for k in x.files if _differs(x[k], y[k])]
        print(f"{len(x.files)} arrays compared; differing: {bad if bad else 'none'}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
