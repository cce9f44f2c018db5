"""Atomic file output: all or nothing, ordinary permissions."""

from __future__ import annotations

import os
import stat

import pytest

from velscale.io import atomic_path, atomic_write_bytes, atomic_write_text


def test_write_creates_folder_and_replaces(tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "a" / "b.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert atomic_write_bytes(p, b"\x00\x01").read_bytes() == b"\x00\x01"
    assert sorted(x.name for x in p.parent.iterdir()) == ["b.txt"]  # no temporary left behind


def test_failure_keeps_the_old_file(tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "keep.txt"
    p.write_text("saved by the user")

    def write_then_fail() -> None:
        with atomic_path(p) as tmp:
            tmp.write_text("half")
            raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        write_then_fail()
    assert p.read_text() == "saved by the user"
    assert [x.name for x in tmp_path.iterdir()] == ["keep.txt"]


def test_permissions_follow_umask(tmp_path) -> None:  # type: ignore[no-untyped-def]
    old = os.umask(0o022)
    try:
        p = atomic_write_text(tmp_path / "m.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


def test_temporary_keeps_the_suffix(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with atomic_path(tmp_path / "r.npz") as tmp:
        assert tmp.suffix == ".npz"
        assert tmp.parent == tmp_path
        tmp.write_bytes(b"z")
    assert (tmp_path / "r.npz").read_bytes() == b"z"
