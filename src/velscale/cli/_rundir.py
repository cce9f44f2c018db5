"""A results folder (``--out DIR``) as one unit: an exclusive lock and a manifest for each run.

For the whole run, `RunDir` holds an exclusive ``fcntl.flock`` on the folder itself (no lock file);
a second run into the same folder is refused at once with `FolderBusyError` (on a file system
without ``flock`` the run goes on unlocked). It keeps the manifest
`velscale.io.MANIFEST` (``velscale-run.json``) up to date::

    {"format": "velscale-run", "format_version": 1, "command": ["velscale", "simulate", ...],
     "cwd": "...", "velscale_version": "0.1.0", "pid": 1234, "started": "...Z", "ended": null,
     "state": "running", "message": "", "files": ["paper-simulation_I.npz", ...]}

``state`` is ``running`` while the run works, then ``complete``, ``interrupted`` (a signal) or
``failed`` (an error; e.g. the partial result of a diverged simulation is listed). ``files`` lists,
relative to the folder, every file the run wrote, updated after each one, so an interrupted run
still says exactly what it left.

A folder whose manifest lists files that still exist holds another run's outputs: it is refused
(`FolderInUseError`) unless ``overwrite``; then exactly the files that manifest lists are removed,
just before this run writes its first file (so a run that fails on its input leaves the old results
alone). In a folder without a manifest, an existing file is never replaced without ``overwrite``.
A run that fails or is interrupted before writing anything leaves the folder as it found it.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import fcntl
import json
import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from velscale import __version__
from velscale.errors import ValidationError
from velscale.io import MANIFEST, atomic_write_text, read_manifest

__all__ = ["FolderBusyError", "FolderInUseError", "RunDir"]


class FolderBusyError(OSError):
    """Another run holds the lock of the results folder (a runtime condition: exit 1)."""


class FolderInUseError(ValidationError):
    """The results folder holds another run's outputs and ``--overwrite`` was not given (exit 2)."""


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


class RunDir:
    """The lock and manifest of one run writing into `path` (a context manager; see the module doc).

    Parameters
    ----------
    path : path-like
        The results folder (created if missing; removed again if the run writes nothing).
    command : sequence of str
        The command line recorded in the manifest.
    overwrite : bool
        Replace another run's outputs (the files its manifest lists) and existing files.
    resume : bool
        Continue the previous run of the folder (``velscale sweep --resume``): its files are kept,
        listed in this run's manifest and may be rewritten; nothing is refused or removed.
    resumable : bool
        The command can continue a run (it has ``--resume``): a refusal says so.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        command: Sequence[str],
        *,
        overwrite: bool,
        resume: bool = False,
        resumable: bool = False,
    ):
        self.path = Path(path)
        self.resume = resume
        self.resumable = resumable
        self.shown = os.fspath(path)
        self.command = list(command)
        self.overwrite = overwrite
        self.files: list[str] = []
        self.state = "running"
        self._fd: int | None = None
        self._created = False
        self._old: dict[str, Any] | None = None
        self._old_files: list[Path] = []
        self._cleared = False
        self._real: Path | None = None
        self._manifest: dict[str, Any] = {}
        self._forced: str | None = None
        self._started = False

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> RunDir:
        if not self.path.is_dir():
            try:
                self.path.mkdir(parents=True)
                self._created = True
            except FileExistsError:
                if not self.path.is_dir():
                    raise NotADirectoryError(
                        errno.ENOTDIR, "exists and is not a folder", self.shown
                    ) from None
        self._fd = os.open(self.path, os.O_RDONLY | os.O_DIRECTORY)
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = read_manifest(self.path) or {}
            os.close(self._fd)
            self._fd = None
            who = f" (pid {other.get('pid')}, started {other.get('started')})" if other else ""
            raise FolderBusyError(
                errno.EBUSY,
                f"another velscale run is writing into this folder{who}; wait for it to end or "
                "choose another --out",
                self.shown,
            ) from None
        except OSError:  # a file system without flock (some network mounts): run unlocked
            pass
        try:
            self._real = Path(os.path.realpath(self.path))
            self._check_previous()
            self._manifest = {
                "format": "velscale-run",
                "format_version": 1,
                "command": self.command,
                "cwd": os.getcwd(),
                "velscale_version": __version__,
                "pid": os.getpid(),
                "started": _now(),
                "ended": None,
                "state": "running",
                "message": "",
                "files": list(self.files),
            }
            self._write_manifest()
            self._started = True
        except BaseException:  # e.g. interrupted right here: leave the folder as it was
            if self._started:
                self._restore()
            elif self._created:
                with contextlib.suppress(OSError):
                    self.path.rmdir()
            self._release()
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            if self._forced is not None:
                self.state = self._forced
            elif exc_type is None:
                self.state = "complete"
            elif issubclass(exc_type, KeyboardInterrupt):
                self.state = "interrupted"
            else:
                self.state = "failed"
            if not self.files and not self._cleared:
                self._restore()  # nothing written (failed, interrupted, a dry run): as it was
            else:
                self._manifest.update(
                    state=self.state,
                    ended=_now(),
                    message="" if exc is None else f"{type(exc).__name__}: {exc}",
                )
                self._write_manifest()
        finally:
            self._release()

    def mark_interrupted(self) -> None:
        """Record that the command stopped early on a signal it handled itself (e.g. ``loop``)."""
        self._forced = "interrupted"

    # ------------------------------------------------------------------ WriteGuard
    def _inside(self, dest: Path) -> str | None:
        """`dest` relative to the folder when it lies inside it."""
        assert self._real is not None
        try:
            rel = dest.relative_to(self._real)
        except ValueError:
            return None
        return rel.as_posix()

    def before_write(self, dest: Path, display: str) -> None:
        rel = self._inside(dest)
        if rel is None or rel == MANIFEST:
            if rel == MANIFEST:
                raise FolderInUseError(f"{display!r}: {MANIFEST} is the run's manifest")
            return
        if self.overwrite and not self._cleared:
            self._clear_old()
        if rel in self.files or not dest.exists():
            return
        if self.overwrite:
            return
        raise FolderInUseError(
            f"{display!r} exists and was not written by this run; give --overwrite to replace it "
            f"or choose another folder than {self.shown!r}"
        )

    def after_write(self, dest: Path, display: str) -> None:
        rel = self._inside(dest)
        if rel is None or rel == MANIFEST or rel in self.files:
            return
        self.files.append(rel)
        self._manifest["files"] = list(self.files)
        self._write_manifest()

    # ------------------------------------------------------------------ helpers
    def _check_previous(self) -> None:
        old = read_manifest(self.path)
        if old is None:
            if (self.path / MANIFEST).exists():
                raise FolderInUseError(
                    f"{self.shown}: {MANIFEST} is not a readable velscale manifest; remove it or "
                    "choose another folder"
                )
            return
        self._old = old
        names = old.get("files") or []
        files = []
        for name in names if isinstance(names, list) else []:
            p = self.path / str(name)
            # only plain names inside the folder: a manifest cannot make --overwrite delete elsewhere
            if (
                isinstance(name, str)
                and not os.path.isabs(name)
                and ".." not in Path(name).parts
                and (p.is_file() or p.is_symlink())
            ):
                files.append(p)
        self._old_files = files
        if self.resume:  # the same run, continued: its files stay and stay listed
            self.files = [p.relative_to(self.path).as_posix() for p in files]
            self._old_files = []
            return
        if files and not self.overwrite:
            given = old.get("command")
            command = " ".join(str(c) for c in given) if isinstance(given, list) else "?"
            raise FolderInUseError(
                f"{self.shown!r} holds the outputs of another run ({command!r}, "
                f"{old.get('state')}, started {old.get('started')}; {len(files)} file(s) listed in "
                f"{MANIFEST}); "
                + ("pass --resume to continue it, " if self.resumable else "")
                + "give --overwrite to replace them or choose another folder"
            )

    def _clear_old(self) -> None:
        for p in self._old_files:
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
        self._cleared = True

    def _write_manifest(self) -> None:
        from velscale import io

        # the manifest bypasses the write guards (it is this guard's own file)
        token = io._GUARDS.set(())
        try:
            atomic_write_text(self.path / MANIFEST, json.dumps(self._manifest, indent=2) + "\n")
        finally:
            io._GUARDS.reset(token)

    def _restore(self) -> None:
        """Undo the manifest of a run that wrote nothing (put the previous one back)."""
        if self._old is not None:
            self._manifest = self._old
            self._write_manifest()
        else:
            with contextlib.suppress(FileNotFoundError):
                (self.path / MANIFEST).unlink()
        if self._created:
            with contextlib.suppress(OSError):
                self.path.rmdir()

    def _release(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None
