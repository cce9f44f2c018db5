"""The compiled loop's on-disk cache is dropped when a kernel it calls changes (numba keys on one file)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from velscale import _jit
from velscale.sim import _loop


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="no JIT, no cache")
def test_dependency_stamp_is_recorded_and_a_change_flushes(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    stamp_file = _jit.stamp_path(_loop.run_chunk)
    assert stamp_file is not None
    original = Path(stamp_file).read_text(encoding="ascii")
    assert original.strip() == _jit.source_digest(_loop._DEPENDENCIES)
    flushed: list[str] = []
    monkeypatch.setattr(_loop.run_chunk._cache, "flush", lambda: flushed.append("loop"))
    try:
        _jit.refresh_stale_cache([_loop.run_chunk], _loop._DEPENDENCIES)
        assert flushed == []  # sources unchanged: the cache is kept
        _jit.refresh_stale_cache([_loop.run_chunk], ("velscale.errors",))  # another digest
        assert flushed == ["loop"]
        _jit.refresh_stale_cache([_loop.run_chunk], ("velscale.errors",))  # recorded now
        assert flushed == ["loop"]
    finally:
        Path(stamp_file).write_text(original, encoding="ascii")


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="no JIT, no cache")
def test_control_kernels_register_their_own_functions() -> None:
    from velscale.control import _kernels as ck

    stamps = [_jit.stamp_path(f) for f in vars(ck).values() if _jit.stamp_path(f)]
    recorded = [p for p in stamps if p and Path(p).exists()]
    assert len(recorded) == 1  # one stamp for the module, beside one of its own functions
    assert "control" in recorded[0]
