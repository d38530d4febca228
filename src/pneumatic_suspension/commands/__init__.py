"""Subcommands of the ``pneumatic-suspension`` command line.

Each module listed in :data:`pneumatic_suspension.cli.COMMAND_MODULES` defines
``register(subparsers)``, which adds its subparsers; each subparser sets
``func=callable(args) -> int`` (the exit code). Errors are not handled here: a command
raises :class:`~pneumatic_suspension.scenario.ScenarioError`, ``ValueError`` or
:class:`~pneumatic_suspension.simulator.SimulationError` and :func:`pneumatic_suspension.cli.main`
turns them into messages and exit codes.

The helpers below are shared by the commands: JSON that is always valid (NaN and inf as
``null``, numpy values as Python ones), written atomically.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..result import atomic_write

__all__ = ["jsonable", "write_json"]


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy values as Python ones and non-finite floats as ``None``."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [jsonable(v) for v in obj.tolist()]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(path: Path, data: Any) -> Path:
    """Write ``data`` as indented, strictly valid JSON (atomically); returns ``path``."""
    text = json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n"
    atomic_write(path, lambda f: f.write(text))
    return path
