"""Bit-identity of `VelocityScaler.step` against another checkout: the same samples, every record.

This checkout's step takes its C call path (`velscale.scaling._cstep`, when built); the other
checkout's its own (e.g. Numba's dispatch at 1344391). Blocks with the paper's limits and with an
asymmetric box, a deceleration limit and a norm group, methods I, II, saturation and none, with
``on_invalid="hold"`` over seeded samples of which about 2 % have a NaN entry and 1 % a time that goes
back; every field of every record is compared bit for bit (arrays by their bytes, floats by their
IEEE bits), and the fault counts.

Run: ``.venv/bin/python benchmarks/step_identity.py --base /tmp/base/src`` (a ``git worktree add
--detach /tmp/base <commit>``); ``--quick``: 1000 samples per block.
"""

from __future__ import annotations

import argparse
import struct
import sys
from typing import Any

import numpy as np

import bench_scaling as B  # beside this script (the script's folder is on sys.path)
from velscale.scaling import ScalingLimits, VelocityScaler
from velscale.scaling import _entries as E


def _bits(record: Any) -> tuple[Any, ...]:
    return tuple(
        v.tobytes() if isinstance(v, np.ndarray) else struct.pack("<d", v) if isinstance(v, float)
        else (type(v), v)
        for v in record
    )  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="src folder of the other checkout")
    parser.add_argument("--quick", action="store_true", help="1000 samples per block")
    args = parser.parse_args(argv)
    other = B.load_other(args.base)
    # one process holds one `velscale.scaling._cstep` (extensions are shared by name): only this
    # checkout binds it; the other takes its Numba call path, which runs the same kernel
    other._entries._C_STEP = None
    n = 1000 if args.quick else 20_000
    rng = np.random.default_rng(3)
    c = rng.normal(scale=1.5, size=(n, 4))
    c[rng.random(n) < 0.02, 2] = np.nan
    t = np.cumsum(rng.choice([0.01, 0.02, 0.004, 0.1], size=n))
    t[rng.random(n) < 0.01] = 0.0
    path = "C extension" if E.c_step() is not None else "Numba dispatch (C extension not in use)"
    print(f"this checkout's step: {path}")
    steps, differ = 0, []
    for name, kw in (("paper", {"nu_max": B.LIMITS.nu_max, "a_max": B.LIMITS.a_max}),
                     ("asym+decel+group", B.RICH_ARGS)):  # fmt: skip
        for method in ("I", "II", "saturation", "none"):
            a = VelocityScaler(ScalingLimits(**kw), method, on_invalid="hold")
            b = other.VelocityScaler(other.ScalingLimits(**kw), method, on_invalid="hold")
            for k in range(n):
                ck = np.ascontiguousarray(c[k])
                if _bits(a.step(float(t[k]), ck)) != _bits(b.step(float(t[k]), ck)):
                    differ.append(f"{name} {method}: sample {k}")
                    break
                steps += 1
            if a.faults != b.faults:
                differ.append(f"{name} {method}: faults {a.faults} != {b.faults}")
    print(f"{steps} steps compared; differing: {', '.join(differ) or 'none'}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
