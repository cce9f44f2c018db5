"""Memory a run needs against memory the machine has: refuse before allocating, with both figures.

`available_bytes` reads what the operating system can give this process now: ``MemAvailable`` of
``/proc/meminfo`` (Linux; the kernel's estimate of memory usable without swapping), lowered to the
room left under the cgroup limit when the process runs in a container (``memory.max`` −
``memory.current``, cgroup v2); elsewhere `psutil.virtual_memory().available` when psutil is
installed. `check_fits` compares an estimate with it and raises `InsufficientMemoryError` (a
`MemoryError`, exit 1 in the CLI) naming both. When the figure cannot be read, nothing is refused.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["InsufficientMemoryError", "available_bytes", "check_fits", "format_bytes"]

_MEMINFO = Path("/proc/meminfo")
_CGROUP = Path("/sys/fs/cgroup")


class InsufficientMemoryError(MemoryError):
    """A run would need more memory than the machine has available (the message gives both)."""

    def __init__(self, message: str, *, needed: int, available: int) -> None:
        super().__init__(message)
        self.needed = needed
        self.available = available


def format_bytes(n: float) -> str:
    """`n` bytes in the largest unit that keeps it >= 1 (``26.2 GB``; powers of 1000)."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if abs(n) >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} B"


def _meminfo_available(path: Path = _MEMINFO) -> int | None:
    try:
        text = path.read_text(encoding="ascii", errors="replace")
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith("MemAvailable:"):
            fields = line.split()
            try:
                value = int(fields[1])
            except (IndexError, ValueError):
                return None
            unit = fields[2].lower() if len(fields) > 2 else "b"
            return value * (1024 if unit == "kb" else 1)
    return None


def _cgroup_room(root: Path = _CGROUP) -> int | None:
    """Bytes left under this process's cgroup v2 memory limit, None without a limit."""
    try:
        rel = ""
        for line in Path("/proc/self/cgroup").read_text(encoding="ascii").splitlines():
            if line.startswith("0::"):
                rel = line[3:].strip().lstrip("/")
        folder = root / rel
        limit = (folder / "memory.max").read_text(encoding="ascii").strip()
        if limit == "max":
            return None
        current = int((folder / "memory.current").read_text(encoding="ascii").strip())
        return max(int(limit) - current, 0)
    except (OSError, ValueError):
        return None


def available_bytes() -> int | None:
    """Memory available to this process now, bytes (None when the OS does not say)."""
    avail = _meminfo_available()
    if avail is None:
        try:
            import psutil
        except ImportError:
            return None
        avail = int(psutil.virtual_memory().available)
    room = _cgroup_room()
    return avail if room is None else min(avail, room)


def check_fits(nbytes: float, what: str, *, hint: str = "") -> None:
    """Raise `InsufficientMemoryError` when `nbytes` exceed the memory available (`available_bytes`).

    Parameters
    ----------
    nbytes : float
        Estimated memory of the work, bytes.
    what : str
        What needs it, for the message (e.g. ``"simulate: 50000001 samples"``).
    hint : str, optional
        How to make it smaller, appended to the message.

    Notes
    -----
    ``VELSCALE_MEMORY_AVAILABLE`` (bytes) overrides the figure read from the OS, e.g. to leave room
    for other work or to test the refusal.
    """
    override = os.environ.get("VELSCALE_MEMORY_AVAILABLE", "").strip()
    if override:
        try:
            avail: int | None = int(float(override))
        except (ValueError, OverflowError):
            from velscale.errors import ValidationError

            raise ValidationError(
                f"VELSCALE_MEMORY_AVAILABLE = {override!r} must be a number of bytes"
            ) from None
    else:
        avail = available_bytes()
    if avail is None or nbytes <= avail:
        return
    source = "VELSCALE_MEMORY_AVAILABLE" if override else "memory available on this machine"
    tail = f"; {hint}" if hint else ""
    raise InsufficientMemoryError(
        f"{what} needs about {format_bytes(nbytes)} of memory but only {format_bytes(avail)} is "
        f"available ({source}){tail}",
        needed=int(nbytes),
        available=int(avail),
    )
