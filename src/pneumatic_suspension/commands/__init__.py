"""Subcommands of the ``pneumatic-suspension`` command line.

Each module listed in :data:`pneumatic_suspension.cli.COMMAND_MODULES` defines
``register(subparsers)``, which adds its subparsers; each subparser sets
``func=callable(args) -> int`` (the exit code). Errors are not handled here: a command
raises :class:`~pneumatic_suspension.scenario.ScenarioError`, ``ValueError`` or
:class:`~pneumatic_suspension.simulator.SimulationError` and :func:`pneumatic_suspension.cli.main`
turns them into messages and exit codes.

The commands share :func:`~pneumatic_suspension.result.write_json` (always valid JSON,
NaN and inf as ``null``, written atomically).
"""

from __future__ import annotations

from ..result import jsonable, write_json

__all__ = ["jsonable", "write_json"]
