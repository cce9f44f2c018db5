"""Command-line interface ``velscale`` (also ``python -m velscale``).

This module is glue only: each group of subcommands lives in its own module with a
``register(subparsers)`` function that adds its parsers and sets ``func`` (``args -> int``); argument
types shared by those modules are in `velscale.cli._args`. Those types also declare a command's
files: the dispatcher (`main`) finds every `in_file`, `out_file` and `out_dir` argument of a
command and applies the output rules of `velscale.io` (no output over an input, ``-o -`` to stdout)
and, for each ``--out DIR``, the results-folder lock and manifest of `velscale.cli._rundir` (it
adds ``--overwrite`` to such a command). SIGINT and SIGTERM are handled from the first line of
`main`, before any heavy import. Errors a user can cause end with a one-line message on stderr and
one of these exit codes:

- 0: success;
- 1: a runtime failure: the simulation diverged (`velscale.errors.DivergenceError`; the partial
  result is kept where the command says so), memory ran out or a run would not fit in the memory
  available, an output could not be written, or the results folder is locked by another run;
- 2: bad input or usage: unknown options (argparse), an invalid value, scenario or configuration
  (`velscale.errors.ValidationError`, `ConfigError`), an input file that does not exist or is a
  folder, an output that is the same file as an input or is a folder, a results folder holding
  another run's outputs (without ``--overwrite``);
- 3: ``velscale loop`` only: a step overran its period;
- 130: interrupted (SIGINT, Ctrl-C); 143: terminated (SIGTERM) — 128 + the signal number, at any
  moment (imports included): temporary files are removed, one line says what was kept, a results
  folder's manifest says ``interrupted``;
- 141: standard output was closed early (``velscale ... | head -0``): the command stops quietly,
  as a program killed by SIGPIPE would (128 + 13).
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import importlib
import os
import signal
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from velscale import __version__
from velscale.cli import _signals
from velscale.errors import DivergenceError, VelscaleError

# Subcommand modules, in the order their commands appear in --help.
_MODULES = (
    "velscale.cli.scaling_cmds",
    "velscale.cli.simulation_cmds",
    "velscale.cli.experiment_cmds",
    "velscale.cli.guard_cmds",
    "velscale.cli.sweep_cmds",
)

#: Exit codes of `main` (also in ``velscale --help``).
EXIT_OK, EXIT_RUNTIME, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
#: Exit code when standard output was closed early (128 + SIGPIPE).
EXIT_BROKEN_PIPE = 141

_EPILOG = """\
exit codes:
  0    success
  1    runtime failure: the simulation diverged (partial result kept), out of memory
       or too little memory available, an output could not be written, or the
       results folder is locked by another run
  2    bad input or usage: invalid option, value, scenario or config file, an input
       file that does not exist, an output that is an input or a folder, or a results
       folder holding another run's outputs (give --overwrite)
  3    loop: a step overran its period
  130  interrupted (SIGINT, Ctrl-C); 143: terminated (SIGTERM)
  141  standard output closed early (e.g. | head)

outputs: an output is never the same file as an input; files are replaced atomically,
a symlink is written through, a FIFO or device is written in place, -o - is stdout.
--out DIR holds velscale-run.json (command, times, state, files) and is locked while
a run writes into it.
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
    _declare_files(sub)
    return parser


class _Formatter(argparse.HelpFormatter):
    """Wraps the description as usual but prints the epilog (the exit-code table) as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text == _EPILOG:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


# ---------------------------------------------------------------------------- declared files
@dataclass(frozen=True, slots=True)
class _Files:
    """The ``dest`` names of a command's `in_file`, `out_file` and `out_dir` arguments."""

    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    folders: tuple[str, ...] = ()


def _declare_files(sub: Any) -> None:
    """Record on every subparser which arguments are its input files, output files and folders."""
    from velscale.cli._args import in_file, out_dir, out_file

    seen: set[int] = set()
    for parser in sub.choices.values():
        if id(parser) in seen:  # an alias
            continue
        seen.add(id(parser))
        kinds: dict[Any, list[str]] = {in_file: [], out_file: [], out_dir: []}
        for action in parser._actions:
            if action.type in kinds:
                kinds[action.type].append(action.dest)
        files = _Files(tuple(kinds[in_file]), tuple(kinds[out_file]), tuple(kinds[out_dir]))
        if files.folders and not any(a.dest == "overwrite" for a in parser._actions):
            parser.add_argument(
                "--overwrite",
                action="store_true",
                help="replace the outputs of a previous run in the folder (exactly the files its "
                "velscale-run.json lists) and existing files the run writes",
            )
        parser.set_defaults(_velscale_files=files)


@dataclass
class _Journal:
    """Every file written during the command (a `velscale.io.WriteGuard`), for the interrupt line."""

    written: list[str] = field(default_factory=list)
    folders: list[Any] = field(default_factory=list)  # the RunDir of each --out
    outputs: list[str] = field(default_factory=list)

    def before_write(self, dest: Path, display: str) -> None:
        return None

    def after_write(self, dest: Path, display: str) -> None:
        self.written.append(display)

    def kept(self) -> str:
        """What an interrupted run leaves: one clause for the interrupt line."""
        parts = []
        for rd in self.folders:
            if rd.files:
                names = ", ".join(rd.files)
                parts.append(
                    f"kept {len(rd.files)} file(s) in {rd.shown}: {names} ({rd.shown}/"
                    f"velscale-run.json says the run was interrupted)"
                )
        in_folders = {os.path.join(rd.shown, f) for rd in self.folders for f in rd.files}
        others = [
            w
            for w in self.written
            if os.path.normpath(w) not in {os.path.normpath(x) for x in in_folders}
        ]
        if others:
            parts.append("wrote " + ", ".join(others))
        if not parts:
            unchanged = [o for o in self.outputs if o != "-"]
            parts.append(
                "nothing written" + (f" ({', '.join(unchanged)} unchanged)" if unchanged else "")
            )
        return "; ".join(parts)


def _dispatch(args: argparse.Namespace, command_line: list[str], journal: _Journal) -> int:
    """Run the command inside the output rules: inputs protected, results folders locked."""
    from velscale import io
    from velscale.cli._rundir import RunDir

    files: _Files = getattr(args, "_velscale_files", _Files())
    inputs = [v for d in files.inputs if (v := getattr(args, d, None)) is not None]
    outputs = [v for d in files.outputs if (v := getattr(args, d, None)) is not None]
    folders = [v for d in files.folders if (v := getattr(args, d, None)) is not None]
    journal.outputs = [os.fspath(o) for o in outputs]
    for out in outputs:  # before any work: exit 2 naming both paths
        io.check_not_input(out, inputs)
    with contextlib.ExitStack() as stack:
        stack.enter_context(io.reading(inputs))
        stack.enter_context(io.guarded(journal))
        for folder in folders:
            rd = stack.enter_context(
                RunDir(
                    folder,
                    command_line,
                    overwrite=bool(getattr(args, "overwrite", False)),
                    resume=bool(getattr(args, "resume", False)),
                    resumable=hasattr(args, "resume"),
                )
            )
            stack.enter_context(io.guarded(rd))
            journal.folders.append(rd)
        if any(io.is_stdout(o) for o in outputs):  # the data goes to stdout, messages to stderr
            stack.enter_context(io.stdout_stream(sys.stdout.buffer))
            stack.enter_context(contextlib.redirect_stdout(sys.stderr))
        code = int(args.func(args) or 0)
        if _signals.received() is not None:  # the command stopped early and reported (loop)
            for rd in journal.folders:
                rd.mark_interrupted()
        return code


def _say(prefix: str, text: str) -> None:
    with contextlib.suppress(OSError, ValueError):
        print(f"{prefix}: {text}", file=sys.stderr)


def _signal_name(signum: int | None) -> str:
    return signal.Signals(signum).name if signum is not None else "SIGINT"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return the exit code (see the module docstring: 0 ok, 1 runtime failure,
    2 bad input or usage, 3 loop overrun, 130/143 interrupted, 141 stdout closed)."""
    with _signals.handled():  # first: an interrupt during the imports below is handled too
        if argv is None:  # the console script or ``python -m velscale``: a process of its own
            single_thread_blas(os.environ, sys.modules)
        command_line = ["velscale", *(sys.argv[1:] if argv is None else list(argv))]
        prefix = "velscale"
        journal = _Journal()
        try:
            parser = build_parser()
            try:
                args = parser.parse_args(argv)
            except SystemExit:  # --help, --version, usage errors: flush here, so that a closed
                sys.stdout.flush()  # stdout is handled below rather than at the interpreter's exit
                raise
            if getattr(args, "func", None) is None:
                parser.print_help(sys.stderr)
                return EXIT_INPUT
            prefix = f"velscale {args.command}"
            code = _dispatch(args, command_line, journal)
            sys.stdout.flush()  # inside the try: a closed stdout is reported here, not at exit
            signum = _signals.received()
            if signum is not None:
                _say(
                    prefix,
                    f"interrupted by {_signal_name(signum)}; the report above covers "
                    f"the run until then; {journal.kept()}",
                )
                return _signals.exit_code(signum)
            return code
        except BrokenPipeError:
            # the reader of stdout went away (| head): stop quietly, as on SIGPIPE; point stdout at
            # /dev/null so that the interpreter's final flush does not complain either
            with contextlib.suppress(Exception):
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, sys.stdout.fileno())
            return EXIT_BROKEN_PIPE
        except KeyboardInterrupt as exc:  # SIGINT or SIGTERM (`_signals.Interrupted`), or Ctrl-C
            signum = getattr(exc, "signum", None) or _signals.received()
            _say(prefix, f"interrupted by {_signal_name(signum)}; {journal.kept()}")
            return _signals.exit_code(signum)
        except DivergenceError as exc:  # runtime, not bad input: caught before VelscaleError
            _say(prefix, f"error: {exc}")
            return EXIT_RUNTIME
        except (VelscaleError, ValueError) as exc:
            _say(prefix, f"error: {exc}")
            return EXIT_INPUT
        except (FileNotFoundError, IsADirectoryError, NotADirectoryError) as exc:
            # an input to read is missing or a folder; an output path that is a folder
            _say(prefix, f"error: {exc}")
            return EXIT_INPUT
        except OSError as exc:
            _say(prefix, f"error: {exc}")
            return EXIT_RUNTIME
        except MemoryError as exc:
            from velscale._memory import InsufficientMemoryError

            if isinstance(exc, InsufficientMemoryError):
                _say(prefix, f"error: {exc}")
            else:
                detail = f" ({exc})" if str(exc) else ""
                _say(prefix, f"error: out of memory{detail}")
            return EXIT_RUNTIME
        finally:
            if argv is None:  # the console script or ``python -m velscale``: the process ends next
                _freeze_for_exit()


#: Environment variables that set the thread count of numpy's bundled OpenBLAS.
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")


def single_thread_blas(environ: Any, modules: Any) -> bool:
    """Let numpy's OpenBLAS run on one thread in this process (``OPENBLAS_NUM_THREADS=1``), unless
    the user set its thread count (`BLAS_THREADS`) or numpy is imported already (too late).

    The CLI's work is compiled kernels and pyarrow, never numpy's BLAS; but at import numpy starts
    OpenBLAS's worker threads, which poll for work before they sleep: CPU on a second core at
    every start (compare the user time of ``python -c "import numpy"`` with and without
    ``OPENBLAS_NUM_THREADS=1``), just when ``velscale scale`` reads its log on one core and loads
    its kernels on the other (`velscale.logs._preload`, ``benchmarks/bench_logs.py``). Child
    processes (a sweep's workers) inherit the setting: one BLAS thread per process is also what a
    process pool wants. Returns whether the setting was made.
    """
    if "numpy" in modules or any(name in environ for name in BLAS_THREADS):
        return False
    environ["OPENBLAS_NUM_THREADS"] = "1"
    return True


def _freeze_for_exit() -> None:
    """Move every object into the garbage collector's permanent generation: the interpreter's
    shutdown then does not traverse them (Numba's registries and the loaded kernels are a large
    object graph, whose walk ``benchmarks/bench_logs.py`` saw in a ``velscale scale``). Only for a
    process that ends after `main` (`main` called without `argv`); atexit handlers still run."""
    gc.freeze()
