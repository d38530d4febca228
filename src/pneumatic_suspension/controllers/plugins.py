"""Finding controllers: the installed packages' entry points (group
:data:`ENTRY_POINT_GROUP`) and plugins (a Python file or a module that registers
controllers: a scenario's ``plugins = [...]``, ``--plugin`` on the command line)."""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
import types as pytypes
from pathlib import Path

ENTRY_POINT_GROUP = "pneumatic_suspension.controllers"
"""Entry-point group through which installed packages provide controllers: each entry
point names a module (imported: it registers its controllers) or a config class."""

_PLUGINS: dict[str, pytypes.ModuleType] = {}


def is_plugin_path(spec: str) -> bool:
    """A plugin given as a file (``*.py`` or a path with a separator), not a module."""
    return spec.endswith(".py") or "/" in spec or "\\" in spec


def resolve_plugin(spec: str, base: Path | None = None) -> str:
    """``spec`` with a relative file path made absolute against ``base`` (default: the
    current folder); a module name is returned as is."""
    if not is_plugin_path(spec):
        return spec
    path = Path(spec).expanduser()
    if not path.is_absolute():
        path = (base or Path.cwd()) / path
    return str(path.resolve())


def load_plugin(spec: str, base: Path | None = None) -> pytypes.ModuleType:
    """Import a plugin that registers controllers: a Python file (relative to ``base``)
    or an importable module name; each is imported once per process. Raises ValueError
    naming the plugin if it cannot be found or fails to import."""
    key = resolve_plugin(spec, base)
    if key in _PLUGINS:
        return _PLUGINS[key]
    try:
        if is_plugin_path(key):
            path = Path(key)
            if not path.is_file():
                raise ValueError(f"plugin {spec!r}: no such file {path}")
            digest = hashlib.sha1(key.encode()).hexdigest()[:10]
            mod_name = f"pneumatic_suspension_plugin_{path.stem}_{digest}"
            mspec = importlib.util.spec_from_file_location(mod_name, path)
            if mspec is None or mspec.loader is None:
                raise ValueError(f"plugin {spec!r}: cannot import {path}")
            module = importlib.util.module_from_spec(mspec)
            sys.modules[mod_name] = module
            try:
                mspec.loader.exec_module(module)
            except BaseException:
                del sys.modules[mod_name]
                raise
        else:
            module = importlib.import_module(key)
    except ValueError:
        raise
    except ModuleNotFoundError as exc:
        if exc.name == key:
            raise ValueError(
                f"plugin {spec!r}: no such module (a file needs a .py suffix or a path)"
            ) from None
        raise ValueError(f"plugin {spec!r}: import failed: {exc}") from exc
    except Exception as exc:
        raise ValueError(f"plugin {spec!r}: import failed: {type(exc).__name__}: {exc}") from exc
    _PLUGINS[key] = module
    return module
