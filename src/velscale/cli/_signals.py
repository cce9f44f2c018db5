"""SIGINT and SIGTERM as one exception, so that every interrupt unwinds the same way.

`handled` installs handlers that raise `Interrupted` (a `KeyboardInterrupt`, so every
``except KeyboardInterrupt`` / ``finally`` on the way up runs: temporary files are removed, the
results-folder manifest is marked ``interrupted``). A second signal while the first one unwinds is
recorded but not raised again, so the clean-up is not cut short; a third ends the process at once.
The exit status of an interrupted run is 128 + the signal number (130 for SIGINT, 143 for SIGTERM).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType

__all__ = ["Interrupted", "exit_code", "handled", "received"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal (``signum``: SIGINT for Ctrl-C, SIGTERM)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _State:
    def __init__(self) -> None:
        self.signums: list[int] = []


_state = _State()


def received() -> int | None:
    """The first signal received inside the current `handled` block, or None."""
    return _state.signums[0] if _state.signums else None


def exit_code(signum: int | None) -> int:
    """128 + `signum` (130 for SIGINT when the signal is unknown, e.g. a bare KeyboardInterrupt)."""
    return 128 + (signal.SIGINT if signum is None else signum)


def _handler(signum: int, frame: FrameType | None) -> None:
    _state.signums.append(signum)
    if len(_state.signums) == 1:
        raise Interrupted(signum)
    if len(_state.signums) >= 3:  # the user insists: stop without further clean-up
        os._exit(exit_code(_state.signums[0]))


@contextlib.contextmanager
def handled() -> Iterator[None]:
    """Inside the block, SIGINT and SIGTERM raise `Interrupted`; the old handlers come back after.

    Outside the main thread (where Python cannot set handlers) the block runs unchanged.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in _SIGNALS}
    _state.signums = []
    for s in _SIGNALS:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
