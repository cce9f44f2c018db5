"""`velscale._memory`: a run's estimate against the memory the OS says is available (issue 12)."""

from __future__ import annotations

from pathlib import Path

import pytest

from velscale import _memory
from velscale._memory import InsufficientMemoryError, check_fits, format_bytes


def test_meminfo_available_is_read_in_kib(tmp_path: Path) -> None:
    info = tmp_path / "meminfo"
    info.write_text("MemTotal:       24000000 kB\nMemFree:  100 kB\nMemAvailable:   23000000 kB\n")
    assert _memory._meminfo_available(info) == 23_000_000 * 1024
    info.write_text("MemTotal: 1 kB\n")
    assert _memory._meminfo_available(info) is None
    assert _memory._meminfo_available(tmp_path / "missing") is None


def test_available_bytes_reads_the_os() -> None:
    avail = _memory.available_bytes()
    if Path("/proc/meminfo").exists():
        assert avail is not None
        assert avail > 0


def test_check_fits_refuses_with_both_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VELSCALE_MEMORY_AVAILABLE", raising=False)
    monkeypatch.setattr(_memory, "available_bytes", lambda: 23_000_000_000)
    check_fits(22e9, "a run")  # fits
    with pytest.raises(InsufficientMemoryError) as info:
        check_fits(26.2e9, "simulation 'x' (40937500 control samples)", hint="shorten t_end")
    msg = str(info.value)
    assert "26.2 GB" in msg
    assert "23 GB" in msg
    assert "shorten t_end" in msg
    assert info.value.needed == 26_200_000_000
    assert info.value.available == 23_000_000_000
    assert isinstance(info.value, MemoryError)


def test_check_fits_passes_when_the_os_does_not_say(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VELSCALE_MEMORY_AVAILABLE", raising=False)
    monkeypatch.setattr(_memory, "available_bytes", lambda: None)
    check_fits(1e18, "anything")


def test_environment_override(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VELSCALE_MEMORY_AVAILABLE", "1e6")
    with pytest.raises(InsufficientMemoryError, match="VELSCALE_MEMORY_AVAILABLE"):
        check_fits(2e6, "a run")


def test_format_bytes() -> None:
    assert format_bytes(26.2e9) == "26.2 GB"
    assert format_bytes(1500) == "1.5 kB"
    assert format_bytes(12) == "12 B"
