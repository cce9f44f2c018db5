"""Work that ``velscale scale`` overlaps: the block's loading with the log's reading, the report with
the output's writing.

A fresh ``velscale scale`` process spends a large part of its time importing Numba and loading the
cached machine code of the block. None of that depends on the log, and reading a CSV or Parquet file
spends most of its time in pyarrow's C++ code, outside the GIL. So the command calls `start` before
it reads the log and `Preload.join` before it runs the block: the two overlap. The warm-up runs the
block once on one zero sample with unit limits (the same compiled entry as the real run: the law is
an argument of it) and the report's kernels on one row; a failure there is ignored, since the real
call reports it with its own message.

Three things keep the warm-up short (``benchmarks/bench_logs.py`` times the command):

- the kernels load from Numba's cache without Numba's compiler (`velscale._jit.cached_code_only`,
  from the warm-up until `Preload.close`: its typing and lowering registries are never imported; a
  kernel missing from the cache compiles as usual);
- two optional packages are not imported while it runs: SciPy, which ``import numba`` imports only to
  check its version and Numba's compiler only to ask whether ``scipy.linalg.cython_blas`` exists
  (for ``np.correlate``/``np.convolve``), and cffi, which the compiler's typing imports to type cffi
  functions. No kernel of the block or the report uses either. A finder on ``sys.meta_path``
  (`_Unused`, installed and removed in the calling thread) makes those imports fail while the
  warm-up runs; both import normally afterwards. Where the compiler does run during the warm-up (a
  kernel not in the cache), Numba records for this process that np.correlate/np.convolve use their
  loop and cffi functions cannot be typed (for functions compiled here later on; the cached machine
  code of the block does not change). A package that is loaded already, or whose Numba module
  (`UNUSED_BY_KERNELS`) is, is not hidden;
- the CLI runs numpy's BLAS on one thread (`velscale.cli.single_thread_blas`), whose worker thread
  would otherwise poll a core at numpy's import, and the garbage collector is paused while the
  command runs (`gc_paused`).

`Background` runs a pure computation (the report's compiled kernels release the GIL) in a thread
while the main thread writes the output, which keeps the writing, its signals and its guards
(`velscale.io`) in the main thread.
"""

from __future__ import annotations

import contextlib
import gc
import importlib.abc
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any

#: The interpreter's switch interval (s) while the warm-up runs in the background (`Preload`).
SWITCH_INTERVAL = 0.0005

#: Optional packages Numba imports, none of which the block's or the report's kernels use, each with
#: the Numba module whose import of it matters here (module docstring).
UNUSED_BY_KERNELS = {"scipy": "numba.np.arraymath", "cffi": "numba.core.typing.cffi_utils"}


class _Unused(importlib.abc.MetaPathFinder):
    """A finder that makes the import of the top-level packages `names` (and their submodules)
    fail with ModuleNotFoundError while it is on ``sys.meta_path``."""

    def __init__(self, names: Sequence[str]):
        self.names = frozenset(names)

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> None:
        if fullname.partition(".")[0] in self.names:
            raise ModuleNotFoundError(
                f"{fullname} is not imported while velscale loads its compiled kernels",
                name=fullname,
            )
        return None


def _hide_unused() -> _Unused | None:
    """Install an `_Unused` finder for the packages of `UNUSED_BY_KERNELS` that neither this
    process nor Numba has imported yet (None when there is none); `_show` removes it."""
    names = [
        name
        for name, user in UNUSED_BY_KERNELS.items()
        if name not in sys.modules and user not in sys.modules
    ]
    if not names:
        return None
    finder = _Unused(names)
    sys.meta_path.insert(0, finder)
    return finder


def _show(finder: _Unused | None) -> None:
    if finder is not None:
        with contextlib.suppress(ValueError):
            sys.meta_path.remove(finder)


class Preload:
    """A background warm-up of the block for `method` (see the module docstring); with
    ``background=False`` the same warm-up runs at `join` in the caller's thread."""

    def __init__(self, method: str | None, *, background: bool = True):
        self._method = method or "I"
        self._thread: threading.Thread | None = None
        self._interval: float | None = None
        self._hidden: _Unused | None = None
        self._light = contextlib.ExitStack()  # `velscale._jit.cached_code_only`, until `close`
        if background:
            # a reader that takes the GIL back after each block it parsed (Parquet, a CSV over
            # `velscale.logs._csv.READ_ALL_BYTES`) waits, while the warm-up (pure Python imports)
            # holds it, up to the switch interval (5 ms by default) per block: shorter while both
            # run, restored by `join`
            self._interval = sys.getswitchinterval()
            sys.setswitchinterval(min(self._interval, SWITCH_INTERVAL))
            self._hidden = _hide_unused()  # here, not in the thread: sys.meta_path is shared
            self._thread = threading.Thread(target=self._run, name="velscale-preload", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        with contextlib.suppress(Exception):
            import numpy as np

            from velscale._jit import cached_code_only

            self._light.enter_context(cached_code_only())  # left by `close`, in the caller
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
        The interpreter's switch interval is restored, and the packages hidden during the warm-up
        (`UNUSED_BY_KERNELS`) import again."""
        try:
            if self._thread is None:
                self._thread = threading.current_thread()
                self._hidden = _hide_unused()
                self._run()
            elif self._thread is not threading.current_thread():
                self._thread.join()
        finally:  # also when interrupted (SIGINT, SIGTERM) while waiting
            self._release()

    def close(self) -> None:
        """`join`, then end the light cache loads (`velscale._jit.cached_code_only`): kernels
        that load later (another limits' kernel, e.g. a norm group's) load lightly until then."""
        try:
            self.join()
        finally:
            self._light.close()

    def __enter__(self) -> Preload:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _release(self) -> None:
        _show(self._hidden)
        self._hidden = None
        if self._interval is not None:
            sys.setswitchinterval(self._interval)
            self._interval = None


def start(method: str | None, fmt: str = "csv") -> Preload:
    """Start warming up the block for `method` (a name or alias; default "I") while a log of
    format `fmt` is read: in the background for CSV and Parquet (pyarrow reads outside the GIL),
    at `Preload.join` otherwise (a Python-loop reader would only contend with it for the GIL)."""
    return Preload(method, background=fmt in ("csv", "parquet"))


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """The cyclic garbage collector off while ``velscale scale`` runs, and on again after (if it
    was on).

    The command creates few cycles (its data are arrays), but the imports of Numba and pyarrow it
    runs create hundreds of thousands of objects, each batch of which starts a collection that
    walks all the objects alive, Numba's included (``benchmarks/bench_logs.py`` times the
    command). Reference counting still frees everything that is not in a cycle; the cycles left
    are collected once the collector is on again.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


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
