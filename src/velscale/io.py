"""File output that never destroys a user's file: the output rules of velscale, in one place.

Every file velscale writes goes through `atomic_path` (or `atomic_write_text` / `atomic_write_bytes`),
which applies these rules:

1. **Never over an input.** An output that is the same file as an input of the run (same device and
   inode, through symlinks and hard links) is refused with `SameFileError` naming both paths. Inputs
   are declared with `reading` (the CLI declares every ``IN`` argument of a command).
2. **Regular files are replaced atomically**: the data goes to a temporary file in the destination's
   folder, which is renamed over the destination (`os.replace`) only when the writer succeeded; on
   failure or interrupt it is removed and the old file is kept. A replaced file keeps its
   permission bits; a new one gets ``0o666 & ~umask``.
3. **A symlink is written through**: the file it points to is replaced, the link stays.
4. **A non-regular file is never renamed over**: a FIFO or character device (``/dev/null``) is
   opened and written in place, and so are the process's own streams (``/dev/stdout``,
   ``/dev/stderr``, ``/dev/fd/N``); ``-`` means standard output. The data is first written to a
   temporary file in the system's temporary folder, so a failing writer sends nothing. A folder, a
   block device or a socket is refused.
5. **Errors name the user's path**, never the temporary one.

Observers of writes (`WriteGuard`: the CLI's results-folder manifest, the input check) are
installed with `guarded`; they see every destination before and after it is written.

A results folder written by the CLI holds a manifest `MANIFEST` (see `velscale.cli._rundir`);
`warn_if_incomplete` warns when a file is loaded from a folder whose run did not complete.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import json
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import threading
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Protocol

from velscale.errors import ValidationError

__all__ = [
    "MANIFEST",
    "STDOUT",
    "IncompleteRunWarning",
    "SameFileError",
    "WriteGuard",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_not_input",
    "guarded",
    "is_stdout",
    "note_written",
    "read_manifest",
    "reading",
    "same_file",
    "stdout_stream",
    "warn_if_incomplete",
]

#: The output path meaning standard output (``-o -``).
STDOUT = "-"

#: File name of a results folder's manifest (written by the CLI, read by `warn_if_incomplete`).
MANIFEST = "velscale-run.json"

_FD_PATH = re.compile(
    r"^/(?:dev/(?P<std>stdin|stdout|stderr)|dev/fd/(?P<fd>\d+)|proc/(?P<pid>self|\d+)/fd/(?P<pfd>\d+))$"
)


class SameFileError(ValidationError):
    """An output is the same file as an input of the run (it would destroy the input)."""


class IncompleteRunWarning(UserWarning):
    """A file was loaded from a results folder whose run is not recorded as complete."""


class WriteGuard(Protocol):
    """Something that watches the files written inside a `guarded` block.

    ``before_write(dest)`` runs before the writer starts (it may raise to refuse the write);
    ``after_write(dest)`` after the file is in place. `dest` is the resolved destination (symlinks
    followed); ``display`` is the path as the user gave it.
    """

    def before_write(self, dest: Path, display: str) -> None: ...

    def after_write(self, dest: Path, display: str) -> None: ...


_GUARDS: contextvars.ContextVar[tuple[WriteGuard, ...]] = contextvars.ContextVar(
    "velscale_io_guards", default=()
)
_STDOUT: contextvars.ContextVar[IO[bytes] | None] = contextvars.ContextVar(
    "velscale_io_stdout", default=None
)


@contextlib.contextmanager
def guarded(guard: WriteGuard) -> Iterator[WriteGuard]:
    """Install `guard` for the writes done inside the block (nested guards all apply)."""
    token = _GUARDS.set((*_GUARDS.get(), guard))
    try:
        yield guard
    finally:
        _GUARDS.reset(token)


@contextlib.contextmanager
def stdout_stream(stream: IO[bytes]) -> Iterator[None]:
    """Inside the block, writes to ``-`` or ``/dev/stdout`` go to `stream` (binary).

    The CLI uses this when a command's data goes to standard output while its messages are sent to
    stderr (``sys.stdout`` redirected).
    """
    token = _STDOUT.set(stream)
    try:
        yield
    finally:
        _STDOUT.reset(token)


# ---------------------------------------------------------------------------- same-file check
def _identity(path: str | os.PathLike[str]) -> tuple[int, int] | None:
    """(device, inode) of the file `path` leads to (symlinks followed), None if there is none."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """True when `a` and `b` are one file (same device and inode, through symlinks and hard links)."""
    ids = []
    for p in (a, b):
        fd = _destination(os.fspath(p))[1]
        ids.append(_fd_identity(fd) if fd is not None else _identity(p))
    return ids[0] is not None and ids[0] == ids[1]


@dataclass(frozen=True, slots=True)
class _Inputs:
    """The inputs of a run, identified by (device, inode) when they were declared."""

    files: tuple[tuple[str, tuple[int, int]], ...]

    def before_write(self, dest: Path, display: str) -> None:
        fd = _destination(display)[1]
        ident = _fd_identity(fd) if fd is not None else _identity(dest)
        if ident is None:
            return
        for name, ident_in in self.files:
            if ident == ident_in:
                raise SameFileError(
                    f"output {display!r} is the same file as input {name!r}; writing it would "
                    "destroy the input (choose another output path)"
                )

    def after_write(self, dest: Path, display: str) -> None:
        return None


@contextlib.contextmanager
def reading(paths: Iterable[str | os.PathLike[str]]) -> Iterator[None]:
    """Declare the input files of the work done inside the block: no output may replace them.

    Only regular files are protected (a terminal, FIFO or device read as input cannot be destroyed
    by writing to it); paths that do not exist (yet) are ignored. The check is by device and inode,
    so a symlink or a hard link to an input is the input.
    """
    files = []
    for p in paths:
        if os.fspath(p) == STDOUT:
            continue
        try:
            st = os.stat(p)
        except (OSError, ValueError):
            continue
        if stat.S_ISREG(st.st_mode):
            files.append((os.fspath(p), (st.st_dev, st.st_ino)))
    with guarded(_Inputs(tuple(files))):
        yield


def check_not_input(
    output: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str]]
) -> None:
    """Raise `SameFileError` (naming both paths) when `output` is the same file as one of `inputs`."""
    shown = os.fspath(output)
    dest, _ = _destination(shown)
    with reading(inputs):
        for guard in _GUARDS.get():
            if isinstance(guard, _Inputs):
                guard.before_write(dest, shown)


# ---------------------------------------------------------------------------- destinations
def _fd_of(path: str | os.PathLike[str]) -> int | None:
    """The file descriptor a path names (``-``, ``/dev/stdout``, ``/dev/fd/N``, ``/proc/self/fd/N``)."""
    text = os.fspath(path)
    if text == STDOUT:
        return 1
    m = _FD_PATH.match(os.path.normpath(os.path.abspath(text)))
    if m is None:
        return None
    if m["std"]:
        return ("stdin", "stdout", "stderr").index(m["std"])
    if m["pid"] is not None and m["pid"] != "self" and int(m["pid"]) != os.getpid():
        return None  # another process's descriptor: an ordinary path
    return int(m["fd"] or m["pfd"])


def _fd_identity(fd: int) -> tuple[int, int] | None:
    try:
        st = os.fstat(fd)
    except OSError:
        return None
    return st.st_dev, st.st_ino


def is_stdout(path: str | os.PathLike[str] | None) -> bool:
    """True when `path` names standard output (``-``, ``/dev/stdout``, ``/dev/fd/1``, a link to one)."""
    return path is not None and _destination(os.fspath(path))[1] == 1


def _resolve(shown: str) -> Path:
    """The destination `shown` leads to: symlinks followed (a dangling link gives its target)."""
    try:
        return Path(os.path.realpath(shown, strict=False))
    except OSError as exc:  # e.g. a symlink loop
        raise OSError(exc.errno, exc.strerror, shown) from None


def _destination(shown: str) -> tuple[Path, int | None]:
    """Where a write to `shown` goes: (resolved path, None), or (path, fd) for a process stream.

    Symlinks are followed one at a time, so that a link to ``/dev/stdout`` (itself a link to
    ``/proc/self/fd/1``) is recognised as the stream rather than resolved to a pipe's pseudo-name.
    """
    if shown == STDOUT:
        return Path(shown), 1
    p = os.path.abspath(shown)
    for _ in range(40):  # the kernel's own limit on symlink hops
        fd = _fd_of(p)
        if fd is not None:
            return Path(p), fd
        if not os.path.islink(p):
            break
        target = os.readlink(p)
        p = os.path.join(os.path.realpath(os.path.dirname(p)), target)
        p = os.path.normpath(p) if os.path.isabs(target) else p
    return _resolve(shown), None


def _user_error(exc: OSError, shown: str, hidden: Iterable[str | os.PathLike[str]]) -> OSError:
    """`exc` with every temporary or resolved path replaced by the user's path `shown`."""
    names = {os.fspath(h) for h in hidden}
    fn, fn2 = exc.filename, exc.filename2
    if (fn is None or os.fspath(fn) in names) and (fn2 is None or os.fspath(fn2) in names):
        if exc.errno is None:
            return exc
        new = type(exc)(exc.errno, exc.strerror, shown)
        new.__cause__ = None
        return new
    return exc


def _kind(dest: Path, shown: str) -> str:
    """``"file"`` (replace atomically), ``"inplace"`` (FIFO, character device) or an error."""
    try:
        st = os.stat(dest)
    except FileNotFoundError:
        return "file"
    except NotADirectoryError:
        raise NotADirectoryError(
            errno.ENOTDIR, "a part of the path is not a folder", shown
        ) from None
    except OSError as exc:
        raise _user_error(exc, shown, [dest]) from None
    mode = st.st_mode
    if stat.S_ISREG(mode):
        return "file"
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(errno.EISDIR, "is a folder; give a file path", shown)
    if stat.S_ISFIFO(mode) or stat.S_ISCHR(mode):
        return "inplace"
    what = (
        "a block device"
        if stat.S_ISBLK(mode)
        else "a socket"
        if stat.S_ISSOCK(mode)
        else "not a regular file"
    )
    raise OSError(
        errno.EINVAL,
        f"is {what}; velscale writes regular files, FIFOs, character devices and standard streams",
        shown,
    )


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path for the writer; put its content at `path` when the block succeeds.

    Parameters
    ----------
    path : path-like
        Final destination (see the module docstring for the rules): a regular file (replaced
        atomically; its folder is created if missing), a symlink (written through), a FIFO,
        character device or standard stream (written in place), or ``-`` for standard output.
    suffix : str, optional
        Suffix of the temporary file (some writers, e.g. ``numpy.savez``, look at it); defaults to the
        destination's suffix.

    Raises
    ------
    SameFileError
        `path` is the same file as a declared input (`reading`).
    IsADirectoryError, OSError
        The destination is a folder, block device or socket, or cannot be written; the message
        names `path` as given, never the temporary file.
    """
    shown = os.fspath(path)
    dest, fd = _destination(shown)
    kind = "stream" if fd is not None else _kind(dest, shown)
    guards = _GUARDS.get()
    for guard in guards:
        guard.before_write(dest, shown)
    tmp_suffix = (
        (dest.suffix if kind != "stream" else Path(shown).suffix) if suffix is None else suffix
    )
    if kind == "file":
        try:
            dest.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _user_error(exc, shown, [dest.parent, *dest.parents]) from None
        folder = str(dest.parent)
    else:
        folder = tempfile.gettempdir()
    # SIGINT/SIGTERM wait while the temporary file is created and until the clean-up below guards it
    # (an interrupt in between would leave it behind); the handler then runs inside the `try`
    blocked = _block_interrupts()
    try:
        tfd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=tmp_suffix, dir=folder)
    except OSError as exc:  # the error names the temporary file: name the destination instead
        _unblock(blocked)
        raise type(exc)(exc.errno, exc.strerror, shown) from None
    tmp = Path(tmp_name)
    try:
        _unblock(blocked)
        try:
            mode = stat.S_IMODE(os.stat(dest).st_mode) if kind == "file" else None
        except FileNotFoundError:
            mode = None
        os.fchmod(tfd, (0o666 & ~_umask()) if mode is None else mode)
        os.close(tfd)
        yield tmp
        if kind == "file":
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, dest)
        else:
            _copy_in_place(tmp, shown, dest, fd)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise _user_error(exc, shown, [tmp, dest]) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    finally:
        if kind != "file":
            with contextlib.suppress(OSError):
                tmp.unlink()
    for guard in guards:
        guard.after_write(dest, shown)


_INTERRUPTS = {signal.SIGINT, signal.SIGTERM}


def _block_interrupts() -> set[int] | None:
    """Block SIGINT and SIGTERM in this (main) thread; the previous mask, or None where unsupported."""
    if threading.current_thread() is not threading.main_thread():
        return None
    try:
        return set(signal.pthread_sigmask(signal.SIG_BLOCK, _INTERRUPTS))
    except (AttributeError, OSError, ValueError):  # a platform without pthread_sigmask
        return None


def _unblock(previous: set[int] | None) -> None:
    """Restore the mask of `_block_interrupts`; a signal that arrived meanwhile is handled now."""
    if previous is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _copy_in_place(tmp: Path, shown: str, dest: Path, fd: int | None) -> None:
    """Send the finished temporary file to a stream or special file, without replacing it."""
    with open(tmp, "rb") as src:
        if fd == 1:
            out = _STDOUT.get()
            if out is None:
                sys.stdout.flush()
                out = sys.stdout.buffer
            shutil.copyfileobj(src, out)
            out.flush()
        elif fd is not None:
            if fd == 2:
                sys.stderr.flush()
            while chunk := src.read(1 << 16):
                view = memoryview(chunk)
                while view:
                    view = view[os.write(fd, view) :]
        else:
            with open(dest, "wb") as sink:  # a FIFO blocks here until a reader opens it
                shutil.copyfileobj(src, sink)


def note_written(path: str | os.PathLike[str]) -> None:
    """Tell the installed write guards that `path` was written by other means (e.g. a worker process).

    The results-folder manifest then lists it like a file written through `atomic_path`.
    """
    shown = os.fspath(path)
    dest, _ = _destination(shown)
    for guard in _GUARDS.get():
        guard.after_write(dest, shown)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write `text` (UTF-8) to `path` by the rules of `atomic_path` and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write `data` to `path` by the rules of `atomic_path` and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


# ---------------------------------------------------------------------------- results folders
def read_manifest(folder: str | os.PathLike[str]) -> dict[str, object] | None:
    """The manifest of a results folder (`MANIFEST`), or None when there is none or it is unreadable."""
    try:
        data = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def warn_if_incomplete(path: str | os.PathLike[str]) -> None:
    """Warn (`IncompleteRunWarning`) when `path` lies in a results folder whose run did not complete.

    Folders without a manifest (written by hand or by other tools) are not checked.
    """
    folder = Path(path).parent
    manifest = read_manifest(folder)
    if manifest is None:
        return
    state = manifest.get("state")
    if state != "complete":
        words = manifest.get("command")
        command = " ".join(map(str, words)) if isinstance(words, list | tuple) else ""
        warnings.warn(
            f"{os.fspath(path)}: the run that wrote {os.fspath(folder)} is recorded as {state!r}, "
            f"not 'complete' ({command}; see {os.fspath(folder / MANIFEST)}): its results may be "
            "partial or mixed with another run's",
            IncompleteRunWarning,
            stacklevel=3,
        )
