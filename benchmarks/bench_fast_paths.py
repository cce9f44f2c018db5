"""What each type-identity fast path buys (issue 7 item 5): the same call with and without it.

A fast path tests ``type(x) is np.ndarray`` (and float64, the shape, ``type(dt) is float``) and goes
straight to one compiled call; anything else takes the general path, which converts and validates
first. Each pair below makes the same call on the same seeded float64 rows twice, interleaved in
rounds in one process (`bench_scaling.timed_interleaved`):

- *fast*: the arrays as they are (the fast path is taken);
- *without*: the same arrays as a view of a trivial ndarray subclass (`Plain`), which every
  ``type(x) is np.ndarray`` test rejects, so the call takes the path it would take if the fast
  path were deleted. The general path's conversion of the view to a base-class array (≈0.1 µs)
  is the only work it does that the code without the fast path would not;

and prints the medians and without / fast. The fast paths measured, by file:

- `velscale.scaling.laws.scale_law` (``scale_method_one``; file of helper "size");
- `velscale.scaling.qp.scale_method_two_qp`, one row (needs DAQP, extra ``qp``);
- `velscale.scaling.jerk.scale_jerk`, one row;
- `velscale.scaling.scaler.VelocityScaler.step` for method I, layer by layer: the C step against
  Numba's typed dispatch of the same compiled step (the C step switched off on the instance), that
  against ``_scaler_general._step_block``'s shortcut (both off), and that shortcut against the
  general path; the same shortcut for "I-jerk" and ``_step_general``'s for limits of named axes;
- `velscale.control._common.vec` (the per-step check of the controllers' vectors).

A second table feeds the same float64 input to each path and to what it bypasses (`bypassed`). On
2026-12-15 (2 CPUs, load ≈ 6, medians, bypassed / fast): scale_law's one-row path 4.4×, the block's
Numba lean call over its compiled step 1.34× (the path without the C extension), the compiled step
over `_step_general` 1.9× (also for "I-jerk"), the QP's one-row path 4.5×: each path kept pays. The
named-axes duplicate of `_step_block`'s test inside `_step_general` was removed (it bought nothing).

Run: ``.venv/bin/python benchmarks/bench_fast_paths.py [--quick]``.

Recorded (2026-12-15, branch ``rules``, 2 shared CPUs at load average 5.8-6.4, 20000 calls per
contender; medians, µs, fast → without, ratio). Every fast path pays, so all are kept:

======================================================  ==============  =====
call                                                    fast → without  ratio
======================================================  ==============  =====
``laws.scale_law`` (``scale_method_one``)               1.48 → 7.26     4.9
``jerk.scale_jerk``                                     1.98 → 45.96    23.2
``VelocityScaler.step``, I: C step                      0.36 → 0.97     2.7
``VelocityScaler.step``, I: Numba typed dispatch        0.97 → 1.29     1.3
``VelocityScaler.step``, I: ``_step_block``             1.29 → 3.10     2.4
``VelocityScaler.step``, I-jerk: ``_step_block``        1.38 → 3.15     2.3
``VelocityScaler.step``, named axes: ``_step_general``  1.73 → 4.43     2.6
``control._common.vec``                                 0.57 → 1.80     3.2
``qp.scale_method_two_qp``                              7.57 → 44.30    5.9
======================================================  ==============  =====
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import numpy as np

from _base import machine
from bench_scaling import timed_interleaved
from velscale.control._common import vec
from velscale.scaling import ScalingLimits, VelocityScaler, scale_method_one
from velscale.scaling.jerk import JerkLimits, scale_jerk

Case = tuple[Callable[[int], Any], Callable[[], None] | None]


class Plain(np.ndarray):
    """An ndarray subclass with nothing added: the same data, but not ``type(x) is np.ndarray``."""


def _plain(rows: list[np.ndarray]) -> list[np.ndarray]:
    return [r.view(Plain) for r in rows]


def _block_pair(
    make: Callable[[], VelocityScaler],
    t: list[float],
    c: list[np.ndarray],
    off: tuple[str, ...],
    plain: bool = False,
) -> tuple[Case, Case]:
    """(fast, without) cases of ``VelocityScaler.step``: the block's layers `off` switched off on
    both blocks (attributes set to None), and on the second block also the layer measured: the
    next attribute of `LAYERS`, or with `plain` the type test of ``_step_block`` / ``_step_general``
    (the command as a `Plain` view)."""
    fast, without = make(), make()
    for name in off:
        object.__setattr__(fast, name, None)
        object.__setattr__(without, name, None)
    if not plain:
        object.__setattr__(without, LAYERS[len(off)], None)
    cw = _plain(c) if plain else c
    return (
        (lambda k: fast.step(t[k], c[k]), lambda: fast.reset(0.0)),
        (lambda k: without.step(t[k], cw[k]), lambda: without.reset(0.0)),
    )


#: The layers of ``VelocityScaler.step`` for a built-in law, in the order it tries them: the C
#: step, then Numba's typed dispatch of the same compiled step, then ``_step_block``.
LAYERS = ("_cstep", "_fast")


def pairs(n: int) -> dict[str, tuple[Case, Case]]:
    """name -> (fast case, case without the fast path), on the same seeded rows."""
    rng = np.random.default_rng(7)
    lim = ScalingLimits([1.0, 0.5, 0.5, 0.5], [1.0, 2.0, 2.0, 2.0])
    jlim = JerkLimits(nu_max=lim.nu_max, a_max=lim.a_max, j_max=20.0)
    jscaling = ScalingLimits(lim.nu_max, lim.a_max, j_max=20.0)
    named = ScalingLimits([1.0, 0.5, 0.5], [1.0, 2.0, 2.0], axes=("x", "y", "z"))
    c = [np.ascontiguousarray(v) for v in rng.normal(scale=1.2, size=(n, 4)) * lim.nu_max]
    c3 = [np.ascontiguousarray(v[:3]) for v in c]
    prev = [np.ascontiguousarray(v) for v in rng.uniform(-1.0, 1.0, (n, 4)) * lim.nu_max]
    dt = [float(d) for d in rng.uniform(0.008, 0.012, n)]
    t = [float(v) for v in np.cumsum(dt)]
    cp, pp = _plain(c), _plain(prev)
    zero = np.zeros(4)
    zp = zero.view(Plain)
    six = [np.ascontiguousarray(v) for v in rng.normal(size=(n, 6))]
    sixp = _plain(six)
    out: dict[str, tuple[Case, Case]] = {
        "laws.scale_law (scale_method_one)": (
            (lambda k: scale_method_one(c[k], prev[k], lim, dt[k]), None),
            (lambda k: scale_method_one(cp[k], pp[k], lim, dt[k]), None),
        ),
        "jerk.scale_jerk": (
            (lambda k: scale_jerk(c[k], prev[k], zero, jlim, dt[k]), None),
            (lambda k: scale_jerk(cp[k], pp[k], zp, jlim, dt[k]), None),
        ),
        "VelocityScaler.step, I: C step": _block_pair(lambda: VelocityScaler(lim, "I"), t, c, ()),
        "VelocityScaler.step, I: Numba typed dispatch (C step off)": _block_pair(
            lambda: VelocityScaler(lim, "I"), t, c, ("_cstep",)
        ),
        "VelocityScaler.step, I: _step_block (both off)": _block_pair(
            lambda: VelocityScaler(lim, "I"), t, c, LAYERS, plain=True
        ),
        "VelocityScaler.step, I-jerk: _step_block": _block_pair(
            lambda: VelocityScaler(jscaling, "I-jerk"), t, c, LAYERS, plain=True
        ),
        "VelocityScaler.step, named axes: _step_general": _block_pair(
            lambda: VelocityScaler(named, "I"), t, c3, LAYERS, plain=True
        ),
        "control._common.vec": (
            (lambda k: vec("eta", six[k], 6, "m, rad"), None),
            (lambda k: vec("eta", sixp[k], 6, "m, rad"), None),
        ),
    }
    try:
        import daqp  # noqa: F401

        from velscale.scaling import scale_method_two_qp
    except ImportError:
        return out
    out["qp.scale_method_two_qp"] = (
        (lambda k: scale_method_two_qp(c[k], prev[k], lim, dt[k]), None),
        (lambda k: scale_method_two_qp(cp[k], pp[k], lim, dt[k]), None),
    )
    return out


def bypassed(n: int) -> dict[str, tuple[Case, Case]]:
    """name -> (fast path, the same float64 input with that path bypassed): what each path buys.

    Bypassed by calling the function the path skips to with the same arrays (`laws._scale`, the
    block's `_step_general`), by a ``numpy.float64`` dt (not ``type(dt) is float``: the QP's general
    path), or by clearing the block's C and Numba lean calls (``_cstep``, ``_fast``).
    """
    from velscale.scaling import get_law
    from velscale.scaling.laws import _scale

    rng = np.random.default_rng(7)
    lim = ScalingLimits([1.0, 0.5, 0.5, 0.5], [1.0, 2.0, 2.0, 2.0])
    jlim = ScalingLimits(lim.nu_max, lim.a_max, j_max=20.0)
    c = [np.ascontiguousarray(v) for v in rng.normal(scale=1.2, size=(n, 4)) * lim.nu_max]
    prev = [np.ascontiguousarray(v) for v in rng.uniform(-1.0, 1.0, (n, 4)) * lim.nu_max]
    dt = [float(d) for d in rng.uniform(0.008, 0.012, n)]
    t = [float(v) for v in np.cumsum(dt)]
    law = get_law("I")

    def block(limits: ScalingLimits, method: str, c_call: bool = True, lean: bool = True) -> Any:
        b = VelocityScaler(limits, method)
        if not c_call:
            b._cstep = None
        if not lean:
            b._fast = None
        return b

    def stepping(b: Any, call: Any, cmd: list[Any]) -> Case:
        return (lambda k: call(b)(t[k], cmd[k])), (lambda: b.reset(0.0))

    slow = [0.1 * v for v in c]  # within I-jerk's reach

    numba, compiled = block(lim, "I", False), block(lim, "I", False, False)
    compiled2, general = block(lim, "I", False, False), block(lim, "I", False, False)
    jerk, jerk_general = block(jlim, "I-jerk"), block(jlim, "I-jerk")
    out: dict[str, tuple[Case, Case]] = {
        "scale_law one row vs laws._scale": (
            (lambda k: scale_method_one(c[k], prev[k], lim, dt[k]), None),
            (lambda k: _scale(law, c[k], prev[k], lim, dt[k]), None),
        ),
        "step: Numba lean call vs the compiled step (no C)": (
            stepping(numba, lambda b: b.step, c),
            stepping(compiled, lambda b: b.step, c),
        ),
        "step: the compiled step vs _step_general (no C)": (
            stepping(compiled2, lambda b: b.step, c),
            stepping(general, lambda b: b._step_general, c),
        ),
        "I-jerk step vs _step_general": (
            stepping(jerk, lambda b: b.step, slow),
            stepping(jerk_general, lambda b: b._step_general, slow),
        ),
    }
    try:
        import daqp  # noqa: F401

        from velscale.scaling import scale_method_two_qp
    except ImportError:
        return out
    f64 = [np.float64(d) for d in dt]
    out["scale_method_two_qp one row vs its batch path"] = (
        (lambda k: scale_method_two_qp(c[k], prev[k], lim, dt[k]), None),
        (lambda k: scale_method_two_qp(c[k], prev[k], lim, f64[k]), None),
    )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1000 calls per contender (CI smoke)")
    args = ap.parse_args(argv)
    n = 1000 if args.quick else 20_000
    cases: dict[str, Case] = {}
    for name, (fast, without) in pairs(n).items():
        cases[f"{name} (fast)"] = fast
        cases[f"{name} (without)"] = without
    times = timed_interleaved(cases, n, warmup=min(300, n))
    med = {name: float(np.median(v)) for name, v in times.items()}
    print(f"# type-identity fast paths — {machine()}; {n} calls per contender, interleaved\n")
    print("| call | fast path median µs | without it median µs | without / fast |")
    print("|---|---:|---:|---:|")
    for name in pairs(2):
        f, g = med[f"{name} (fast)"], med[f"{name} (without)"]
        print(f"| {name} | {f:.2f} | {g:.2f} | {g / f:.1f} |")
    cases = {}
    for name, (fast, general) in bypassed(n).items():
        cases[f"{name} (fast)"] = fast
        cases[f"{name} (bypassed)"] = general
    times = timed_interleaved(cases, n, warmup=min(300, n))
    med = {name: float(np.median(v)) for name, v in times.items()}
    print("\n## the same float64 input with the fast path bypassed (what the path buys)\n")
    print("| fast path vs bypass | fast median µs | bypassed median µs | bypassed / fast |")
    print("|---|---:|---:|---:|")
    for name in bypassed(2):
        f, g = med[f"{name} (fast)"], med[f"{name} (bypassed)"]
        print(f"| {name} | {f:.2f} | {g:.2f} | {g / f:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
