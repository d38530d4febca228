"""Subcommands of the ``pneumatic-suspension`` command line.

Each module listed in :data:`pneumatic_suspension.cli.COMMAND_MODULES` defines
``register(subparsers)``, which gives its subcommands to :func:`add_commands`: each a
:class:`Command` (its name, its ``arguments(p)`` and its ``func(args) -> int``, the exit
code, whose docstring is the help, description and examples), declared with the
:func:`command` decorator. Errors are not handled here: a command
raises :class:`~pneumatic_suspension.scenario.ScenarioError`, ``ValueError`` or
:class:`~pneumatic_suspension.simulator.SimulationError` and :func:`pneumatic_suspension.cli.main`
turns them into messages and exit codes.

Files are written with :mod:`pneumatic_suspension._io` (atomically; JSON always valid,
NaN and inf as ``null``), a run's files with ``SimulationResult.save``.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import math
import os
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..controllers.plugins import load_plugin, resolve_plugin
from ..metric_registry import WINDOW_NAMES, Window, resolve_window
from ..scenario import Scenario

__all__ = [
    "WINDOW_HELP",
    "Command",
    "CommandParser",
    "ExampleHelpFormatter",
    "add_commands",
    "add_seconds_option",
    "command",
    "add_force_option",
    "add_out_option",
    "add_plugin_option",
    "add_scenario_argument",
    "check_output_folder",
    "examples",
    "load_cli_plugins",
    "merge_plugins",
    "parse_window",
    "positive_float",
    "with_plugins",
]


#: The program name and the heads of an examples epilog (:func:`examples`).
_PROG = "pneumatic-suspension"
_EXAMPLE_HEADS = ("Example:", "Examples:")


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number greater than 0")
    return value


def add_scenario_argument(p: argparse.ArgumentParser) -> None:
    """The positional ``SCENARIO.toml`` (``args.scenario``, a path)."""
    p.add_argument("scenario", metavar="SCENARIO.toml", type=Path, help="scenario file")


def add_out_option(p: argparse.ArgumentParser, default: Path | None = None) -> None:
    """``--out DIR`` (``args.out``): required, or ``default`` when given (its help says
    so). The command checks it with :func:`check_output_folder` before any work."""
    if default is None:
        p.add_argument("--out", metavar="DIR", type=Path, required=True, help="output folder")
    else:
        p.add_argument(
            "--out", metavar="DIR", type=Path, default=default,
            help=f"output folder (default: {default})",
        )  # fmt: skip


def add_seconds_option(
    p: argparse.ArgumentParser,
    option: str,
    help: str,
    *,
    type: Callable[[str], float] = float,
    default: float | None = None,
) -> None:
    """A time ``option`` in seconds (``--duration``, ``--dt``: ``metavar S``; ``default``
    when not given)."""
    p.add_argument(option, metavar="S", type=type, default=default, help=help)


def add_force_option(p: argparse.ArgumentParser) -> None:
    """``--force`` (``args.force``): a sweep's folder holding another sweep's results is
    emptied instead of refused."""
    p.add_argument(
        "--force", action="store_true", help="discard the results of a different sweep in DIR"
    )


class ExampleHelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, but an ``Example:`` / ``Examples:`` epilog keeps its lines
    (the commands stay copy-pasteable); descriptions are wrapped as usual."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith(_EXAMPLE_HEADS):
            return "\n".join(indent + line for line in text.splitlines())
        return super()._fill_text(text, width, indent)


def examples(*commands: str) -> str:
    """The ``epilog`` of a subcommand: ``Example:`` and each command line, indented.

    Every subcommand has one (``tests/test_cli.py`` checks ``--help``); the command line
    sets :class:`ExampleHelpFormatter` on each subparser so the lines are kept.
    """
    head = "Example:" if len(commands) == 1 else "Examples:"
    return "\n".join([head, *(f"  {_PROG} {c}" for c in commands)])


@dataclass(frozen=True)
class Command:
    """One subcommand, ``pneumatic-suspension NAME``, documented by ``func``'s docstring.

    The docstring's first paragraph is the command's line in the command list (``help``),
    the paragraphs after it its ``--help`` description, and its last paragraph
    ``Example:`` / ``Examples:`` with one ``pneumatic-suspension ...`` command line each
    (``--help`` ends with them, kept line by line; a line ending in a backslash goes on
    on the next). ``arguments(p)`` adds the command's arguments to its subparser ``p``;
    ``func(args)`` runs it and returns the exit code. ``facts()``, if given, fills the
    ``{name}`` fields of the description (figures the code computes, e.g. from the files
    a command runs), only when ``--help`` shows it.
    """

    name: str
    arguments: Callable[[argparse.ArgumentParser], None]
    func: Callable[[argparse.Namespace], int]
    facts: Callable[[], Mapping[str, Any]] | None = None

    def _paragraphs(self) -> list[str]:
        paragraphs = inspect.cleandoc(self.func.__doc__ or "").split("\n\n")
        if len(paragraphs) < 3 or paragraphs[-1].splitlines()[0] not in _EXAMPLE_HEADS:
            raise ValueError(
                f"command {self.name}: the docstring of {self.func.__qualname__} needs a "
                "help line, a description and an Example: section"
            )
        return paragraphs

    @property
    def help(self) -> str:
        """The line of the command list (argparse %-formats it: ``%`` is escaped)."""
        return " ".join(self._paragraphs()[0].split()).replace("%", "%%")

    @property
    def description(self) -> str:
        """The description of ``--help`` (argparse re-wraps it), its fields filled."""
        text = "\n\n".join(self._paragraphs()[1:-1])
        return text.format(**self.facts()) if self.facts is not None else text

    @property
    def examples(self) -> tuple[str, ...]:
        """The example command lines, without the leading ``pneumatic-suspension``."""
        lines = self._paragraphs()[-1].splitlines()[1:]
        return tuple(" ".join(line.split()).removeprefix(f"{_PROG} ") for line in lines)


def command(
    name: str,
    arguments: Callable[[argparse.ArgumentParser], None],
    facts: Callable[[], Mapping[str, Any]] | None = None,
) -> Callable[[Callable[[argparse.Namespace], int]], Command]:
    """Decorator: the function ``func(args) -> int`` (its docstring documenting it, see
    :class:`Command`) as the subcommand ``name`` whose arguments ``arguments(p)`` adds
    (``facts``: see :class:`Command`)."""

    def declare(func: Callable[[argparse.Namespace], int]) -> Command:
        return Command(name, arguments, func, facts)

    return declare


class CommandParser(argparse.ArgumentParser):
    """argparse's parser, but a command's description may be computed when ``--help``
    asks for it (:attr:`describe`), not each time the command line starts."""

    describe: Callable[[], str] | None = None

    def format_help(self) -> str:
        if self.describe is not None:
            self.description = self.describe()
        return super().format_help()


def add_commands(subparsers: Any, *commands: Command) -> None:
    """Add a subparser for each of ``commands``: its help, description, ``Example:``
    epilog (kept line by line by :class:`ExampleHelpFormatter`), arguments and ``func``."""
    for command in commands:
        p = subparsers.add_parser(
            command.name,
            help=command.help,
            description=None if command.facts else command.description,
            epilog=examples(*command.examples),
            formatter_class=ExampleHelpFormatter,
        )
        if command.facts is not None:
            if not isinstance(p, CommandParser):  # pragma: no cover - a parser of another kind
                raise TypeError(f"{command.name}: needs CommandParser subparsers")
            p.describe = lambda command=command: command.description
        command.arguments(p)
        p.set_defaults(func=command.func)


def add_plugin_option(p: argparse.ArgumentParser) -> None:
    """``--plugin PATH_OR_MODULE`` (repeatable): import a controller of your own."""
    p.add_argument(
        "--plugin",
        metavar="PATH_OR_MODULE",
        action="append",
        default=[],
        help="a Python file or module that registers controllers, imported first "
        "(repeatable); the scenarios written name it in plugins = [...]",
    )


def load_cli_plugins(args: argparse.Namespace) -> tuple[str, ...]:
    """Import the ``--plugin`` files (relative to the current folder) and modules; returns
    them resolved (absolute paths), for the scenarios to name."""
    resolved = tuple(resolve_plugin(spec) for spec in getattr(args, "plugin", []))
    for spec in resolved:
        load_plugin(spec)
    return resolved


def merge_plugins(base: Mapping[str, Any], plugins: tuple[str, ...]) -> list[str]:
    """The plugins of a scenario dict ``base`` followed by ``plugins`` (no repeats)."""
    return list(dict.fromkeys((*base.get("plugins", ()), *plugins)))


def with_plugins(scenario: Scenario, plugins: tuple[str, ...]) -> Scenario:
    """``scenario`` naming ``plugins`` too (so the scenario it writes re-runs)."""
    if not plugins:
        return scenario
    return scenario.replace(plugins=merge_plugins(scenario.model_dump(), plugins))


#: The ``--window`` vocabulary of every command (the API's: ``"full"``, ``"steady"`` or a
#: ``(start, end)`` pair, :data:`pneumatic_suspension.metric_registry.Window`).
WINDOW_HELP = (
    "full (the whole run), steady (from metrics.steady_start) or T0 T1 (s; T0-T1, the key "
    "metrics.json uses, is accepted too)"
)


def parse_window(tokens: list[str], option: str = "--window") -> Window:
    """``["full"]``, ``["steady"]``, ``["T0", "T1"]`` or ``["T0-T1"]`` as a
    :data:`~pneumatic_suspension.metric_registry.Window` (``ValueError`` naming the
    option and the valid forms otherwise; the bounds are checked by
    :func:`~pneumatic_suspension.metric_registry.resolve_window`)."""
    given = " ".join(tokens)
    window: Window
    try:
        if len(tokens) == 1 and tokens[0] in WINDOW_NAMES:
            window = tokens[0]
        elif len(tokens) == 1 and "-" in tokens[0][1:]:
            head, tail = tokens[0].rsplit("-", 1)
            window = (float(head), float(tail))
        elif len(tokens) == 2:
            window = (float(tokens[0]), float(tokens[1]))
        else:
            raise ValueError
        resolve_window(window, 0.0)
    except ValueError as exc:
        why = f" ({str(exc).split(': ', 1)[-1]})" if str(exc) else ""
        raise ValueError(f"{option} {given}: not a window{why}; use {WINDOW_HELP}") from None
    return window


#: What the commands that write figures and a report import only once their runs are done.
PLOT_MODULES = ("matplotlib.figure", "matplotlib.backends.backend_agg", "jinja2")


def prefetch(modules: tuple[str, ...] = PLOT_MODULES) -> threading.Thread:
    """Import ``modules`` on a background thread while the command runs (the compiled
    loop and numba's compile of it leave the other core mostly idle), so the figures
    later do not wait for them; a module that fails to import is left to the code that
    needs it to report. Returns the (daemon) thread."""

    def run() -> None:
        for name in modules:
            try:
                importlib.import_module(name)
            except Exception:  # noqa: BLE001  (reported by the code that imports it)
                return

    thread = threading.Thread(target=run, name="prefetch-imports", daemon=True)
    thread.start()
    return thread


def check_output_folder(out: Path, option: str = "--out") -> None:
    """Refuse (ValueError) an output folder that cannot be created or written, before
    any work: ``out`` is a file, or its nearest existing ancestor is not a writable
    directory."""
    if out.exists():
        if not out.is_dir():
            raise ValueError(f"{option} {out}: exists and is not a directory")
        if not os.access(out, os.W_OK | os.X_OK):
            raise ValueError(f"{option} {out}: the folder is not writable")
        return
    parent = out.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{option} {out}: cannot create it, {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {out}: cannot create it, {parent} is not writable")
