"""Low-level file writing shared by the library and the command line.

Nothing here knows about scenarios or results: :func:`atomic_write` (a file appears
whole or not at all), :func:`jsonable` and :func:`write_json` (strictly valid JSON,
non-finite floats as ``null``) and :func:`staged_folder` (a set of files that appear
together in a folder, or none of them, if writing any one fails).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["atomic_write", "jsonable", "staged_folder", "write_json", "write_text"]


def _honour_umask(path: str | Path, mode: int) -> None:
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, mode & ~umask)  # mkstemp/mkdtemp create 0600/0700


def atomic_write(path: Path, write: Any, mode: str = "w") -> None:
    """Write through a temporary file in the same folder, then rename over ``path``.

    ``write(f)`` gets the open temporary file (text for ``mode="w"``, binary for
    ``"wb"``); if it raises, ``path`` is untouched and the temporary file is removed.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode) as f:
            write(f)
        _honour_umask(tmp, 0o666)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically; returns ``path``."""
    atomic_write(path, lambda f: f.write(text))
    return path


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
    return write_text(path, json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n")


@contextlib.contextmanager
def staged_folder(folder: Path) -> Iterator[Path]:
    """A hidden staging folder inside ``folder`` (created) to write files into.

    When the ``with`` block ends normally, every file written into the staging folder
    is renamed into ``folder`` (over a file of the same name) and the staging folder is
    removed; when it raises, the staging folder is removed and ``folder`` keeps what it
    had (or, if this call created it, is removed): no file of the set is half-written
    or alone.
    """
    created = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".staging.", dir=folder))
    try:
        yield stage
        for item in sorted(stage.iterdir()):
            os.replace(item, folder / item.name)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if created:  # a folder made for the files goes with them
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
