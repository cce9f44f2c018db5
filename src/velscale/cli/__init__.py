"""Command-line interface ``velscale`` (also ``python -m velscale``).

This module is glue only: each group of subcommands lives in its own module with a
``register(subparsers)`` function that adds its parsers and sets ``func`` (``args -> int``). Errors a
user can cause end with a one-line message on stderr and a non-zero exit code.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from velscale import __version__
from velscale.errors import VelscaleError

# Subcommand modules, in the order their commands appear in --help.
_MODULES = (
    "velscale.cli.scaling_cmds",
    "velscale.cli.simulation_cmds",
    "velscale.cli.experiment_cmds",
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="velscale",
        description=(
            "Velocity and acceleration scaling of commanded signals in a cascaded VFO-ADR controller "
            "(Łakomy & Michałek). Run 'velscale COMMAND --help' for the options of a command."
        ),
    )
    parser.add_argument("--version", action="version", version=f"velscale {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # that group is not part of this build
                continue
            raise
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return the exit code (0 ok, 1 runtime error, 2 bad input or usage)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except (VelscaleError, ValueError) as exc:
        print(f"velscale {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"velscale {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"velscale {args.command}: interrupted", file=sys.stderr)
        return 130
