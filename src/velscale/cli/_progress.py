"""Progress output for long CLI work: a single updating line on a terminal, silent otherwise."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Report ``label: i/n`` on stderr when it is a terminal (or when `force` is set).

    Parameters
    ----------
    label : str
        What is running.
    total : int
        Number of steps.
    stream : file, optional
        Where to write (default: stderr).
    force : bool
        Write even when the stream is not a terminal.
    """

    def __init__(
        self, label: str, total: int, *, stream: TextIO | None = None, force: bool = False
    ):
        self.label = label
        self.total = max(int(total), 1)
        self.stream = sys.stderr if stream is None else stream
        self.enabled = force or bool(getattr(self.stream, "isatty", lambda: False)())
        self._t0 = time.perf_counter()
        self._last = -1.0

    def update(self, done: int, note: str = "") -> None:
        """Show that `done` of `total` steps are finished (throttled to 10 updates per second)."""
        if not self.enabled:
            return
        now = time.perf_counter()
        if done < self.total and now - self._last < 0.1:
            return
        self._last = now
        pct = 100.0 * done / self.total
        extra = f"  {note}" if note else ""
        self.stream.write(
            f"\r{self.label}: {done}/{self.total} ({pct:5.1f} %) {now - self._t0:6.1f} s{extra}\x1b[K"
        )
        if done >= self.total:
            self.stream.write("\n")
        self.stream.flush()
