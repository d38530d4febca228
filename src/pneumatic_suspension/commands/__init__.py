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

import os
from pathlib import Path

__all__ = ["check_output_folder"]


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
