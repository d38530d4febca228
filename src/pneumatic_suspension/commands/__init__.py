"""Subcommands of the ``pneumatic-suspension`` command line.

Each module listed in :data:`pneumatic_suspension.cli.COMMAND_MODULES` defines
``register(subparsers)``, which adds its subparsers; each subparser sets
``func=callable(args) -> int`` (the exit code). Errors are not handled here: a command
raises :class:`~pneumatic_suspension.scenario.ScenarioError`, ``ValueError`` or
:class:`~pneumatic_suspension.simulator.SimulationError` and :func:`pneumatic_suspension.cli.main`
turns them into messages and exit codes.

Files are written with :mod:`pneumatic_suspension._io` (atomically; JSON always valid,
NaN and inf as ``null``), a run's files with ``SimulationResult.save``.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..controllers.interface import load_plugin, resolve_plugin
from ..metric_registry import WINDOW_NAMES, Window, resolve_window
from ..scenario import Scenario

__all__ = [
    "WINDOW_HELP",
    "ExampleHelpFormatter",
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
        if text.startswith(("Example:", "Examples:")):
            return "\n".join(indent + line for line in text.splitlines())
        return super()._fill_text(text, width, indent)


def examples(*commands: str) -> str:
    """The ``epilog`` of a subcommand: ``Example:`` and each command line, indented.

    Every subcommand has one (``tests/test_cli.py`` checks ``--help``); the command line
    sets :class:`ExampleHelpFormatter` on each subparser so the lines are kept.
    """
    head = "Example:" if len(commands) == 1 else "Examples:"
    return "\n".join([head, *(f"  pneumatic-suspension {c}" for c in commands)])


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
