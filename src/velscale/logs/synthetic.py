"""Synthetic flight logs for tests, benchmarks and examples: ULog, MAVLink tlog, DataFlash.

- `write_ulog` builds the topic with pyulog's own classes (its message-format, subscription and data
  records) and writes it with pyulog's writer (`pyulog.ULog.write_ulog`); pyulog has no public API to
  build a log from scratch, so the records are made through its constructors.
- `write_tlog` packs MAVLink 2 messages of the common dialect with pymavlink and writes them in the
  tlog layout (each message preceded by its time, µs since the epoch, 8 bytes big-endian).
- `write_dataflash` writes an ArduPilot DataFlash ``.bin`` minimally by the format's definition
  (pymavlink reads DataFlash but has no writer): a self-describing FMT record (id 128), one FMT for
  the message, then records ``0xA3 0x95 id payload`` with little-endian fields.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from velscale.logs._extras import require

__all__ = ["MAVLinkMessage", "write_dataflash", "write_tlog", "write_ulog"]

_ULOG_TYPES = {
    np.dtype(np.float32): "float",
    np.dtype(np.float64): "double",
    np.dtype(np.uint64): "uint64_t",
    np.dtype(np.int32): "int32_t",
    np.dtype(np.uint8): "uint8_t",
}


def write_ulog(path: str | Path, topics: dict[str, dict[str, np.ndarray]]) -> Path:
    """Write a ULog with one instance of each topic.

    Parameters
    ----------
    path : path-like
        Output file.
    topics : dict
        ``{topic: {field: array}}``; each topic needs ``timestamp`` (µs, uint64) first; other fields
        are float32/float64/int arrays; a 2-D array (n, m) becomes the array field ``name[m]``.
    """
    pyulog = require("pyulog", "logs", "writing a ULog")
    ULog = pyulog.ULog
    log = ULog(None)
    for msg_id, (topic, fields) in enumerate(topics.items()):
        parts, cols = [], []
        for name, arr in fields.items():
            a = np.asarray(arr)
            ctype = _ULOG_TYPES[a.dtype]
            if a.ndim == 2:
                parts.append(f"{ctype}[{a.shape[1]}] {name};")
                cols += [(f"{name}[{j}]", a[:, j]) for j in range(a.shape[1])]
            else:
                parts.append(f"{ctype} {name};")
                cols.append((name, a))
        fmt = ULog.MessageFormat(f"{topic}:{''.join(parts)}".encode(), None)
        log._message_formats[topic] = fmt
        add = ULog._MessageAddLogged(
            struct.pack("<BH", 0, msg_id) + topic.encode(), None, log._message_formats
        )
        rec = np.empty(len(cols[0][1]), dtype=add.dtype)
        for name, a in cols:
            rec[name] = a
        add.buffer = bytearray(rec.tobytes())
        log._data_list.append(ULog.Data(add))
    first = min(int(f["timestamp"][0]) for f in topics.values())
    log._start_timestamp = first
    with open(path, "wb") as fh:
        log.write_ulog(fh)
    return Path(path)


class MAVLinkMessage(Protocol):
    """What `write_tlog` needs of a message: pymavlink's ``MAVLink_message.pack(mav)`` (its bytes
    on the wire, framed by the connection `mav`)."""

    def pack(self, mav: Any, force_mavlink1: bool = False) -> bytes:
        """The message as bytes on the wire, framed by the connection `mav`."""
        ...


def write_tlog(path: str | Path, messages: Iterable[tuple[float, MAVLinkMessage]]) -> Path:
    """Write ``(t [s], pymavlink message)`` pairs as a tlog (MAVLink 2, system 1, component 1)."""
    mavlink = require("pymavlink.dialects.v20.common", "mavlink", "writing a tlog")
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    with open(path, "wb") as fh:
        for t, msg in messages:
            fh.write(struct.pack(">Q", round(t * 1e6)) + msg.pack(mav))
    return Path(path)


def write_dataflash(
    path: str | Path,
    name: str,
    time_us: np.ndarray,
    fields: dict[str, np.ndarray],
    msg_id: int = 200,
) -> Path:
    """Write one DataFlash message type ``name`` with a ``TimeUS`` (Q) column and float (f) fields."""
    if len(name) > 4:
        raise ValueError(f"DataFlash message name {name!r} must have at most 4 characters")
    head = b"\xa3\x95"
    fmt_fmt = struct.pack(
        "<BB4s16s64s", 128, 89, b"FMT", b"BBnNZ", b"Type,Length,Name,Format,Columns"
    )
    columns = ",".join(["TimeUS", *fields])
    fmt = "Q" + "f" * len(fields)
    length = 3 + struct.calcsize("<" + fmt)
    own = struct.pack("<BB4s16s64s", msg_id, length, name.encode(), fmt.encode(), columns.encode())
    data = np.column_stack([np.asarray(v, np.float32) for v in fields.values()])
    rec = struct.Struct("<B" + fmt)
    with open(path, "wb") as fh:
        fh.write(head + bytes([128]) + fmt_fmt)
        fh.write(head + bytes([128]) + own)
        for k in range(len(time_us)):
            fh.write(head + rec.pack(msg_id, int(time_us[k]), *data[k].tolist()))
    return Path(path)
