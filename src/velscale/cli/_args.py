"""Argument types shared by the CLI command modules (argparse ``type=`` callables).

A type raises `argparse.ArgumentTypeError`, so argparse reports ``argument --out: ...`` and exits
with code 2 (bad usage) before any work starts.

The types also *declare* a command's files to the dispatcher (`velscale.cli.main`), which finds them
among the parser's arguments and applies the output rules of `velscale.io` with no code in the
command:

- `in_file` — a file the command reads: no output of the run may replace it;
- `out_file` — a single output file (``-o OUT``): refused before any work when it is the same file
  as an input; ``-`` sends the data to standard output (the command's messages then go to stderr);
- `out_dir` — a results folder (``--out DIR``): the run takes its lock and keeps its manifest
  (`velscale.cli._rundir.RunDir`), and the dispatcher adds ``--overwrite`` to the command.
"""

from __future__ import annotations

import argparse
import os
import stat
from pathlib import Path

from velscale.io import STDOUT

__all__ = ["in_file", "out_dir", "out_file"]


def in_file(text: str) -> Path:
    """An input file (``IN.csv``, ``--config FILE``): not empty; it is read (and checked) by the command."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty (give a file)")
    return Path(text)


def out_file(text: str) -> Path:
    """A single output file (``-o OUT``): not empty, not a folder; ``-`` means standard output.

    An existing regular file is replaced atomically, a symlink written through, a FIFO or character
    device written in place (see `velscale.io`).
    """
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty (give a file, or - for stdout)")
    if text == STDOUT:
        return Path(STDOUT)
    try:
        st = os.stat(text)
    except OSError:
        return Path(text)  # does not exist yet (or cannot be examined: the write will say why)
    if stat.S_ISDIR(st.st_mode):
        raise argparse.ArgumentTypeError(
            f"{text!r} is a folder; give a file path (or - for stdout)"
        )
    if stat.S_ISBLK(st.st_mode) or stat.S_ISSOCK(st.st_mode):
        raise argparse.ArgumentTypeError(
            f"{text!r} is a {'block device' if stat.S_ISBLK(st.st_mode) else 'socket'}; give a "
            "regular file, a FIFO, a character device or - for stdout"
        )
    return Path(text)


def out_dir(text: str) -> Path:
    """An output folder for ``--out DIR``: not empty, and not an existing non-folder.

    An empty ``--out ""`` would silently write into the current directory, so it is refused; the
    folder itself may not exist yet (the run creates it, and removes it again if it writes nothing).
    """
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty (give a folder, e.g. --out results)")
    if text == STDOUT:
        raise argparse.ArgumentTypeError(
            "'-' (stdout) is for single-file outputs (-o); give a folder, e.g. --out results"
        )
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a folder")
    return path
