"""Flight logs through the scaling block: "what would these limits have done to my flight?".

`velscale.logs.files` reads CSV, Parquet (pyarrow), PX4 ULog (pyulog), ArduPilot DataFlash and MAVLink
tlog (pymavlink) into a `LogStream` and writes scaled streams; `velscale.logs.whatif` runs the block
over an irregular log and computes the per-axis report; `velscale.logs.block` is the one seam to the
scaling block (limits from TOML, named axes, braking). The readers need the optional extras
``velscale[logs]`` / ``velscale[mavlink]``; a missing one raises `velscale.errors.MissingExtraError`.

The names below are loaded on first use (PEP 562): importing `velscale.logs.files` does not import the
scaling block (and Numba), so ``velscale scale`` can read a log while the block loads in the background
(`velscale.logs._preload`).
"""

from __future__ import annotations

import importlib
from typing import Any

#: Public name -> module that defines it.
_WHERE = {
    "BlockSpec": "velscale.logs.block",
    "load_block_toml": "velscale.logs.block",
    "make_block": "velscale.logs.block",
    "LogStream": "velscale.logs.files",
    "read_log": "velscale.logs.files",
    "write_stream": "velscale.logs.output",
    "WhatIf": "velscale.logs.whatif",
    "axis_report": "velscale.logs.whatif",
    "run_whatif": "velscale.logs.whatif",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'velscale.logs' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_WHERE})
