"""Flight logs through the scaling block: "what would these limits have done to my flight?".

`velscale.logs.files` reads CSV, Parquet (pyarrow), PX4 ULog (pyulog), ArduPilot DataFlash and MAVLink
tlog (pymavlink) into a `LogStream` and writes scaled streams; `velscale.logs.whatif` runs the block
over an irregular log and computes the per-axis report; `velscale.logs.block` is the one seam to the
scaling block (limits from TOML, named axes, braking). The readers need the optional extras
``velscale[logs]`` / ``velscale[mavlink]``; a missing one raises `velscale.errors.MissingExtraError`.
"""

from velscale.logs.block import BlockSpec, load_block_toml, make_block
from velscale.logs.files import LogStream, read_log
from velscale.logs.output import write_stream
from velscale.logs.whatif import WhatIf, axis_report, run_whatif

__all__ = [
    "BlockSpec",
    "LogStream",
    "WhatIf",
    "axis_report",
    "load_block_toml",
    "make_block",
    "read_log",
    "run_whatif",
    "write_stream",
]
