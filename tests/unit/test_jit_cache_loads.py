"""`velscale._jit.cached_code_only`: cached machine code loads without Numba's compiler registries,
a function missing from the cache still compiles, and Numba's class is left as it was."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from numba.core import caching

from velscale._jit import cached_code_only

_KERNEL = """
import numpy as np
from numba import njit


@njit(cache=True)
def kernel(x):
    out = np.empty_like(x)  # an allocation: the cached code calls into Numba's runtime (NRT)
    for i in range(x.shape[0]):
        out[i] = x[i] * x[i] + 1.0
    return out
"""

_RUN = (
    "import sys; sys.path.insert(0, {folder!r}); import numpy as np; "
    "from velscale._jit import cached_code_only\n"
    "with cached_code_only() as light:\n"
    "    import kern\n"
    "    y = kern.kernel(np.arange(5.0))\n"
    "s = kern.kernel.stats\n"
    "print(light, sum(s.cache_hits.values()), sum(s.cache_misses.values()), "
    "'numba.np.arraymath' in sys.modules, ','.join(map(repr, y.tolist())))"
)


def _fresh(folder: Path, cache: Path) -> list[str]:
    """light, hits, misses, registries loaded, result — of one fresh process."""
    out = subprocess.run(
        [sys.executable, "-c", _RUN.format(folder=str(folder))],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
        env={**os.environ, "NUMBA_CACHE_DIR": str(cache)},
    )
    return out.stdout.strip().splitlines()[-1].split()


def test_a_miss_compiles_as_usual_and_a_hit_loads_without_the_compilers_registries(
    tmp_path: Path,
) -> None:
    (tmp_path / "kern.py").write_text(textwrap.dedent(_KERNEL), encoding="utf-8")
    cache = tmp_path / "cache"
    result = ",".join(repr(float(v * v + 1.0)) for v in range(5))
    # not in the cache: Numba's own path (the registries, the compile, the save)
    assert _fresh(tmp_path, cache) == ["True", "0", "1", "True", result]
    # in the cache: loaded and run without the compiler's registries, same numbers
    assert _fresh(tmp_path, cache) == ["True", "1", "0", "False", result]


def test_numba_is_restored_after_use_and_a_nested_use_changes_nothing() -> None:
    full = caching.Cache.load_overload
    with cached_code_only() as light:
        assert light
        patched = caching.Cache.load_overload
        assert patched is not full
        with cached_code_only() as inner:
            assert not inner
            assert caching.Cache.load_overload is patched
        assert caching.Cache.load_overload is patched
    assert caching.Cache.load_overload is full


def test_it_is_restored_when_the_body_raises() -> None:
    full = caching.Cache.load_overload
    with pytest.raises(RuntimeError, match="boom"), cached_code_only():
        raise RuntimeError("boom")
    assert caching.Cache.load_overload is full


def test_a_numba_without_the_private_methods_is_left_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delattr(caching.Cache, "_load_overload")
    full = caching.Cache.load_overload
    with cached_code_only() as light:
        assert not light
        assert caching.Cache.load_overload is full
