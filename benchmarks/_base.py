"""What the side-by-side benchmarks share: this checkout, a base checkout beside it, and the machine.

A refactor proves itself against a base commit (``git worktree add --detach /tmp/base-x <commit>``):
the same code runs in a child process of each checkout (``PYTHONPATH=<checkout>/src``, the
checkout as working directory), so each side loads its own velscale and its own Numba cache.

`add_base_option` and `base_tree` give every benchmark the same ``--base`` option: required, except
with ``--quick`` (the CI smoke run), where the base is this checkout. `run_in` runs code in a checkout
and returns its standard output; `Worker` keeps one process of a checkout alive and answers a line
per request (for figures that must not pay the start-up and the cache load every round).
`machine` is the header line every figure is printed under, with the load average beside it.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np

#: The checkout these benchmarks belong to (the "new" side).
HERE = Path(__file__).resolve().parents[1]


def add_base_option(ap: argparse.ArgumentParser) -> None:
    """``--base DIR``: the checkout of the base commit (`base_tree` checks it)."""
    ap.add_argument(
        "--base",
        type=Path,
        default=None,
        help="checkout of the base commit (default with --quick: this checkout, a smoke run)",
    )


def base_tree(ap: argparse.ArgumentParser, args: argparse.Namespace) -> Path:
    """The resolved ``--base`` (a checkout, or its ``src`` folder as some benchmarks took it);
    without it, this checkout with ``--quick``, else a usage error."""
    if args.base is None:
        if not getattr(args, "quick", False):
            ap.error("--base is required (a checkout of the base commit)")
        return HERE
    base = Path(args.base).resolve()
    if base.name == "src" and (base / "velscale").is_dir():
        base = base.parent
    if not (base / "src" / "velscale").is_dir():
        ap.error(f"--base {args.base}: not a velscale checkout (no src/velscale)")
    return base


def checkout_env(tree: Path) -> dict[str, str]:
    """The environment of a child process that imports the velscale of `tree`."""
    return dict(os.environ, PYTHONPATH=str(tree / "src"))


def run_in(tree: Path, argv: list[str]) -> str:
    """Run ``python <argv>`` in the checkout `tree`; its standard output (an error if it fails)."""
    out = subprocess.run(
        [sys.executable, *argv],
        env=checkout_env(tree),
        cwd=tree,
        check=True,
        capture_output=True,
        text=True,
    )
    return out.stdout


class Worker:
    """A long-lived ``python -c code`` of one checkout: `ask` sends a line, returns the reply line."""

    def __init__(self, tree: Path, code: str) -> None:
        self.tree = tree
        self.proc = subprocess.Popen(
            [sys.executable, "-c", code],
            env=checkout_env(tree),
            cwd=tree,
            text=True,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
        )

    def ask(self, line: str) -> str:
        """Send `line` and return the worker's next line of output."""
        assert self.proc.stdin is not None
        assert self.proc.stdout is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline()

    def close(self) -> None:
        """End the worker (closing its input) and wait for it."""
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait(timeout=60)


def load_average() -> str:
    """The 1-, 5- and 15-minute load averages, e.g. ``"3.71, 2.62, 1.66"``."""
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def machine() -> str:
    """Processor, CPUs, Python and numpy versions and the load average now, for a figure's header."""
    return (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python "
        f"{platform.python_version()}, numpy {np.__version__}; load average {load_average()}"
    )
