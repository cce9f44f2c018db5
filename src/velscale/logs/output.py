"""Writing a scaled stream: CSV (pyarrow's writer) or Parquet, atomically (`velscale.io`).

`write_stream` is the one writer of `velscale scale`'s output. Formatting the floats is most of a CSV
write (shortest round-trip text, ≈ 50 ns a value); pyarrow does it outside the GIL, so blocks of rows
are formatted by a few threads and written in order by the caller's thread (`_write_csv_rows`): the
same bytes as one `pyarrow.csv.write_csv` call, with at most a few blocks of text held at once.
"""

from __future__ import annotations

import os
import stat
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, BinaryIO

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
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write((",".join(columns) + "\n").encode("utf-8"))
        _write_csv_rows(table, fh)
    return path


#: Rows per block formatted by one thread of `_write_csv_rows`.
CSV_BLOCK_ROWS = 1 << 16


def _write_csv_rows(table: Any, fh: BinaryIO, threads: int | None = None) -> None:
    """The rows of `table` as CSV into `fh` (no header): blocks of `CSV_BLOCK_ROWS` rows formatted
    by `threads` threads (default: the usable cores, at most 4), written in order."""
    pa = require("pyarrow", "logs", "writing a CSV log")
    pcsv = require("pyarrow.csv", "logs", "writing a CSV log")
    options = pcsv.WriteOptions(include_header=False, quoting_style="needed")
    if threads is None:
        threads = min(4, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)
    n = table.num_rows
    if threads <= 1 or n <= CSV_BLOCK_ROWS:
        pcsv.write_csv(table, fh, options)
        return

    def block(start: int) -> Any:
        sink = pa.BufferOutputStream()
        pcsv.write_csv(table.slice(start, CSV_BLOCK_ROWS), sink, options)
        return sink.getvalue()

    with ThreadPoolExecutor(threads, thread_name_prefix="velscale-csv") as pool:
        pending: deque[Any] = deque()
        for start in range(0, n, CSV_BLOCK_ROWS):
            pending.append(pool.submit(block, start))
            if len(pending) > threads:  # bounded: a few blocks of text in memory
                fh.write(pending.popleft().result())
        while pending:
            fh.write(pending.popleft().result())
