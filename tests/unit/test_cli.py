"""`velscale.cli`: exit codes of `main` (module docstring, --help epilog) and the shared argument types."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import pytest

from velscale import cli
from velscale.cli import simulation_cmds
from velscale.cli._args import out_dir
from velscale.errors import ConfigError, DivergenceError, ValidationError


def _failing(exc: BaseException) -> Callable[[argparse.Namespace], int]:
    def cmd(args: argparse.Namespace) -> int:
        raise exc

    return cmd


@pytest.mark.parametrize(
    ("exc", "code", "text"),
    [
        (DivergenceError("diverged at t = 7 s", t=7.0), 1, "diverged at t = 7 s"),
        (
            MemoryError("Unable to allocate 728. TiB"),
            1,
            "out of memory (Unable to allocate 728. TiB)",
        ),
        (MemoryError(), 1, "out of memory"),
        (PermissionError(13, "Permission denied", "out/x.npz"), 1, "Permission denied"),
        (FileNotFoundError(2, "No such file or directory", "x.toml"), 2, "No such file"),
        (IsADirectoryError(21, "Is a directory", "cfg"), 2, "Is a directory"),
        (ValidationError("dt = -1 must be > 0 (s)"), 2, "dt = -1 must be > 0 (s)"),
        (ConfigError("s.toml: unknown key 'gains.kp'"), 2, "unknown key 'gains.kp'"),
        (ValueError("bad"), 2, "bad"),
        (KeyboardInterrupt(), 130, "interrupted"),
    ],
)
def test_exit_codes(
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    exc: BaseException,
    code: int,
    text: str,
) -> None:
    monkeypatch.setattr(simulation_cmds, "_cmd_simulate", _failing(exc))
    assert cli.main(["simulate", "--out", str(tmp_path)]) == code
    err = capsys.readouterr().err
    assert err.startswith("velscale simulate: ")
    assert text in err
    assert len(err.strip().splitlines()) == 1


def test_no_command_is_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([]) == 2
    assert "usage: velscale" in capsys.readouterr().err


def test_help_documents_the_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        cli.main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "exit codes:" in out
    for line in ("  0    success", "  1    runtime failure", "  2    bad input or usage", "  130"):
        assert line in out
    for code in ("0: success", "1: a runtime failure", "2: bad input or usage", "130: interrupted"):
        assert code in (cli.__doc__ or "")


@pytest.mark.parametrize("text", ["", " ", "\t"])
def test_out_dir_rejects_empty(text: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="must not be empty"):
        out_dir(text)


def test_out_dir_accepts_new_and_existing_folders_but_not_files(tmp_path: Path) -> None:
    assert out_dir(str(tmp_path)) == tmp_path
    assert out_dir(str(tmp_path / "new" / "sub")) == tmp_path / "new" / "sub"
    f = tmp_path / "f.txt"
    f.write_text("x", encoding="utf-8")
    with pytest.raises(argparse.ArgumentTypeError, match="exists and is not a folder"):
        out_dir(str(f))
