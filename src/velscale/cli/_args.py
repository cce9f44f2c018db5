"""Argument types shared by the CLI command modules (argparse ``type=`` callables).

A type raises `argparse.ArgumentTypeError`, so argparse reports ``argument --out: ...`` and exits
with code 2 (bad usage) before any work starts.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["out_dir"]


def out_dir(text: str) -> Path:
    """An output folder for ``--out DIR``: not empty, and not an existing non-folder.

    An empty ``--out ""`` would silently write into the current directory, so it is refused; the
    folder itself may not exist yet (commands create it when they write).
    """
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty (give a folder, e.g. --out results)")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a folder")
    return path
