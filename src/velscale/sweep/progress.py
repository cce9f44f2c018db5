"""Progress of a sweep: a tqdm bar on a terminal, a plain periodic line otherwise.

The plain line (``sweep: 120/3000 runs (4.0 %), 35.2 runs/s, ETA 81 s``) goes to the stream every
`every` seconds and once at the end; with ``every = 0`` after every finished task (a log a program can
follow). This is CLI-side code: it reads the wall clock, the numerics never do.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

__all__ = ["SweepProgress"]


class SweepProgress:
    """Report runs done, runs/s and the ETA.

    Parameters
    ----------
    total : int
        Runs to do in this invocation.
    mode : {"auto", "bar", "plain", "none"}
        ``auto``: a bar when `stream` is a terminal, plain lines otherwise.
    every : float
        Seconds between plain lines (0: one per finished task).
    stream : file, optional
        Where to write (default stderr).
    already : int
        Runs already in the store (shown, not counted in the rate).
    """

    def __init__(
        self,
        total: int,
        *,
        mode: str = "auto",
        every: float = 10.0,
        stream: TextIO | None = None,
        already: int = 0,
    ) -> None:
        self.total = int(total)
        self.stream = sys.stderr if stream is None else stream
        self.every = float(every)
        self.already = int(already)
        self.done = 0
        self._t0 = time.perf_counter()
        self._last = self._t0
        self._shown = -1
        if mode == "auto":
            mode = "bar" if getattr(self.stream, "isatty", lambda: False)() else "plain"
        self.mode = mode
        self._bar: Any = None
        if mode == "bar":
            try:
                from tqdm import tqdm
            except ImportError:  # the extra is missing: fall back to plain lines
                self.mode = "plain"
            else:
                self._bar = tqdm(
                    total=self.total,
                    unit="run",
                    file=self.stream,
                    smoothing=0.1,
                    desc="sweep",
                    dynamic_ncols=True,
                )

    def line(self) -> str:
        """The plain progress line."""
        el = time.perf_counter() - self._t0
        rate = self.done / el if el > 0 else 0.0
        pct = 100.0 * self.done / self.total if self.total else 100.0
        eta = f"{(self.total - self.done) / rate:.0f} s" if rate > 0 else "-"
        extra = f" (+{self.already} already in the store)" if self.already else ""
        return (
            f"sweep: {self.done}/{self.total} runs ({pct:.1f} %){extra}, {rate:.1f} runs/s, "
            f"elapsed {el:.0f} s, ETA {eta}"
        )

    def update(self, n: int) -> None:
        """`n` more runs are finished."""
        self.done += n
        if self.mode == "bar" and self._bar is not None:
            self._bar.update(n)
        elif self.mode == "plain":
            now = time.perf_counter()
            if self.every <= 0 or now - self._last >= self.every:
                self._last = now
                self._shown = self.done
                print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        """Final line (plain) or close the bar."""
        if self._bar is not None:
            self._bar.close()
        elif self.mode == "plain" and self._shown != self.done:
            print(self.line(), file=self.stream, flush=True)

    @property
    def elapsed(self) -> float:
        """Seconds since the start."""
        return time.perf_counter() - self._t0
