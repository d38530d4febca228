"""Numba's on-disk cache, invalidated by any change to the package's sources.

Every compiled function here is ``@njit(cache=True)``, and the hot helpers are inlined
into their callers by LLVM (``forceinline=True``: the controller steps inline ``_law``,
``observer``, ``network``, ``ppf``, ``_jets``; the loop inlines the plant and the
signals; docs/architecture.md, "Compilation"). Numba keys a cache entry on the defining
file's modification time and size only, so after an edit of an inlined module (or an
upgrade that leaves one file's stamp unchanged) it would load the *old* machine code.

Importing this module (``pneumatic_suspension/__init__.py`` does, first) puts two cache
locators in front of numba's own for the files of this package: the same ``__pycache__``
folders (or ``$NUMBA_CACHE_DIR``), and, if those are read-only, numba's user-wide
folder, but the source stamp of every entry is a digest of
*all* the package's ``.py`` files, so any change anywhere recompiles everything once.
Functions outside the package are left to numba's own locators. The locator list is a
private numba attribute; if it is missing the package still works, with numba's
per-file behaviour.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path
from typing import Any

from numba.core import caching, config

PACKAGE_DIR = Path(__file__).resolve().parent


def source_digest(root: Path = PACKAGE_DIR) -> str:
    """sha256 (hex) over the relative paths and contents of every ``.py`` file under root."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


@functools.cache
def package_digest() -> str:
    """:func:`source_digest` of this package, computed once per process."""
    return source_digest(PACKAGE_DIR)


def _inside_package(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(PACKAGE_DIR)
    except OSError:  # pragma: no cover - unreadable path
        return False


class _PackageStamp:
    """Mixin for numba locators: only this package's files, stamped with its digest."""

    def get_source_stamp(self) -> Any:
        return ("pneumatic_suspension", package_digest())

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not _inside_package(py_file):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]


class PackageSourceLocator(_PackageStamp, caching.InTreeCacheLocator):
    """numba's in-tree locator with the package digest as every entry's source stamp."""

    def __init__(self, py_func: Any, py_file: str) -> None:
        super().__init__(py_func, py_file)
        user_dir = getattr(config, "CACHE_DIR", "")
        if user_dir:  # the user's NUMBA_CACHE_DIR, as numba's own locator does
            self._cache_path = os.path.join(user_dir, self.get_suitable_cache_subpath(py_file))


class PackageUserWideLocator(_PackageStamp, caching.UserWideCacheLocator):
    """numba's user-wide locator (``~/.cache/numba``), for a read-only installation,
    with the package digest as the source stamp too: without it a read-only
    site-packages would fall back to numba's per-file stamps (and stale code)."""


def _uses_package(py_func: Any) -> bool:
    """Whether a function outside the package reads something of it (a module, a class,
    a controller's generated layout ``P``, ``Y``) from its globals: its machine code then
    depends on the package too (numba freezes such globals as constants)."""
    name = __name__.split(".")[0]
    for value in getattr(py_func, "__globals__", {}).values():
        module = getattr(value, "__module__", None) or getattr(value, "__name__", "")
        if isinstance(module, str) and module.split(".")[0] == name:
            return True
        kind = getattr(type(value), "__module__", "")
        if isinstance(kind, str) and kind.split(".")[0] == name:
            return True
    return False


class _UserStamp:
    """Mixin for numba locators: a file outside the package that uses it (a plugin's
    controller step), stamped with numba's own per-file stamp and the package's digest,
    so that a change of the package (a controller layout ``P`` it reads, say) recompiles
    it once instead of loading stale machine code."""

    def get_source_stamp(self) -> Any:
        return (super().get_source_stamp(), package_digest())  # type: ignore[misc]

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if _inside_package(py_file) or not _uses_package(py_func):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]


class UserSourceLocator(_UserStamp, caching.InTreeCacheLocator):
    """numba's in-tree locator for a file that uses the package (:class:`_UserStamp`)."""

    def __init__(self, py_func: Any, py_file: str) -> None:
        super().__init__(py_func, py_file)
        user_dir = getattr(config, "CACHE_DIR", "")
        if user_dir:  # the user's NUMBA_CACHE_DIR, as numba's own locator does
            self._cache_path = os.path.join(user_dir, self.get_suitable_cache_subpath(py_file))


class UserWideUserLocator(_UserStamp, caching.UserWideCacheLocator):
    """numba's user-wide locator for such a file in a read-only folder."""


def install() -> bool:
    """Put the package's locators first in numba's locator list (idempotent).

    Why at import, and why a patch: numba chooses a function's cache locator when
    ``@njit(cache=True)`` creates its dispatcher, which happens as the package's modules
    are imported; a locator added later would not serve the functions defined before,
    and numba has no public hook for the source stamp. The patch touches only files of
    this package and the files that use it (``from_function`` declines every other
    file), so other libraries' caches behave as numba's own."""
    locators = getattr(caching.CacheImpl, "_locator_classes", None)
    if not isinstance(locators, list):  # pragma: no cover - a numba without it
        return False
    ours = (PackageSourceLocator, PackageUserWideLocator, UserSourceLocator, UserWideUserLocator)
    for position, cls in enumerate(ours):
        if cls not in locators:
            locators.insert(position, cls)
    return True


install()
