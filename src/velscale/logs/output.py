"""Writing a scaled stream: CSV (pyarrow's writer) or Parquet, atomically (`velscale.io`).

`write_stream` is the one writer of `velscale scale`'s output. Formatting the floats (shortest
round-trip text) is most of a CSV write; it runs in one thread: formatting blocks of rows in two
threads cost 17 % more CPU and 50 MB more memory for no gain in wall time on a loaded 2-core machine
(10⁶ rows, measured side by side).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.io import atomic_path, is_stdout
from velscale.logs._extras import require


def _written_in_place(path: Path) -> bool:
    """True for ``-`` (stdout) and an existing FIFO or character device: a stream, not a file."""
    if is_stdout(path):
        return True
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return stat.S_ISFIFO(mode) or stat.S_ISCHR(mode)


def write_stream(path: Path, columns: dict[str, FloatArray]) -> Path:
    """Write named columns as CSV (pyarrow, shortest round-trip floats) or Parquet, atomically.

    The format follows the suffix: ``.csv`` (or none) or ``.parquet``/``.pq``; standard output
    (``-``), a FIFO or a character device (written in place, see `velscale.io`) get CSV whatever
    their name.
    """
    pa = require("pyarrow", "logs", "writing a scaled log")
    suffix = path.suffix.lower()
    table = pa.table({k: pa.array(v) for k, v in columns.items()})
    if suffix in (".parquet", ".pq"):
        pq = require("pyarrow.parquet", "logs", "writing a Parquet log")
        with atomic_path(path) as tmp:
            pq.write_table(table, tmp)
        return path
    if suffix not in (".csv", ".txt", "") and not _written_in_place(path):
        raise ValidationError(f"{path}: output suffix {suffix!r} must be .csv or .parquet")
    pcsv = require("pyarrow.csv", "logs", "writing a CSV log")
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write((",".join(columns) + "\n").encode("utf-8"))
        pcsv.write_csv(table, fh, pcsv.WriteOptions(include_header=False, quoting_style="needed"))
    return path
