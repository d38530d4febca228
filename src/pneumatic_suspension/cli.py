"""The ``pneumatic-suspension`` command line.

Subcommands live in :mod:`pneumatic_suspension.commands`, one module per group, each with
``register(subparsers)``. The error policy is central, here:

* a user mistake (:class:`~.scenario.ScenarioError`, ``pydantic.ValidationError``,
  ``ValueError``) prints ``error: <message>`` on stderr, no traceback, exit code 2;
* a run that left its valid region (:class:`~.simulator.SimulationError`) prints its
  message on stderr, exit code 1 (the command has written what was computed);
* ``Ctrl-C`` exits with 130;
* anything else is a bug and propagates with its traceback.

A compile on a cold numba cache (the first run after installing or editing the
package) is shown on stderr while it lasts (:func:`~._compiling.stderr_progress`).
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import importlib
import os
import sys
from collections.abc import Sequence
from typing import Any

from pydantic import ValidationError

from . import __version__
from ._compiling import set_progress, stderr_progress
from .scenario import ScenarioError, format_validation_error
from .simulator import SimulationError

#: Modules of :mod:`pneumatic_suspension.commands` whose ``register(subparsers)`` is called.
COMMAND_MODULES = ("simulate", "reproduce", "sweep", "frequency_response", "check_design")

EXIT_OK = 0
EXIT_SIMULATION = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


def _command_modules() -> list[Any]:
    """The command modules that exist (a module not written yet is skipped)."""
    modules = []
    for name in COMMAND_MODULES:
        full = f"{__package__}.commands.{name}"
        try:
            modules.append(importlib.import_module(full))
        except ModuleNotFoundError as exc:
            if exc.name != full:  # the module exists but one of its imports is missing
                raise
    return modules


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available subcommand registered."""
    from .commands import CommandParser, ExampleHelpFormatter, examples

    parser = CommandParser(
        prog="pneumatic-suspension",
        description="Quarter-car pneumatic active suspension: simulate scenarios, "
        "reproduce the paper's study, sweep parameters. COMMAND --help shows a command's "
        "options and an example.",
        epilog=examples(
            "reproduce --out results/paper",
            "simulate examples/scenarios/paper.toml --out out/paper --controller backstepping",
            "sweep examples/sweeps/robustness.toml --out out/robustness",
        ),
        formatter_class=ExampleHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(
        dest="command", metavar="COMMAND", parser_class=CommandParser
    )
    for module in _command_modules():
        module.register(subparsers)
    for sub in subparsers.choices.values():  # keep the lines of each "Example:" epilog
        sub.formatter_class = ExampleHelpFormatter
    return parser


def _error(message: str) -> None:
    """``message`` on stderr, each line prefixed with ``error: ``."""
    lines = message.strip().splitlines() or ["(no message)"]
    for line in lines:
        print(f"error: {line}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except SystemExit as exc:  # --help, --version, usage errors (argparse printed them)
        code = exc.code
        return code if isinstance(code, int) else (EXIT_OK if code is None else EXIT_USAGE)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    previous = set_progress(stderr_progress())
    try:
        return int(func(args))
    except ScenarioError as exc:
        _error(str(exc))
    except ValidationError as exc:
        _error(format_validation_error(exc))
    except SimulationError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_SIMULATION
    except ValueError as exc:
        _error(str(exc))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        set_progress(previous)
    return EXIT_USAGE


def run() -> None:
    """The ``pneumatic-suspension`` console script: :func:`main`, then the exit.

    What a normal exit runs is run (the ``atexit`` functions: logging flushed, compile
    helpers stopped, temporary folders removed; stdout and stderr flushed), then the
    process ends with ``os._exit``: without the interpreter's teardown of every module
    and of numba's compiled code, which takes longer (0.3-0.4 s of CPU) than a warm
    run's simulation. Every file a command writes is complete and closed before it
    returns (:mod:`._io`), so nothing is lost."""
    code = main()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe (| head) or stream
            stream.flush()
    atexit._run_exitfuncs()
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    run()
