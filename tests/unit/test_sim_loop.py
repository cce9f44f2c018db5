"""The compiled loop's on-disk cache is dropped when a kernel it calls changes (numba keys on one file)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from velscale.sim import _loop


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="no JIT, no cache")
def test_dependency_stamp_is_recorded_and_a_change_flushes(monkeypatch):
    index = _loop.run_chunk._cache._cache_file._index_path
    stamp_file = index + ".deps"
    original = Path(stamp_file).read_text(encoding="ascii")
    assert original.strip() == _loop._dependency_stamp()
    flushed = []
    monkeypatch.setattr(_loop.run_chunk._cache, "flush", lambda: flushed.append("loop"))
    callers = _loop._cross_file_callers()
    assert any(getattr(f, "__name__", "") == "cascade_step" for f in callers)
    for f in callers:
        monkeypatch.setattr(f._cache, "flush", lambda: flushed.append("control"))
    monkeypatch.setattr(_loop, "_dependency_stamp", lambda: "0" * 64)
    try:
        _loop._drop_stale_cache()
        assert flushed == ["loop"] + ["control"] * len(callers)
        _loop._drop_stale_cache()  # same stamp now: no second flush
        assert len(flushed) == 1 + len(callers)
    finally:
        Path(stamp_file).write_text(original, encoding="ascii")
