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


# ---------------------------------------------------------------------------- output rules (issue 12)
def test_same_file_through_symlink_and_hard_link(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from velscale.io import same_file

    src = tmp_path / "log.csv"
    src.write_text("t,u\n")
    (tmp_path / "link.csv").symlink_to(src)
    os.link(src, tmp_path / "hard.csv")
    (tmp_path / "other.csv").write_text("t,u\n")
    assert same_file(src, tmp_path / "link.csv")
    assert same_file(tmp_path / "hard.csv", tmp_path / "link.csv")
    assert not same_file(src, tmp_path / "other.csv")
    assert not same_file(src, tmp_path / "missing.csv")


@pytest.mark.parametrize("name", ["log.csv", "link.csv", "hard.csv"])
def test_write_over_a_declared_input_is_refused(tmp_path, name: str) -> None:  # type: ignore[no-untyped-def]
    from velscale.io import SameFileError, reading

    src = tmp_path / "log.csv"
    src.write_text("the user's log")
    (tmp_path / "link.csv").symlink_to(src)
    os.link(src, tmp_path / "hard.csv")
    with reading([src]), pytest.raises(SameFileError) as info:
        atomic_write_text(tmp_path / name, "scaled")
    assert name in str(info.value)
    assert "log.csv" in str(info.value)
    assert src.read_text() == "the user's log"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hard.csv", "link.csv", "log.csv"]


def test_symlinked_output_is_written_through(tmp_path) -> None:  # type: ignore[no-untyped-def]
    target = tmp_path / "data" / "real.csv"
    target.parent.mkdir()
    target.write_text("old")
    link = tmp_path / "out.csv"
    link.symlink_to(target)
    atomic_write_text(link, "new")
    assert link.is_symlink()
    assert os.readlink(link) == str(target)
    assert target.read_text() == "new"
    assert sorted(p.name for p in target.parent.iterdir()) == ["real.csv"]


def test_dangling_symlink_creates_its_target(tmp_path) -> None:  # type: ignore[no-untyped-def]
    link = tmp_path / "out.csv"
    link.symlink_to("made.csv")
    atomic_write_text(link, "x")
    assert link.is_symlink()
    assert (tmp_path / "made.csv").read_text() == "x"


def test_replaced_file_keeps_its_permissions(tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "private.csv"
    p.write_text("a")
    p.chmod(0o600)
    atomic_write_text(p, "b")
    assert stat.S_IMODE(p.stat().st_mode) == 0o600
    assert p.read_text() == "b"


def test_fifo_output_is_written_in_place(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)  # a reader, so that the writer can open
    try:
        atomic_write_bytes(fifo, b"through the pipe")
        assert os.read(reader, 1000) == b"through the pipe"
    finally:
        os.close(reader)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)  # still a FIFO, not replaced by a file
    assert list((tmp_path / "tmp").iterdir()) == []  # the temporary is gone


def test_dash_writes_to_the_given_stdout_stream(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import io as _io

    from velscale.io import is_stdout, stdout_stream

    sink = _io.BytesIO()
    with stdout_stream(sink):
        atomic_write_text("-", "a,b\n")
    assert sink.getvalue() == b"a,b\n"
    assert is_stdout("-")
    assert is_stdout("/dev/stdout")
    assert is_stdout("/dev/fd/1")
    (tmp_path / "l").symlink_to("/dev/stdout")
    assert is_stdout(tmp_path / "l")
    assert not is_stdout(tmp_path / "x")
    assert not is_stdout("/dev/fd/2")


def test_folder_output_error_names_the_users_path(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "odir").mkdir()
    with pytest.raises(IsADirectoryError) as info:
        atomic_write_text("odir", "x")
    assert info.value.filename == "odir"
    assert ".odir." not in str(info.value)
    assert list((tmp_path / "odir").iterdir()) == []


def test_temporary_file_failure_names_the_users_path(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    def denied(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise PermissionError(13, "Permission denied", str(tmp_path / ".x.npz.abc123.npz"))

    monkeypatch.setattr("tempfile.mkstemp", denied)
    with pytest.raises(PermissionError) as info:
        atomic_write_bytes(tmp_path / "x.npz", b"z")
    assert info.value.filename == str(tmp_path / "x.npz")
    assert ".x.npz." not in str(info.value)


def test_writer_error_names_the_users_path(tmp_path) -> None:  # type: ignore[no-untyped-def]
    def fail() -> None:
        with atomic_path(tmp_path / "r.npz") as tmp:
            raise OSError(28, "No space left on device", str(tmp))

    with pytest.raises(OSError, match="No space left") as info:
        fail()
    assert info.value.filename == str(tmp_path / "r.npz")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores folder permissions")
def test_read_only_folder_error_names_the_users_path(tmp_path) -> None:  # type: ignore[no-untyped-def]
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(PermissionError) as info:
            atomic_write_bytes(ro / "x.npz", b"z")
    finally:
        ro.chmod(0o700)
    assert info.value.filename == str(ro / "x.npz")


def test_socket_output_is_refused(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import socket

    monkeypatch.chdir(tmp_path)  # a short relative name: AF_UNIX paths are limited to ~100 bytes
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind("s.sock")
        with pytest.raises(OSError, match="is a socket") as info:
            atomic_write_text("s.sock", "x")
    assert info.value.filename == "s.sock"
    assert stat.S_ISSOCK(os.lstat(tmp_path / "s.sock").st_mode)


def test_write_guards_see_each_destination(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from velscale.io import guarded

    seen: list[tuple[str, str]] = []

    class Spy:
        def before_write(self, dest, display):  # type: ignore[no-untyped-def]
            seen.append(("before", display))

        def after_write(self, dest, display):  # type: ignore[no-untyped-def]
            seen.append(("after", display))

    with guarded(Spy()):
        atomic_write_text(tmp_path / "a.txt", "x")
    atomic_write_text(tmp_path / "b.txt", "x")  # outside the block: not seen
    assert seen == [("before", str(tmp_path / "a.txt")), ("after", str(tmp_path / "a.txt"))]


def test_reading_a_stream_does_not_forbid_writing_to_it(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    from velscale.io import reading

    fifo = tmp_path / "in.fifo"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    try:
        with reading([fifo]):  # a FIFO (or a terminal) given as input holds nothing to destroy
            atomic_write_text(fifo, "x")
        assert os.read(reader, 10) == b"x"
    finally:
        os.close(reader)
