"""Command-line interface ``velscale`` (also ``python -m velscale``).

This module is glue only: each group of subcommands lives in its own module with a
``register(subparsers)`` function that adds its parsers and sets ``func`` (``args -> int``); argument
types shared by those modules are in `velscale.cli._args` (e.g. ``out_dir`` for ``--out DIR``).
Errors a user can cause end with a one-line message on stderr and one of these exit codes:

- 0: success;
- 1: a runtime failure: the simulation diverged (`velscale.errors.DivergenceError`; the partial
  result is kept where the command says so), memory ran out, or an output could not be written;
- 2: bad input or usage: unknown options (argparse), an invalid value, scenario or configuration
  (`velscale.errors.ValidationError`, `ConfigError`), or an input file that does not exist or is a
  folder;
- 130: interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from velscale import __version__
from velscale.errors import DivergenceError, VelscaleError

# Subcommand modules, in the order their commands appear in --help.
_MODULES = (
    "velscale.cli.scaling_cmds",
    "velscale.cli.simulation_cmds",
    "velscale.cli.experiment_cmds",
    "velscale.cli.sweep_cmds",
)

#: Exit codes of `main` (also in ``velscale --help``).
EXIT_OK, EXIT_RUNTIME, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130

_EPILOG = """\
exit codes:
  0    success
  1    runtime failure: the simulation diverged (partial result kept), out of memory,
       or an output could not be written
  2    bad input or usage: invalid option, value, scenario or config file, or an input
       file that does not exist
  130  interrupted
"""


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="velscale",
        description=(
            "Velocity and acceleration scaling of commanded signals in a cascaded VFO-ADR controller "
            "(Łakomy & Michałek). Run 'velscale COMMAND --help' for the options of a command."
        ),
        epilog=_EPILOG,
        formatter_class=_Formatter,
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


class _Formatter(argparse.HelpFormatter):
    """Wraps the description as usual but prints the epilog (the exit-code table) as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text == _EPILOG:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return the exit code (see the module docstring: 0 ok, 1 runtime failure,
    2 bad input or usage, 130 interrupted)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_INPUT
    prefix = f"velscale {args.command}"
    try:
        return int(args.func(args) or 0)
    except DivergenceError as exc:  # runtime, not bad input: caught before VelscaleError
        print(f"{prefix}: error: {exc}", file=sys.stderr)
        return EXIT_RUNTIME
    except (VelscaleError, ValueError) as exc:
        print(f"{prefix}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except (FileNotFoundError, IsADirectoryError) as exc:  # an input to read is missing / a folder
        print(f"{prefix}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as exc:
        print(f"{prefix}: error: {exc}", file=sys.stderr)
        return EXIT_RUNTIME
    except MemoryError as exc:
        detail = f" ({exc})" if str(exc) else ""
        print(f"{prefix}: error: out of memory{detail}", file=sys.stderr)
        return EXIT_RUNTIME
    except KeyboardInterrupt:
        print(f"{prefix}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
