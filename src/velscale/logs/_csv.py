"""The CSV reader of `velscale.logs.files`: pyarrow's streaming reader, and a plain parser that names
the offending line when pyarrow cannot read a file.

CSV rules (kept from the first ``velscale scale``): UTF-8 (a byte-order mark is allowed),
comma-separated, a header line (names case-insensitive, may be quoted), blank lines and lines starting
with ``#`` skipped anywhere (also above the header), every data line as many fields as the header.
Empty cells and ``nan``/``NA``/``null`` are missing values (NaN).
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.logs._extras import require

__all__ = ["NULL_VALUES", "column_numpy", "read_csv"]

#: Bytes per block of pyarrow's streaming CSV reader.
_CSV_BLOCK = 1 << 18
#: Largest parsed table (bytes of float columns, estimated from the file) read in one call; a
#: larger log streams block by block, so that its table is never held beside its arrays.
READ_ALL_BYTES = 1 << 28
NULL_VALUES = ["", "nan", "NaN", "NAN", "-nan", "-NaN", "NA", "N/A", "null", "NULL"]
_NULLS = frozenset(NULL_VALUES)


def _is_skipped(line: str) -> bool:
    s = line.strip()
    return not s or s.startswith("#")


def _normalise(header: list[str]) -> list[str]:
    return [h.strip().strip("'\"").strip().lower() for h in header]


class _CsvLines:
    """Lazy map from data-row index to file line: the file is read again only when a message needs it."""

    def __init__(self, path: Path, header_line: int):
        self._path = path
        self._header_line = header_line
        self._lines: list[int] | None = None

    def __call__(self, k: int) -> str:
        if self._lines is None:
            text = self._path.read_bytes().decode("utf-8-sig", errors="replace")
            self._lines = [
                no
                for no, line in enumerate(text.splitlines(), start=1)
                if no > self._header_line and not _is_skipped(line)
            ]
        return f"line {self._lines[k]}" if 0 <= k < len(self._lines) else f"row {k}"


def _missing_message(path: Path, line: int, missing: list[str], names: list[str]) -> str:
    hint = ""
    if len(names) == 1 and any(d in names[0] for d in ";\t"):
        hint = " (velscale reads comma-separated files)"
    return (
        f"{path}: line {line}: missing column(s) {', '.join(missing)}; the header has "
        f"{', '.join(names)}{hint}"
    )


def _skip_row(row: Any) -> str:
    """pyarrow's invalid-row handler: skip blank and comment lines, stop on anything else."""
    return "skip" if _is_skipped(row.text) else "error"


def read_csv(
    path: Path, fields: tuple[str, ...], time_col: str, need_time: bool
) -> tuple[FloatArray | None, FloatArray, tuple[str, ...], Callable[[int], str]]:
    """The time column (or None), the commanded columns (n, k), their names and the row-to-line
    map of a CSV log (module docstring)."""
    pa = require("pyarrow", "logs", "reading a CSV log")
    pcsv = require("pyarrow.csv", "logs", "reading a CSV log")
    with open(path, "rb") as fh:
        head = fh.read(65536)
        if b"\x00" in head:
            raise ValidationError(f"{path}: not a text CSV file (binary data)")
        fh.seek(3 if head.startswith(b"\xef\xbb\xbf") else 0)
        # the header: the first line that is neither blank nor a comment
        line_no, header_text = 0, None
        for raw in iter(fh.readline, b""):
            line_no += 1
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError:
                raise ValidationError(f"{path}: not a text CSV file (not UTF-8)") from None
            if not _is_skipped(text):
                header_text = text.rstrip("\r\n")
                break
        if header_text is None:
            raise ValidationError(
                f"{path}: empty file; expected a header line with {','.join(fields)} (and {time_col})"
            )
        header_line = line_no
        names = _normalise(next(csv.reader([header_text], skipinitialspace=True)))
        for k, name in enumerate(names):
            if name and names.index(name) != k:
                raise ValidationError(
                    f"{path}: line {header_line}, column '{name}' appears twice in the header"
                )
        wanted = [f.lower() for f in fields]
        missing = [f for f in wanted if f not in names]
        if missing:
            raise ValidationError(_missing_message(path, header_line, missing, names))
        has_t = time_col.lower() in names
        if need_time and not has_t:
            raise ValidationError(f"{path}: no '{time_col}' column; add one or give --dt S")
        cols = ([time_col.lower()] if has_t else []) + wanted
        col_names = [n if n else f"_unnamed{j}" for j, n in enumerate(names)]
        # the data: parsed by pyarrow into a table of float columns (never the whole file's text
        # in memory; in one call up to `READ_ALL_BYTES`), copied into arrays sized from the file
        data_start = fh.tell()
        size = path.stat().st_size - data_start
        line_bytes = max(1, len(head)) / max(1, head.count(b"\n"))
        store = _Columns(has_t, len(wanted), int(size / line_bytes * 1.05) + 1024)
        try:
            # read by pyarrow's own file, not through this Python one, and the whole table in one
            # call (`read_all`, up to `READ_ALL_BYTES`): the GIL is released from the first byte to
            # the last, while the block loads in a background thread (`velscale.logs._preload`); a
            # loop over the batches took the GIL back after each one, and waited for it behind the
            # warm-up (`benchmarks/bench_logs.py`)
            with pa.OSFile(str(path)) as src:
                src.seek(data_start)
                reader = pcsv.open_csv(
                    src,
                    # one parsing thread: the other core is the warm-up's; 256 kB blocks: as
                    # fast as pyarrow's 1 MB default, and less memory held by its allocator
                    read_options=pcsv.ReadOptions(
                        column_names=col_names, use_threads=False, block_size=_CSV_BLOCK
                    ),
                    parse_options=pcsv.ParseOptions(invalid_row_handler=_skip_row),
                    convert_options=pcsv.ConvertOptions(
                        include_columns=cols,
                        column_types=dict.fromkeys(cols, pa.float64()),
                        null_values=NULL_VALUES,
                        strings_can_be_null=True,
                    ),
                )
                if store.capacity * len(cols) * 8 <= READ_ALL_BYTES:
                    batches = reader.read_all().to_batches()
                else:  # a large log: its batches one by one (the GIL taken after each)
                    batches = reader
                for batch in batches:
                    store.append([column_numpy(pa, batch.column(j)) for j in range(len(cols))])
                del reader, batches
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            fh.seek(0)
            text = fh.read().decode("utf-8-sig", errors="strict")
            arrays = _csv_fallback(path, text, names, cols, header_line)
            del text
            store = _Columns(has_t, len(wanted), len(arrays[0]))
            store.append(arrays)
            del arrays
    pa.default_memory_pool().release_unused()
    if store.n == 0:
        raise ValidationError(f"{path}: no data rows below the header")
    t = None if store.t is None else store.t[: store.n]
    command = store.cmd[: store.n]
    return t, command, tuple(wanted), _CsvLines(path, header_line)


class _Columns:
    """The time column (n,) and the commanded columns (n, k), C-contiguous, filled block by block;
    grown only when the size estimate was low."""

    def __init__(self, has_t: bool, k: int, capacity: int):
        capacity = max(capacity, 1)
        self.capacity = capacity  # rows expected (the arrays grow past it if need be)
        self.t = np.empty(capacity) if has_t else None
        self.cmd = np.empty((capacity, k))
        self.n = 0

    def append(self, columns: list[FloatArray]) -> None:
        m = len(columns[0])
        if self.n + m > self.cmd.shape[0]:
            cap = max(int(self.cmd.shape[0] * 1.5), self.n + m)
            if self.t is not None:
                self.t = np.concatenate([self.t[: self.n], np.empty(cap - self.n)])
            grown = np.empty((cap, self.cmd.shape[1]))
            grown[: self.n] = self.cmd[: self.n]
            self.cmd = grown
        if self.t is not None:
            self.t[self.n : self.n + m] = columns[0]
            columns = columns[1:]
        for j, col in enumerate(columns):
            self.cmd[self.n : self.n + m, j] = col
        self.n += m


def column_numpy(pa: Any, col: Any) -> FloatArray:
    if col.null_count:
        col = col.fill_null(float("nan"))
    return np.asarray(col.to_numpy(), dtype=np.float64)


def _csv_fallback(
    path: Path, text: str, names: list[str], cols: list[str], header_line: int
) -> list[FloatArray]:
    """The plain parser: same result as pyarrow's, or an error naming the offending line."""
    if "\x00" in text:
        raise ValidationError(f"{path}: not a text CSV file (binary data)")
    lines = text.splitlines()
    reader = csv.reader(lines[header_line:], skipinitialspace=True)
    index = [names.index(c) for c in cols]
    values: list[list[float]] = [[] for _ in cols]
    for row in reader:
        line = header_line + reader.line_num
        if not row or (len(row) == 1 and not row[0].strip()) or row[0].lstrip().startswith("#"):
            continue
        if len(row) != len(names):
            raise ValidationError(
                f"{path}: line {line} has {len(row)} field(s) but the header (line "
                f"{header_line}) has {len(names)}: {', '.join(names)}"
            )
        for out, j, c in zip(values, index, cols, strict=True):
            cell = row[j].strip()
            if cell in _NULLS:
                out.append(float("nan"))
                continue
            try:
                out.append(float(cell))
            except ValueError:
                raise ValidationError(
                    f"{path}: line {line}, column '{c}' = {cell!r} is not a number{_unit_suffix(c)}"
                ) from None
    return [np.asarray(v, dtype=np.float64) for v in values]


def _unit_suffix(column: str) -> str:
    from velscale.logs.block import KNOWN_UNITS

    unit = "s" if column == "t" else KNOWN_UNITS.get(column)
    return f" ({unit})" if unit else ""
