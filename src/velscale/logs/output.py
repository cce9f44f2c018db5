"""Writing a scaled stream: CSV (pyarrow's writer) or Parquet, atomically (`velscale.io`).

`write_stream` is the one writer of `velscale scale`'s output. Formatting the floats (shortest
round-trip text) is most of a CSV write, and pyarrow formats outside the GIL: so blocks of
`CSV_ROWS` rows are formatted by two threads into memory buffers, at most `CSV_AHEAD` blocks ahead of
the writing, while the calling thread writes them to the file in order (the text is the same bytes
as one pass over the table: each value is formatted alone). The memory held is a few blocks, not a
copy of the output.
"""

from __future__ import annotations

import os
import stat
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import IO, Any

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.io import atomic_path, is_stdout
from velscale.logs._extras import require

#: Rows per block of a CSV output formatted by one thread (≈ 1 MB of text for 9 columns).
CSV_ROWS = 1 << 13
#: Blocks formatted ahead of the writing (the memory held: about this many blocks).
CSV_AHEAD = 3
#: Threads formatting CSV blocks.
CSV_THREADS = 2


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
        _write_csv_rows(fh, table)
    return path


def _write_csv_rows(fh: IO[bytes], table: Any) -> None:
    """The rows of `table` as CSV text (no header) into `fh`, formatted in blocks by
    `CSV_THREADS` threads (module docstring); an error or interrupt cancels the blocks not begun.

    Each block is formatted into one of `CSV_AHEAD` buffers allocated once and reused in turn, sized
    for the widest text of its columns (`_text_width`): no buffer grows, none is allocated per
    block (a growing stream per block held ≈ 30 MB more in pyarrow's allocator, 10⁶ rows).
    """
    pa = require("pyarrow", "logs", "writing a CSV log")
    pcsv = require("pyarrow.csv", "logs", "writing a CSV log")
    options = pcsv.WriteOptions(include_header=False, quoting_style="needed")
    widths = [_text_width(pa, field.type) for field in table.schema]
    row_bytes = sum(widths) + len(widths)  # the values, their commas and the newline
    size = min(CSV_ROWS, table.num_rows) * row_bytes if all(widths) else 0
    buffers = [pa.allocate_buffer(size) for _ in range(CSV_AHEAD)] if size else []

    def text(start: int, slot: int) -> Any:
        block = table.slice(start, CSV_ROWS)
        if buffers:
            sink = pa.FixedSizeBufferWriter(buffers[slot])
            try:
                pcsv.write_csv(block, sink, options)
                return buffers[slot][: sink.tell()]
            except OSError:  # wider than `_text_width` says: format it again, growing
                pass
        stream = pa.BufferOutputStream()
        pcsv.write_csv(block, stream, options)
        return stream.getvalue()

    pool = ThreadPoolExecutor(CSV_THREADS, thread_name_prefix="velscale-csv")
    pending: deque[Future[Any]] = deque()
    try:
        for i, start in enumerate(range(0, table.num_rows, CSV_ROWS)):
            if len(pending) == CSV_AHEAD:  # frees the buffer of block i - CSV_AHEAD
                fh.write(pending.popleft().result())
            pending.append(pool.submit(text, start, i % CSV_AHEAD))
        while pending:
            fh.write(pending.popleft().result())
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _text_width(pa: Any, dtype: Any) -> int:
    """The most characters pyarrow's CSV writer prints for one value of `dtype`: 24 for a float
    (shortest round trip: sign, 17 digits, point, exponent), 20 for an integer, 5 for a boolean;
    0 (unknown) otherwise."""
    if pa.types.is_floating(dtype):
        return 24
    if pa.types.is_integer(dtype):
        return 20
    return 5 if pa.types.is_boolean(dtype) else 0
