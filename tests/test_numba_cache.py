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
    "eso_rhs": lambda: observer.eso_rhs,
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
