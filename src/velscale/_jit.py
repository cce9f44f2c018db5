"""The one place that configures Numba.

Every compiled kernel in velscale is decorated with `njit` from here: ``cache=True`` stores the machine
code on disk (``__pycache__`` beside the source, or ``NUMBA_CACHE_DIR``), so the compile is paid once
per machine and not per process. ``NUMBA_DISABLE_JIT=1`` runs the same functions as plain Python, which
is how coverage and debuggers see them: there is one implementation of each law.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])


def njit(func: F) -> F:
    """Compile `func` in nopython mode with an on-disk cache (no fastmath: results are IEEE exact)."""
    return numba.njit(cache=True, nogil=True)(func)  # type: ignore[return-value]
