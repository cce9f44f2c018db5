"""Work that ``velscale scale`` overlaps: the block's loading with the log's reading, the report with
the output's writing.

A fresh ``velscale scale`` process spends a large part of its time importing Numba and loading the
cached machine code of the block (Numba's first cache load also initialises its code generator). None
of that depends on the log, and reading a CSV or Parquet file spends most of its time in pyarrow's C++
code, outside the GIL. So the command calls `start` before it reads the log and `Preload.join` before
it runs the block: the two overlap. The warm-up runs the block once on one zero sample with unit
limits (the same compiled entry as the real run: the law is an argument of it) and the report's
kernels on one row; a failure there is ignored, since the real call reports it with its own message.

`Background` runs a pure computation (the report's compiled kernels release the GIL) in a thread
while the main thread writes the output, which keeps the writing, its signals and its guards
(`velscale.io`) in the main thread.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Callable
from typing import Any

#: The interpreter's switch interval (s) while the warm-up runs in the background (`Preload`).
SWITCH_INTERVAL = 0.0005


class Preload:
    """A background warm-up of the block for `method` (see the module docstring); with
    ``background=False`` the same warm-up runs at `join` in the caller's thread."""

    def __init__(self, method: str | None, *, background: bool = True):
        self._method = method or "I"
        self._thread: threading.Thread | None = None
        self._interval: float | None = None
        if background:
            # the reader takes the GIL back after each block it parsed; while the warm-up (pure
            # Python imports) holds it, that wait lasts up to the switch interval (5 ms by
            # default, 360 times for 10^6 rows): shorter while both run, restored by `join`
            self._interval = sys.getswitchinterval()
            sys.setswitchinterval(min(self._interval, SWITCH_INTERVAL))
            self._thread = threading.Thread(target=self._run, name="velscale-preload", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        with contextlib.suppress(Exception):
            import numpy as np

            from velscale.logs.whatif import warm_report
            from velscale.scaling import ScalingLimits, VelocityScaler, canonical_method

            method = canonical_method(self._method)
            ones = np.ones(4)
            limits = ScalingLimits(ones, ones, j_max=ones if method == "I-jerk" else None)
            block = VelocityScaler(limits, method, t0=0.0)
            block.run(np.array([0.01]), np.zeros((1, 4)))
            warm_report()

    def join(self) -> None:
        """Wait for the warm-up to finish (it never raises); run it here if it was not started.
        The interpreter's switch interval is restored."""
        if self._thread is None:
            self._thread = threading.current_thread()
            self._run()
        elif self._thread is not threading.current_thread():
            self._thread.join()
        if self._interval is not None:
            sys.setswitchinterval(self._interval)
            self._interval = None


def start(method: str | None, fmt: str = "csv") -> Preload:
    """Start warming up the block for `method` (a name or alias; default "I") while a log of
    format `fmt` is read: in the background for CSV and Parquet (pyarrow reads outside the GIL),
    at `Preload.join` otherwise (a Python-loop reader would only contend with it for the GIL)."""
    return Preload(method, background=fmt in ("csv", "parquet"))


class Background:
    """``fn(*args)`` in a thread; `result` waits for it and returns its value or raises its error."""

    def __init__(self, fn: Callable[..., Any], *args: Any):
        self._fn, self._args = fn, args
        self._value: Any = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="velscale-background", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            self._value = self._fn(*self._args)
        except BaseException as exc:  # handed to the caller by `result`
            self._error = exc

    def wait(self) -> None:
        """Wait for ``fn(*args)`` to finish; its value or error is kept for `result`."""
        self._thread.join()

    def result(self) -> Any:
        """The return value of ``fn(*args)`` (its exception is raised here)."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._value
