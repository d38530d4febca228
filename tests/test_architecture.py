"""The package's layering: no import cycle among its modules, no oversized source file,
no module using another package's private modules or names (``_x``).

The import graph is read from the sources with ``ast`` (nothing is imported): every
``import x`` and ``from x import y`` anywhere in a module counts, at the top or inside a
function (a lazy import still makes the two modules depend on each other), relative
ones resolved against the module's package. ``from pkg import name`` where ``pkg.name``
is a module counts as importing ``pkg.name`` only (not ``pkg``'s own ``__init__``).

A package's ``__init__`` counts as a module of its own. Importing ``pkg.sub`` runs
``pkg/__init__.py`` first, but that implicit edge (``pkg.sub`` -> ``pkg``) is not drawn:
an ``__init__`` that re-exports its submodules (``from .sub import X``) would otherwise
form a cycle with each of them, although the re-export only runs once the submodule is
complete. Every edge written in the code is counted, an ``__init__``'s like any other:
a submodule importing a name from its package's ``__init__`` (``from . import X`` with
``X`` no module, ``from .. import __version__``) depends on that ``__init__``, and if the
``__init__`` (directly or not) imports the submodule back, that is a cycle.

Imports under ``if TYPE_CHECKING:`` are not counted: they never run (a module may name
a higher layer's class in an annotation without depending on it at run time).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "pneumatic_suspension"
MAX_LINES = 600


def module_files(src: Path = SRC) -> dict[str, Path]:
    """Every module of the package by its dotted name (``pkg.sub`` for ``pkg/sub.py``,
    ``pkg`` for ``pkg/__init__.py``)."""
    out = {}
    for path in sorted((src / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """Every node of ``tree`` except the bodies of ``if TYPE_CHECKING:`` blocks."""
    out: list[ast.AST] = []
    todo = [tree]
    while todo:
        node = todo.pop()
        out.append(node)
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            todo.extend(node.orelse)
            continue
        todo.extend(ast.iter_child_nodes(node))
    return out


def _origin(node: ast.ImportFrom, package: str) -> str:
    """The module a ``from X import ...`` in ``package`` names (relative ones resolved)."""
    if not node.level:
        return node.module or ""
    base = package.split(".")
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, *([node.module] if node.module else [])])


def imports_of(name: str, path: Path, modules: set[str]) -> set[str]:
    """The package modules ``name`` (at ``path``) imports, anywhere in its body."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()

    def add(target: str) -> None:
        # the deepest package module that ``target`` names (``pkg.mod.func`` -> ``pkg.mod``)
        while target and target not in modules:
            target = target.rpartition(".")[0]
        if target:
            found.add(target)

    for node in _runtime_nodes(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            origin = _origin(node, package)
            submodules = [f"{origin}.{a.name}" for a in node.names]
            for sub in submodules:
                if sub in modules:
                    add(sub)
            if not all(sub in modules for sub in submodules):
                add(origin)  # a name defined by ``origin`` itself
    found.discard(name)
    return found


def import_graph(src: Path = SRC) -> dict[str, set[str]]:
    files = module_files(src)
    names = set(files)
    return {name: imports_of(name, path, names) for name, path in files.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph) + 100))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_package_has_no_import_cycle() -> None:
    graph = import_graph()
    assert f"{PACKAGE}.scenario" in graph and f"{PACKAGE}.experiments.paper" in graph
    assert cycles(graph) == [], "import cycles (each a set of mutually importing modules)"


def test_the_cycle_finder_sees_lazy_relative_and_submodule_imports(tmp_path: Path) -> None:
    pkg = tmp_path / PACKAGE
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from .low import X\n")
    (pkg / "low.py").write_text("X = 1\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from .sub import b\n")  # lazy, submodule
    (pkg / "sub" / "b.py").write_text(f"from {PACKAGE} import a\n")  # absolute, submodule
    (pkg / "c.py").write_text("from . import low\n")
    graph = import_graph(tmp_path)
    assert graph[f"{PACKAGE}.a"] == {f"{PACKAGE}.sub.b"}
    assert graph[f"{PACKAGE}.sub.b"] == {f"{PACKAGE}.a"}  # a submodule: not the __init__
    assert graph[f"{PACKAGE}.low"] == set()  # the re-exporting __init__ is not an edge
    assert cycles(graph) == [[f"{PACKAGE}.a", f"{PACKAGE}.sub.b"]]
    (pkg / "a.py").write_text("")
    (pkg / "low.py").write_text("def f():\n    from .c import Y\n")  # low -> c -> low
    assert cycles(import_graph(tmp_path)) == [[f"{PACKAGE}.c", f"{PACKAGE}.low"]]
    (pkg / "low.py").write_text(f"from {PACKAGE} import X\n")  # low -> __init__ -> low
    assert cycles(import_graph(tmp_path)) == [[PACKAGE, f"{PACKAGE}.low"]]
    # an annotation-only import is no edge; its else branch and a nested lazy one are
    (pkg / "low.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .c import Y\n"
    )
    assert cycles(import_graph(tmp_path)) == []
    (pkg / "low.py").write_text(
        "import typing\nif typing.TYPE_CHECKING:\n    pass\nelse:\n    from .c import Y\n"
    )
    assert cycles(import_graph(tmp_path)) == [[f"{PACKAGE}.c", f"{PACKAGE}.low"]]


def test_scenario_is_below_experiments() -> None:
    graph = import_graph()
    below = reachable(graph, f"{PACKAGE}.scenario")
    assert not any(m.startswith(f"{PACKAGE}.experiments") for m in below), sorted(below)
    assert reachable(graph, f"{PACKAGE}.paper_preset") == set()  # the bottom layer


def reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    seen: set[str] = set()
    todo = [start]
    while todo:
        for w in graph[todo.pop()]:
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return seen


def test_the_package_imports_in_a_fresh_interpreter_in_any_order() -> None:
    for first in ("scenario", "experiments.paper", "experiments.paper_figures", "roads"):
        code = f"import {PACKAGE}.{first}"
        subprocess.run([sys.executable, "-c", code], check=True, timeout=240)


def test_no_source_file_is_over_600_lines() -> None:
    sizes = {
        str(p.relative_to(SRC)): len(p.read_text(encoding="utf-8").splitlines())
        for p in SRC.rglob("*.py")
    }
    assert {p: n for p, n in sizes.items() if n > MAX_LINES} == {}


def _owner(module: str) -> str:
    """The package whose private parts ``module``'s are: its parent for a module
    (``pkg.sub._x`` -> ``pkg.sub``), itself for a package's ``__init__``."""
    return module if (SRC / Path(*module.split("."))).is_dir() else module.rpartition(".")[0]


def _inside(importer: str, package: str) -> bool:
    return importer == package or importer.startswith(package + ".")


def private_imports(src: Path = SRC) -> list[str]:
    """``importer -> target`` for every import of another package's private module
    (``_name``) or private name (``from mod import _name``): private parts are used only
    inside the package that holds them (and its subpackages)."""
    files = module_files(src)
    names = set(files)
    found = []
    for name, path in files.items():
        for target in imports_of(name, path, names):
            last = target.rpartition(".")[2]
            if last.startswith("_") and not _inside(name, target.rpartition(".")[0]):
                found.append(f"{name} -> {target}")
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node in _runtime_nodes(tree):
            if not isinstance(node, ast.ImportFrom):
                continue
            origin = _origin(node, package)
            if origin.split(".")[0] != PACKAGE or origin not in names:
                continue
            for alias in node.names:
                private = alias.name.startswith("_") and not alias.name.startswith("__")
                module = f"{origin}.{alias.name}" in names
                if private and not module and not _inside(name, _owner(origin)):
                    found.append(f"{name} -> {origin}.{alias.name}")
    return sorted(found)


def test_no_module_uses_another_packages_private_parts() -> None:
    assert private_imports() == []


def test_the_private_part_finder_sees_modules_and_names(tmp_path: Path) -> None:
    root = tmp_path / PACKAGE
    for sub in ("a", "b"):
        (root / sub).mkdir(parents=True)
        (root / sub / "__init__.py").write_text("")
    (root / "__init__.py").write_text("")
    (root / "_core.py").write_text("_x = 1\n")
    (root / "a" / "_law.py").write_text("_k = 1\n")
    (root / "a" / "law.py").write_text("from ._law import _k\nfrom .. import _core\n")
    (root / "b" / "user.py").write_text(
        "from ..a import _law\nfrom ..a._law import _k\nfrom .._core import _x\n"
    )
    assert private_imports(tmp_path) == [
        f"{PACKAGE}.b.user -> {PACKAGE}.a._law",
        f"{PACKAGE}.b.user -> {PACKAGE}.a._law._k",
    ]


def test_every_built_in_controllers_config_is_public() -> None:
    """Each registered built-in controller's config class is a public name of the
    package and of ``pneumatic_suspension.controllers`` (the same object)."""
    import pneumatic_suspension as ps
    from pneumatic_suspension import controllers
    from pneumatic_suspension.controllers.interface import ControllerConfig

    built_in = {
        n: c for n, c in ControllerConfig.registry.items() if c.__module__.startswith(PACKAGE + ".")
    }
    assert {"passive", "proposed", "saturation_aware", "mpc", "modal_skyhook"} <= set(built_in)
    for name, cls in built_in.items():
        assert cls.__name__ in ps.__all__ and cls.__name__ in controllers.__all__, name
        assert getattr(ps, cls.__name__) is cls is getattr(controllers, cls.__name__)
