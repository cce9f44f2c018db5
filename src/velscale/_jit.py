"""The one place that configures Numba.

Every compiled kernel in velscale is decorated with `njit` from here: ``cache=True`` stores the machine
code on disk (``__pycache__`` beside the source, or ``NUMBA_CACHE_DIR``), so the compile is paid once
per machine and not per process. ``NUMBA_DISABLE_JIT=1`` runs the same functions as plain Python, which
is how coverage and debuggers see them: there is one implementation of each law.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar, overload

import numba

F = TypeVar("F", bound=Callable[..., Any])


@overload
def njit(func: F) -> F: ...
@overload
def njit(*, inline: str = ..., error_model: str = ...) -> Callable[[F], F]: ...
def njit(
    func: F | None = None, *, inline: str = "never", error_model: str = "python"
) -> F | Callable[[F], F]:
    """Compile `func` in nopython mode with an on-disk cache (no fastmath: results are IEEE exact).

    Use as ``@njit`` or ``@njit(inline="always", error_model="numpy")``. ``error_model="numpy"``
    lets division follow IEEE (no Python ZeroDivisionError check), which allows vectorised loops;
    ``inline="always"`` inlines a small kernel into its compiled callers (a batch loop).
    """

    def wrap(f: F) -> F:
        options: dict[str, Any] = {"inline": inline, "error_model": error_model}
        return numba.njit(cache=True, nogil=True, **options)(f)

    return wrap if func is None else wrap(func)


def source_digest(modules: Iterable[str]) -> str:
    """SHA-256 (hex) of the source files of the named modules, in order; a module that lists the
    modules its kernels come from in ``KERNEL_SOURCES`` (e.g. `velscale.scaling._kernels`, which
    re-exports kernels split over several files) brings their sources too."""
    import hashlib
    import importlib

    h = hashlib.sha256()
    for name in modules:
        mod = importlib.import_module(name)
        for part in (
            mod,
            *(importlib.import_module(m) for m in getattr(mod, "KERNEL_SOURCES", ())),
        ):
            path = getattr(part, "__file__", None)
            if path:
                with open(path, "rb") as fh:
                    h.update(fh.read())
    return h.hexdigest()


def stamp_path(func: Any) -> str | None:
    """Where `refresh_stale_cache` keeps the dependency stamp of `func` (None without a cache)."""
    index = getattr(
        getattr(getattr(func, "_cache", None), "_cache_file", None), "_index_path", None
    )
    return None if index is None else index + ".deps"


def refresh_stale_cache(callers: Iterable[Any], dependencies: Iterable[str]) -> None:
    """Flush the on-disk cache of `callers` when the source of any module in `dependencies` changed.

    Numba keys a function's cache on its own source file only, but the cached machine code also
    contains the kernels it calls from other files. A compiled function that calls across files
    registers here (once, at import of its module) with the modules it depends on; a SHA-256 of their
    sources is kept beside the first caller's cache index, and a change flushes the callers' cached
    entries so that they are recompiled against the current code. Only cache files are touched.

    Parameters
    ----------
    callers : iterable of numba dispatchers
        Compiled functions whose cached code includes other files' kernels (the first one owns the
        stamp file).
    dependencies : iterable of str
        Module names whose source the callers' machine code depends on.
    """
    import contextlib
    import os

    funcs = [f for f in callers if getattr(f, "_cache", None) is not None]
    if not funcs:  # NUMBA_DISABLE_JIT=1 or no cache: nothing to do
        return
    stamp_file = stamp_path(funcs[0])
    if stamp_file is None:
        return
    stamp = source_digest(dependencies)
    try:
        with open(stamp_file, encoding="ascii") as fh:
            if fh.read().strip() == stamp:
                return
    except OSError:
        pass
    with contextlib.suppress(OSError):
        for f in funcs:
            f._cache.flush()
        os.makedirs(os.path.dirname(stamp_file), exist_ok=True)
        with open(stamp_file, "w", encoding="ascii") as fh:
            fh.write(stamp + "\n")


_LIGHT_LOCK = threading.Lock()


@contextlib.contextmanager
def cached_code_only() -> Iterator[bool]:
    """While active, compiled functions found in Numba's on-disk cache load without its compiler.

    Numba's ``Cache.load_overload`` refreshes the target context before it reads the cache: it
    imports and installs every typing and lowering registry of its compiler (``numba.np.arraymath``,
    ``linalg``, the typed containers, ...), a large part of a fresh process's start
    (``benchmarks/bench_logs.py`` times it), and only a compile needs it. Cached machine code needs
    only Numba's runtime (NRT), which it calls into. So while this is active, a load initialises the
    NRT and reads the cache; on a miss, or any error, it hands over to Numba's own ``load_overload``
    (the refresh, then the load), so a function that is not in the cache still compiles as usual.
    The machine code and the results are the same either way.

    It relies on two private methods of ``numba.core.caching.Cache`` (``_load_overload`` and
    ``_guard_against_spurious_io_errors``) and on ``numba.core.runtime.rtsys``; where this Numba
    has not got them, nothing changes and the value is False. The class attribute it sets is
    shared by all threads (every load in the process is light while it is active); a nested use,
    from any thread, changes nothing; it may be left in another thread than the one that entered
    it (`velscale.logs._preload` enters it in its warm-up thread and leaves it in the caller's).

    Yields
    ------
    bool
        Whether the light load is active.
    """
    from numba.core import caching

    cache = caching.Cache
    usable = all(
        hasattr(cache, name)
        for name in ("load_overload", "_load_overload", "_guard_against_spurious_io_errors")
    )
    if not usable or not _LIGHT_LOCK.acquire(blocking=False):
        yield False
        return
    try:
        from numba.core.runtime import rtsys
    except ImportError:
        _LIGHT_LOCK.release()
        yield False
        return
    full = cache.load_overload

    def load_overload(self: Any, sig: Any, target_context: Any) -> Any:
        data = None
        try:
            rtsys.initialize(target_context)
            with self._guard_against_spurious_io_errors():
                data = self._load_overload(sig, target_context)
        except Exception:  # anything unexpected: Numba's own path decides
            data = None
        return data if data is not None else full(self, sig, target_context)

    setattr(cache, "load_overload", load_overload)  # noqa: B010 (a method of Numba's class)
    try:
        yield True
    finally:
        setattr(cache, "load_overload", full)  # noqa: B010
        _LIGHT_LOCK.release()
