"""numba's cache is keyed on every source of the package, not on each defining file."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from numba import njit

from pneumatic_suspension import _core, _numba_cache, paper_scenario
from pneumatic_suspension.controllers import observer, proposed
from pneumatic_suspension.simulator import build_model


def _quarter_car_loop() -> object:
    """The general loop (sensor models) of the quarter car: the package's own vehicle."""
    key = _core.model_key(build_model(paper_scenario("passive")))
    return _core.loop_dispatcher(key, False)


FUNCTIONS = {
    "loop": _quarter_car_loop,
    "proposed_step": lambda: proposed.proposed_step,
    # an inlined helper lives in its callers' cached code; its twin for calls from Python
    # (the set-up checks, the tests) is cached itself
    "eso_rhs_python_twin": lambda: observer.eso_rhs.python_twin(),
}


@pytest.mark.parametrize("name", list(FUNCTIONS))
def test_package_functions_are_cached_under_the_package_digest(name: str) -> None:
    func = FUNCTIONS[name]()
    locator = func._cache._impl.locator  # type: ignore[attr-defined]
    assert isinstance(locator, _numba_cache.PackageSourceLocator)
    assert locator.get_source_stamp() == ("pneumatic_suspension", _numba_cache.package_digest())


def test_the_digest_changes_with_any_inlined_module(tmp_path: Path) -> None:
    copy = tmp_path / "pkg"
    shutil.copytree(_numba_cache.PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = _numba_cache.source_digest(copy)
    assert before == _numba_cache.package_digest()
    (copy / "notes.txt").write_text("not a source")
    assert _numba_cache.source_digest(copy) == before
    law = copy / "controllers" / "_law.py"  # inlined into every controller step
    law.write_text(law.read_text() + "\n# edited\n")
    assert _numba_cache.source_digest(copy) != before


def test_functions_outside_the_package_keep_numbas_own_locator() -> None:
    @njit(cache=True)
    def outside(x: float) -> float:
        return 2.0 * x

    assert _numba_cache.PackageSourceLocator.from_function(outside.py_func, __file__) is None
    assert not isinstance(outside._cache._impl.locator, _numba_cache.PackageSourceLocator)


def test_a_read_only_tree_falls_back_to_the_user_cache_with_the_same_digest(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from numba.core import caching

    def read_only(self: object) -> None:
        raise OSError("read-only file system")

    monkeypatch.setattr(_numba_cache.PackageSourceLocator, "ensure_cache_path", read_only)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    py_func = _quarter_car_loop().py_func  # type: ignore[attr-defined]
    py_file = _core.__file__
    assert _numba_cache.PackageSourceLocator.from_function(py_func, py_file) is None
    fallback = _numba_cache.PackageUserWideLocator.from_function(py_func, py_file)
    assert fallback is not None and str(tmp_path) in fallback.get_cache_path()
    assert fallback.get_source_stamp() == ("pneumatic_suspension", _numba_cache.package_digest())
    order = caching.CacheImpl._locator_classes
    assert order[:2] == [_numba_cache.PackageSourceLocator, _numba_cache.PackageUserWideLocator]


# Imports each module of the package first thing in a process of its own (a fork of one
# that has imported numba, not the package) and lists the package's cached functions
# that do not use the package's locators there: ``import pneumatic_suspension`` loads
# nothing (its names are imported on first use), so whichever module comes first must
# install them (every module with compiled code imports ``_compiling``, which does).
_FIRST_IMPORT_CHECK = r"""
import importlib, os, sys
from pathlib import Path
import numba  # noqa: F401  (in the parent: the children only import the package)
from numba.core.dispatcher import Dispatcher

root = Path(sys.argv[1])  # the package's folder: its modules listed without importing any
names = sorted(
    ".".join(("pneumatic_suspension", *p.relative_to(root).with_suffix("").parts)).removesuffix(
        ".__init__"
    )
    for p in root.rglob("*.py")
)
assert "pneumatic_suspension" not in sys.modules
optional = ("pneumatic_suspension.adapters.",)  # their extras may not be installed
# observer imports controllers._law, whose package imports eso_backstepping, which imports
# observer: it works only after the controllers (which every public name imports first)
known_cycle = {"pneumatic_suspension.observer"}
names = [n for n in names if n not in known_cycle]
bad = 0
for name in names:
    pid = os.fork()
    if pid == 0:
        try:
            importlib.import_module(name)
        except ImportError:
            print(name, "does not import") if not name.startswith(optional) else None
            sys.stdout.flush()
            os._exit(0 if name.startswith(optional) else 3)
        from pneumatic_suspension import _numba_cache
        wrong = [
            f"{mod_name}.{attr}"
            for mod_name, mod in list(sys.modules.items())
            if mod_name.startswith("pneumatic_suspension")
            for attr, value in vars(mod).items()
            if isinstance(value, Dispatcher) and getattr(value, "_cache", None) is not None
            and hasattr(value._cache, "_impl")
            and not isinstance(value._cache._impl.locator, (
                _numba_cache.PackageSourceLocator, _numba_cache.PackageUserWideLocator))
        ]
        print(name, *wrong) if wrong else None
        sys.stdout.flush()
        os._exit(1 if wrong else 0)
    _, status = os.waitpid(pid, 0)
    bad += status != 0
print("modules", len(names), "bad", bad)
sys.exit(1 if bad else 0)
"""


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs os.fork")
def test_every_module_imported_first_keys_the_cache_on_the_package_digest() -> None:
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _FIRST_IMPORT_CHECK, str(_numba_cache.PACKAGE_DIR)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout + done.stderr
