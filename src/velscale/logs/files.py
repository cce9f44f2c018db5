"""Flight logs in and scaled streams out: CSV, Parquet, PX4 ULog, ArduPilot DataFlash, MAVLink tlog.

Every reader returns a `LogStream`: sample times t (s, as logged: irregular, possibly repeated),
the commanded fields (n, k) as float64 with missing values as NaN, and a way to name a row in messages
(the file line for CSV). CSV and Parquet go through pyarrow (no Python row loop); ULog through
pyulog (µs timestamps become s); DataFlash ``.bin`` and ``.tlog`` through pymavlink, one message type.

CSV rules (kept from the first ``velscale scale``): UTF-8 (a byte-order mark is allowed),
comma-separated, a header line (names case-insensitive, may be quoted), blank lines and lines starting
with ``#`` skipped anywhere (also above the header), every data line as many fields as the header.
Empty cells and ``nan``/``NA``/``null`` are missing values (NaN). A file pyarrow cannot read goes
through a plain parser that finds and names the offending line.
"""

from __future__ import annotations

import csv
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.logs._extras import require

__all__ = [
    "DEFAULT_FIELDS",
    "FORMATS",
    "LogStream",
    "detect_format",
    "read_log",
]

#: Input formats and the suffixes that select them.
FORMATS = {
    "csv": (".csv", ".txt"),
    "parquet": (".parquet", ".pq"),
    "ulog": (".ulg", ".ulog"),
    "dataflash": (".bin",),
    "tlog": (".tlog",),
}
#: Default fields per format (and per ULog topic / MAVLink message).
DEFAULT_FIELDS: dict[str, tuple[str, ...]] = {
    "csv": ("u", "p", "q", "r"),
    "parquet": ("u", "p", "q", "r"),
    "trajectory_setpoint": ("velocity[0]", "velocity[1]", "velocity[2]", "yawspeed"),
    "vehicle_rates_setpoint": ("roll", "pitch", "yaw"),
    "SET_POSITION_TARGET_LOCAL_NED": ("vx", "vy", "vz", "yaw_rate"),
}
#: Bytes per block of pyarrow's streaming CSV reader.
_CSV_BLOCK = 1 << 18
NULL_VALUES = ["", "nan", "NaN", "NAN", "-nan", "-NaN", "NA", "N/A", "null", "NULL"]
_NULLS = frozenset(NULL_VALUES)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class LogStream:
    """A commanded stream read from a log.

    Attributes
    ----------
    path : pathlib.Path
        The file.
    format : str
        One of `FORMATS`.
    source : str
        What was read (e.g. ``"topic trajectory_setpoint, instance 0"``).
    fields : tuple of str
        Names of the commanded fields, in column order of `command`.
    t : numpy.ndarray, shape (n,), or None
        Sample times, s (None for a CSV/Parquet without a time column).
    command : numpy.ndarray, shape (n, k)
        Commanded values; missing values are NaN.
    where : callable
        ``where(k)`` names row k for messages ("line 7" for CSV, "sample 7" otherwise).
    """

    path: Path
    format: str
    source: str
    fields: tuple[str, ...]
    t: FloatArray | None
    command: FloatArray
    where: Callable[[int], str]

    @property
    def n(self) -> int:
        """Number of rows."""
        return int(self.command.shape[0])


def detect_format(path: Path, given: str | None = None) -> str:
    """The format named by `given` or by the suffix of `path`."""
    if given is not None:
        g = given.lower()
        aliases = {"bin": "dataflash", "ulg": "ulog", "pq": "parquet"}
        g = aliases.get(g, g)
        if g not in FORMATS:
            raise ValidationError(f"--format = {given!r} must be one of {', '.join(FORMATS)}")
        return g
    suffix = path.suffix.lower()
    for name, suffixes in FORMATS.items():
        if suffix in suffixes:
            return name
    if suffix == "":
        return "csv"
    raise ValidationError(
        f"{path}: unknown log suffix {suffix!r}; give --format ({', '.join(FORMATS)})"
    )


def read_log(
    path: Path,
    *,
    format: str | None = None,
    fields: tuple[str, ...] | None = None,
    time_field: str | None = None,
    topic: str | None = None,
    instance: int = 0,
    message: str | None = None,
    need_time: bool = True,
) -> LogStream:
    """Read the commanded stream of a log.

    Parameters
    ----------
    path : pathlib.Path
        The log.
    format : str, optional
        Force a format (default: from the suffix, see `FORMATS`).
    fields : tuple of str, optional
        The commanded fields (default: `DEFAULT_FIELDS` of the format, topic or message).
    time_field : str, optional
        Time column of a CSV/Parquet (default ``t``, s); for DataFlash the µs field (default
        ``TimeUS``); for a tlog the record time unless given (then a ``time_boot_ms`` style field, ms).
    topic, instance : str, int
        ULog topic (default ``trajectory_setpoint``) and its multi-instance.
    message : str
        MAVLink/DataFlash message type (tlog default ``SET_POSITION_TARGET_LOCAL_NED``).
    need_time : bool
        For CSV/Parquet: a missing time column is an error (else t is None).
    """
    fmt = detect_format(path, format)
    if fmt == "csv":
        return _read_csv(path, fields or DEFAULT_FIELDS["csv"], time_field or "t", need_time)
    if fmt == "parquet":
        return _read_parquet(
            path, fields or DEFAULT_FIELDS["parquet"], time_field or "t", need_time
        )
    if fmt == "ulog":
        return _read_ulog(path, topic or "trajectory_setpoint", instance, fields)
    return _read_mavlink(path, fmt, message, fields, time_field)


# ---------------------------------------------------------------------------------------------
# CSV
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


def _read_csv(path: Path, fields: tuple[str, ...], time_col: str, need_time: bool) -> LogStream:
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
        # the data: streamed through pyarrow in blocks into arrays sized from the file (no copy of
        # the whole file in memory, no concatenation)
        data_start = fh.tell()
        size = path.stat().st_size - data_start
        line_bytes = max(1, len(head)) / max(1, head.count(b"\n"))
        store = _Columns(has_t, len(wanted), int(size / line_bytes * 1.05) + 1024)
        try:
            reader = pcsv.open_csv(
                fh,
                # one parsing thread: memory stays bounded whatever the machine's load (measured: no
                # slower than the threaded reader here, the float conversion is not the bottleneck)
                # 256 kB blocks: as fast as pyarrow's 1 MB default (CPU time measured on 10^6 rows)
                # and about 25 MB less memory held by its allocator afterwards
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
            for batch in reader:
                store.append([_column_numpy(pa, batch.column(j)) for j in range(len(cols))])
            del reader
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
    return LogStream(path=path, format="csv", source="CSV columns", fields=tuple(wanted), t=t,
                     command=command, where=_CsvLines(path, header_line))  # fmt: skip


class _Columns:
    """The time column (n,) and the commanded columns (n, k), C-contiguous, filled block by block;
    grown only when the size estimate was low."""

    def __init__(self, has_t: bool, k: int, capacity: int):
        capacity = max(capacity, 1)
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


def _column_numpy(pa: Any, col: Any) -> FloatArray:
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


# ---------------------------------------------------------------------------------------------
# Parquet
def _read_parquet(path: Path, fields: tuple[str, ...], time_col: str, need_time: bool) -> LogStream:
    pa = require("pyarrow", "logs", "reading a Parquet log")
    pq = require("pyarrow.parquet", "logs", "reading a Parquet log")
    try:
        schema = pq.read_schema(path)
    except pa.ArrowException as exc:
        raise ValidationError(f"{path}: not a Parquet file ({exc})") from None
    by_lower = {n.lower(): n for n in schema.names}
    missing = [f for f in fields if f.lower() not in by_lower]
    if missing:
        raise ValidationError(
            f"{path}: missing column(s) {', '.join(missing)}; the file has {', '.join(schema.names)}"
        )
    has_t = time_col.lower() in by_lower
    if need_time and not has_t:
        raise ValidationError(f"{path}: no '{time_col}' column; add one or give --dt S")
    cols = ([time_col] if has_t else []) + list(fields)
    table = pq.read_table(path, columns=[by_lower[c.lower()] for c in cols])
    arrays = []
    for c in cols:
        col = table.column(by_lower[c.lower()])
        try:
            col = col.cast(pa.float64())
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
            raise ValidationError(f"{path}: column '{c}' ({col.type}) is not numeric") from None
        arrays.append(_column_numpy(pa, col))
    if arrays[0].shape[0] == 0:
        raise ValidationError(f"{path}: no rows")
    t = arrays[0] if has_t else None
    command = np.column_stack(arrays[1:] if has_t else arrays)
    return LogStream(path=path, format="parquet", source="Parquet columns",
                     fields=tuple(f.lower() for f in fields), t=t, command=command,
                     where=lambda k: f"row {k}")  # fmt: skip


# ---------------------------------------------------------------------------------------------
# PX4 ULog
def _read_ulog(path: Path, topic: str, instance: int, fields: tuple[str, ...] | None) -> LogStream:
    pyulog = require("pyulog", "logs", "reading a PX4 ULog")
    try:
        ulog = pyulog.ULog(str(path), message_name_filter_list=[topic])
    except (pyulog.ULogException, ValueError, IndexError, struct.error) as exc:
        raise ValidationError(f"{path}: not a readable ULog ({exc})") from None
    sets = [d for d in ulog.data_list if d.name == topic]
    if not sets:
        topics = sorted(pyulog.ULog(str(path), parse_header_only=True).message_formats)
        close = [n for n in topics if "setpoint" in n] or topics[:12]
        raise ValidationError(
            f"{path}: no data for topic '{topic}'; give --topic, e.g. {', '.join(close)}"
        )
    chosen = [d for d in sets if d.multi_id == instance]
    if not chosen:
        ids = ", ".join(str(d.multi_id) for d in sets)
        raise ValidationError(f"{path}: topic '{topic}' has no instance {instance} (has {ids})")
    d = chosen[0]
    names = tuple(fields) if fields else DEFAULT_FIELDS.get(topic, ())
    if not names:
        raise ValidationError(f"{path}: give --fields for topic '{topic}'")
    missing = [f for f in names if f not in d.data]
    if missing:
        have = [k for k in d.data if k != "timestamp"]
        raise ValidationError(
            f"{path}: topic '{topic}' has no field(s) {', '.join(missing)}; it has {', '.join(have)}"
        )
    t = np.asarray(d.data["timestamp"], dtype=np.float64) * 1e-6  # µs -> s
    command = np.column_stack([np.asarray(d.data[f], dtype=np.float64) for f in names])
    return LogStream(path=path, format="ulog", source=f"topic {topic}, instance {instance}",
                     fields=names, t=t, command=command,
                     where=lambda k: f"sample {k} of {topic}")  # fmt: skip


# ---------------------------------------------------------------------------------------------
# DataFlash .bin and MAVLink .tlog (pymavlink)
def _read_mavlink(
    path: Path,
    fmt: str,
    message: str | None,
    fields: tuple[str, ...] | None,
    time_field: str | None,
) -> LogStream:
    mavutil = require("pymavlink.mavutil", "mavlink", "reading a DataFlash or tlog file")
    if fmt == "dataflash" and not message:
        raise ValidationError(f"{path}: give --message (a DataFlash message name, e.g. PSCN)")
    msg_type = message or "SET_POSITION_TARGET_LOCAL_NED"
    names = tuple(fields) if fields else DEFAULT_FIELDS.get(msg_type, ())
    if not names:
        raise ValidationError(f"{path}: give --fields for message {msg_type}")
    if fmt == "dataflash":
        conn = mavutil.mavlink_connection(str(path), zero_time_base=True)
    else:
        conn = mavutil.mavlink_connection(str(path), dialect="common", notimestamps=False)
    t: list[float] = []
    rows: list[list[float]] = []
    tf = time_field or ("TimeUS" if fmt == "dataflash" else None)
    scale = 1e-6 if fmt == "dataflash" else 1e-3
    try:
        while True:
            m = conn.recv_match(type=msg_type, blocking=False)
            if m is None:
                break
            if m.get_type() == "BAD_DATA":
                continue
            try:
                rows.append([float(getattr(m, f)) for f in names])
            except AttributeError:
                have = list(m.get_fieldnames())
                missing = [f for f in names if not hasattr(m, f)]
                raise ValidationError(
                    f"{path}: message {msg_type} has no field(s) {', '.join(missing)}; it has "
                    f"{', '.join(have)}"
                ) from None
            t.append(float(getattr(m, tf)) * scale if tf else float(m._timestamp))
    finally:
        conn.close()
    if not rows:
        raise ValidationError(f"{path}: no {msg_type} messages")
    return LogStream(path=path, format=fmt, source=f"message {msg_type}", fields=names,
                     t=np.asarray(t), command=np.asarray(rows, dtype=np.float64),
                     where=lambda k: f"message {k} of {msg_type}")  # fmt: skip
