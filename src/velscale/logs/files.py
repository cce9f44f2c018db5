"""Flight logs in and scaled streams out: CSV, Parquet, PX4 ULog, ArduPilot DataFlash, MAVLink tlog.

Every reader returns a `LogStream`: sample times t (s, as logged: irregular, possibly repeated),
the commanded fields (n, k) as float64 with missing values as NaN, and a way to name a row in messages
(the file line for CSV). CSV and Parquet go through pyarrow (no Python row loop); ULog through
pyulog (µs timestamps become s); DataFlash ``.bin`` and ``.tlog`` through pymavlink, one message type.

CSV rules (kept from the first ``velscale scale``): UTF-8 (a byte-order mark is allowed),
comma-separated, a header line (names case-insensitive, may be quoted), blank lines and lines starting
with ``#`` skipped anywhere (also above the header), every data line as many fields as the header.
Empty cells and ``nan``/``NA``/``null`` are missing values (NaN). A file pyarrow cannot read goes
through a plain parser that finds and names the offending line (`velscale.logs._csv`).
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from velscale._validate import FloatArray
from velscale.errors import ValidationError
from velscale.logs._csv import column_numpy, read_csv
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
        t, command, names, where = read_csv(
            path, fields or DEFAULT_FIELDS["csv"], time_field or "t", need_time
        )
        return LogStream(
            path=path,
            format="csv",
            source="CSV columns",
            fields=names,
            t=t,
            command=command,
            where=where,
        )
    if fmt == "parquet":
        return _read_parquet(
            path, fields or DEFAULT_FIELDS["parquet"], time_field or "t", need_time
        )
    if fmt == "ulog":
        return _read_ulog(path, topic or "trajectory_setpoint", instance, fields)
    return _read_mavlink(path, fmt, message, fields, time_field)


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
        arrays.append(column_numpy(pa, col))
    if arrays[0].shape[0] == 0:
        raise ValidationError(f"{path}: no rows")
    t = arrays[0] if has_t else None
    command = np.column_stack(arrays[1:] if has_t else arrays)
    return LogStream(
        path=path,
        format="parquet",
        source="Parquet columns",
        fields=tuple(f.lower() for f in fields),
        t=t,
        command=command,
        where=lambda k: f"row {k}",
    )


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
    return LogStream(
        path=path,
        format="ulog",
        source=f"topic {topic}, instance {instance}",
        fields=names,
        t=t,
        command=command,
        where=lambda k: f"sample {k} of {topic}",
    )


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
    return LogStream(
        path=path,
        format=fmt,
        source=f"message {msg_type}",
        fields=names,
        t=np.asarray(t),
        command=np.asarray(rows, dtype=np.float64),
        where=lambda k: f"message {k} of {msg_type}",
    )
