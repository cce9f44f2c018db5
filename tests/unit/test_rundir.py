"""`velscale.cli._rundir.RunDir`: the lock and manifest of a results folder (issue 12)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from velscale.cli._rundir import FolderBusyError, FolderInUseError, RunDir
from velscale.io import MANIFEST, atomic_write_text, guarded


def _manifest(folder: Path) -> dict:  # type: ignore[type-arg]
    return json.loads((folder / MANIFEST).read_text(encoding="utf-8"))


def test_second_run_into_a_locked_folder_is_refused(tmp_path: Path) -> None:
    with RunDir(tmp_path, ["velscale", "a"], overwrite=False):
        with pytest.raises(FolderBusyError, match="another velscale run") as info:
            RunDir(tmp_path, ["velscale", "b"], overwrite=True).__enter__()
        assert info.value.filename == str(tmp_path)
        assert _manifest(tmp_path)["state"] == "running"
    # released: a new run may take it (the first wrote nothing: the folder is left as it was found)
    assert not (tmp_path / "velscale-run.json").exists()
    with RunDir(tmp_path, ["velscale", "c"], overwrite=False):
        pass


def test_manifest_lists_each_file_as_it_is_written(tmp_path: Path) -> None:
    out = tmp_path / "d"
    with RunDir(out, ["velscale", "x"], overwrite=False) as rd, guarded(rd):
        atomic_write_text(out / "a.json", "{}")
        assert _manifest(out)["files"] == ["a.json"]
        assert _manifest(out)["state"] == "running"
        atomic_write_text(out / "sub" / "b.txt", "b")
        atomic_write_text(tmp_path / "elsewhere.txt", "not in the folder")
    m = _manifest(out)
    assert m["state"] == "complete"
    assert m["files"] == ["a.json", "sub/b.txt"]
    assert m["ended"] is not None
    assert m["pid"] > 0


def test_failed_run_that_wrote_nothing_leaves_the_folder_as_it_was(tmp_path: Path) -> None:
    out = tmp_path / "new"
    with pytest.raises(RuntimeError), RunDir(out, ["velscale", "x"], overwrite=False):
        raise RuntimeError("bad input")
    assert not out.exists()


def test_overwrite_never_deletes_outside_the_folder(tmp_path: Path) -> None:
    out = tmp_path / "d"
    out.mkdir()
    victim = tmp_path / "precious.txt"
    victim.write_text("keep", encoding="utf-8")
    (out / "old.txt").write_text("old", encoding="utf-8")
    (out / MANIFEST).write_text(json.dumps({"state": "complete", "files": [
        "../precious.txt", str(victim), "old.txt"]}), encoding="utf-8")  # fmt: skip
    with RunDir(out, ["velscale", "x"], overwrite=True) as rd, guarded(rd):
        atomic_write_text(out / "new.txt", "new")
    assert victim.read_text(encoding="utf-8") == "keep"
    assert sorted(p.name for p in out.iterdir()) == ["new.txt", MANIFEST]


def test_unreadable_manifest_is_refused(tmp_path: Path) -> None:
    (tmp_path / MANIFEST).write_text("not json", encoding="utf-8")
    with pytest.raises(FolderInUseError, match="not a readable velscale manifest"):
        RunDir(tmp_path, ["velscale", "x"], overwrite=False).__enter__()


def test_a_file_written_by_other_means_can_be_listed(tmp_path: Path) -> None:
    from velscale.io import note_written

    with RunDir(tmp_path, ["velscale", "sweep"], overwrite=False) as rd, guarded(rd):
        (tmp_path / "worker_0.npz").write_bytes(b"PK")  # e.g. written by a worker process
        note_written(tmp_path / "worker_0.npz")
    assert _manifest(tmp_path)["files"] == ["worker_0.npz"]
