"""The package's import graph: no cycles, and the engines never import the CLI.

Every module of ``gough_design`` (found by :func:`pkgutil.walk_packages`) is
parsed with :mod:`ast`, and every ``import`` statement in it is an edge of
the module graph, wherever it stands:

* at the top of the module, or **inside a function** (a deferred import is
  still a dependency: it only hides a cycle until the function runs);
* absolute (``import gough_design.region``, ``from gough_design import cli``)
  or relative (``from ..io.atomic import json_text``, ``from . import choose``).

``from P import n`` is an edge to the module ``P.n`` when there is one, else
to ``P`` itself (``n`` is a name defined in ``P``).  Importing ``P.n`` also
runs the ``__init__`` of each package above it; those packages are edges too,
except the importer's own (they are being imported already).

Not an edge: an import under ``if TYPE_CHECKING:`` (never run; the usual way to
name a type of a module that imports this one, and mypy's business).

The only exceptions are :data:`ALLOWED`, each with its reason; the test
:func:`test_each_allowed_edge_is_still_needed` fails once an allowed edge has
gone, so the list cannot outlive its reason.
"""

from __future__ import annotations

import ast
import importlib.util
import pkgutil
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import NamedTuple

import pytest

import gough_design

PACKAGE = "gough_design"
CLI = "gough_design.cli"
#: ``python -m gough_design``: the command line's entry point, the one module outside
#: the CLI that imports it (to call ``main``).
ENTRY_POINT = "gough_design.__main__"

#: Edges a cycle may use for now, (importer, imported) -> why.  Each is to be
#: removed by the lead when the branch that removes the import is merged; the
#: list must be empty once the issue is done.
ALLOWED: dict[tuple[str, str], str] = {}


#: Packages whose ``__init__`` may import each of its modules by a computed name
#: (``importlib.import_module`` over ``pkgutil.iter_modules``: the constraint kinds'
#: discovery on the `kinds` branch).  The walk cannot read such names, so it gives
#: the package an edge (line 0) to each of its modules instead.  Anywhere else, a
#: computed import fails :func:`test_no_import_the_walk_cannot_see`.
DISCOVERING = {"gough_design.constraints"}


class Edge(NamedTuple):
    """One import: ``importer`` needs ``imported``, at ``line``."""

    importer: str
    imported: str
    line: int
    deferred: bool  #: inside a function (runs at the call, not at import)

    def __str__(self) -> str:
        where = "inside a function" if self.deferred else "at import"
        return f"{self.importer} -> {self.imported} (line {self.line}, {where})"


# --- building the graph ---------------------------------------------------------------


def package_modules() -> dict[str, Path]:
    """Every module of the package, by name, with its source file."""
    names = [PACKAGE] + [
        info.name for info in pkgutil.walk_packages(gough_design.__path__, PACKAGE + ".")
    ]
    sources = {}
    for name in names:
        spec = importlib.util.find_spec(name)
        assert spec is not None and spec.origin is not None, name
        sources[name] = Path(spec.origin)
    return sources


def _ancestors(name: str) -> list[str]:
    """``a.b.c`` -> ``["a", "a.b"]``."""
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _type_checking_only(tree: ast.Module) -> set[int]:
    """The ids of the import nodes under ``if TYPE_CHECKING:`` (not its ``else``)."""
    skipped = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.attr if isinstance(test, ast.Attribute) else getattr(test, "id", "")
            if name == "TYPE_CHECKING":
                for statement in node.body:
                    skipped |= {id(n) for n in ast.walk(statement)}
    return skipped


def _deferred_lines(tree: ast.Module) -> set[int]:
    """The line numbers of the import statements that stand inside a function."""
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            for inner in ast.walk(node):
                if isinstance(inner, (ast.Import, ast.ImportFrom)):
                    lines.add(inner.lineno)
    return lines


def imports_of(name: str, source: str, is_package: bool, modules: Iterable[str]) -> list[Edge]:
    """The edges from module ``name`` (its ``source``) to the modules in ``modules``."""
    known = set(modules)
    tree = ast.parse(source)
    deferred = _deferred_lines(tree)
    type_only = _type_checking_only(tree)
    # The package a relative import is relative to.
    here = name if is_package else name.rpartition(".")[0]
    targets: list[tuple[str, int]] = []
    for node in ast.walk(tree):
        if id(node) in type_only:
            continue
        if isinstance(node, ast.Import):
            targets += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here
                for _ in range(node.level - 1):
                    base = base.rpartition(".")[0]
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                targets.append((sub if sub in known else base, node.lineno))
    edges: list[Edge] = []
    own = set(_ancestors(name))
    for target, line in sorted(set(targets), key=lambda t: (t[1], t[0])):
        if not (target == PACKAGE or target.startswith(PACKAGE + ".")):
            continue  # the standard library, NumPy, ...
        assert target in known, f"{name}, line {line}: imports {target}, not a module"
        for needed in [*(a for a in _ancestors(target) if a not in own), target]:
            edge = Edge(name, needed, line, line in deferred)
            if needed != name and edge not in edges:
                edges.append(edge)
    return edges


def import_graph() -> dict[str, list[Edge]]:
    """Every module's edges (its imports of the package's modules)."""
    sources = package_modules()
    graph = {
        name: imports_of(
            name, path.read_text(encoding="utf-8"), path.name == "__init__.py", sources
        )
        for name, path in sources.items()
    }
    for package in DISCOVERING & set(graph):
        found = {e.imported for e in graph[package]}
        graph[package] += [
            Edge(package, module, 0, False)
            for module in sorted(sources)
            if module.rpartition(".")[0] == package and module not in found
        ]
    return graph


def find_cycles(graph: Mapping[str, Iterable[Edge]]) -> list[list[Edge]]:
    """One cycle (its edges, in order) per strongly connected component with a cycle.

    Tarjan's algorithm finds the components; in each one a breadth-first search
    finds a shortest cycle through its smallest module, which the message shows.
    """
    succ: dict[str, list[Edge]] = {v: list(es) for v, es in graph.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[set[str]] = []

    def connect(v: str) -> None:  # recursion depth: the package's module count
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for e in succ.get(v, []):
            w = e.imported
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1 or any(e.imported == v for e in succ.get(v, [])):
                components.append(component)

    for v in sorted(succ):
        if v not in index:
            connect(v)
    cycles = []
    for component in components:
        start = min(component)
        # Shortest path from start's successors back to start, inside the component.
        came: dict[str, Edge | None] = {start: None}
        frontier = [start]
        found: Edge | None = None
        while frontier and found is None:
            nxt = []
            for v in frontier:
                for e in sorted(succ.get(v, []), key=lambda e: e.imported):
                    if e.imported == start:
                        found = e
                        break
                    if e.imported in component and e.imported not in came:
                        came[e.imported] = e
                        nxt.append(e.imported)
                if found:
                    break
            frontier = nxt
        assert found is not None
        path = [found]
        while (back := came[path[-1].importer]) is not None:
            path.append(back)
        cycles.append(path[::-1])
    return sorted(cycles, key=lambda c: c[0].importer)


def reaches(graph: Mapping[str, Iterable[Edge]], start: str, goal: str) -> bool:
    """Whether ``goal`` is reachable from ``start`` (an edge into ``start`` closes a cycle)."""
    seen, todo = {start}, [start]
    while todo:
        for e in graph.get(todo.pop(), []):
            if e.imported == goal:
                return True
            if e.imported not in seen:
                seen.add(e.imported)
                todo.append(e.imported)
    return False


def describe(cycle: list[Edge]) -> str:
    """``a -> b (line 3, at import) -> a (line 9, inside a function)``."""
    return " => ".join(str(e) for e in cycle)


def _without_allowed(graph: Mapping[str, list[Edge]]) -> dict[str, list[Edge]]:
    return {
        v: [e for e in es if (e.importer, e.imported) not in ALLOWED] for v, es in graph.items()
    }


@pytest.fixture(scope="module")
def graph() -> dict[str, list[Edge]]:
    return import_graph()


# --- the package ----------------------------------------------------------------------


def test_no_import_cycles(graph: dict[str, list[Edge]]) -> None:
    cycles = find_cycles(_without_allowed(graph))
    assert not cycles, "import cycles:\n" + "\n".join(describe(c) for c in cycles)


def test_each_allowed_edge_is_still_needed(graph: dict[str, list[Edge]]) -> None:
    """An allowed edge exists and closes a cycle; else it must leave :data:`ALLOWED`."""
    for importer, imported in ALLOWED:
        assert any(e.imported == imported for e in graph.get(importer, [])), (
            f"{importer} no longer imports {imported}: remove it from ALLOWED"
        )
        assert reaches(graph, imported, importer), (
            f"{importer} -> {imported} closes no cycle any more: remove it from ALLOWED"
        )


def _in_cli(name: str) -> bool:
    return name == CLI or name.startswith(CLI + ".")


def test_the_engines_never_import_the_cli(graph: dict[str, list[Edge]]) -> None:
    wrong = [
        str(e)
        for es in graph.values()
        for e in es
        if not _in_cli(e.importer) and e.importer != ENTRY_POINT and _in_cli(e.imported)
    ]
    assert not wrong, "outside gough_design.cli:\n" + "\n".join(wrong)
    # The entry point needs main and nothing else of the CLI.
    assert {e.imported for e in graph[ENTRY_POINT]} == {CLI}


#: What the certified engine must not reach at run time: the kinds (a kind may use the
#: engine's primitives, so the engine importing a kind would close a cycle) and the
#: exact engine's entry points (which import the kinds).
_NOT_FROM_CERTIFY = ("gough_design.constraints", "gough_design.evaluate", "gough_design.region")


def test_the_certified_engine_reaches_no_kind(graph: dict[str, list[Edge]]) -> None:
    """One way: kinds may import ``certify``; ``certify`` reaches them through objects only."""
    engine = [
        m for m in graph if m == "gough_design.certify" or m.startswith("gough_design.certify.")
    ]
    assert len(engine) > 3
    wrong = [
        f"{m} reaches {goal}"
        for m in engine
        for goal in _NOT_FROM_CERTIFY
        if reaches(graph, m, goal)
    ]
    assert not wrong, "\n".join(wrong)


def test_the_walk_sees_the_package(graph: dict[str, list[Edge]]) -> None:
    """The walk finds the modules and their imports, top-level and deferred alike."""
    assert {CLI, f"{CLI}.shared", f"{CLI}.exact", "gough_design.certify.verify"} <= set(graph)
    edges = {(e.importer, e.imported, e.deferred) for es in graph.values() for e in es}
    assert (f"{CLI}.exact", "gough_design.figures.save", False) in edges  # from ..figures.save
    assert (f"{CLI}.exact", "gough_design.region", True) in edges  # inside _region
    assert (f"{CLI}.exact", f"{CLI}.shared", False) in edges  # from .shared import
    assert (f"{CLI}.shared", "gough_design.edges", True) in edges  # inside warn_if_cut
    assert (CLI, PACKAGE, False) in edges  # from .. import __version__
    assert ("gough_design.__main__", CLI, False) in edges
    # A discovering package reaches each of its modules, imported by name or not.
    kinds = {m for m in graph if m.rpartition(".")[0] == "gough_design.constraints"}
    assert kinds and kinds <= {e.imported for e in graph["gough_design.constraints"]}


@pytest.mark.slow
def test_no_import_the_walk_cannot_see() -> None:
    """``importlib.import_module`` or ``__import__`` of a computed name would escape the walk."""
    dynamic = []
    for name, path in package_modules().items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call):
                f = node.func
                called = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
                if called in ("import_module", "__import__") and name not in DISCOVERING:
                    dynamic.append(f"{name}, line {node.lineno}")
    assert not dynamic, dynamic


# --- the walk itself, on made-up modules -----------------------------------------------

MODULES = [
    "gough_design",
    "gough_design.a",
    "gough_design.b",
    "gough_design.sub",
    "gough_design.sub.c",
    "gough_design.sub.d",
    "gough_design.sub.e",
]


def _targets(name: str, source: str, is_package: bool = False) -> set[tuple[str, bool]]:
    return {(e.imported, e.deferred) for e in imports_of(name, source, is_package, MODULES)}


def test_imports_relative_absolute_and_deferred() -> None:
    source = (
        "import numpy\n"
        "from .. import a\n"  # a module
        "from ..b import thing\n"  # a name in a module
        "from . import d\n"  # a sibling
        "from .. import VERSION\n"  # a name in the package
        "def f():\n"
        "    import gough_design.b\n"
        "    from gough_design.sub import d\n"
        "if TYPE_CHECKING:\n"  # never run: not an edge
        "    from ..sub import e\n"
        "else:\n"
        "    from . import e\n"
    )
    assert _targets("gough_design.sub.c", source) == {
        ("gough_design.a", False),
        ("gough_design.b", False),
        ("gough_design.sub.d", False),
        ("gough_design", False),
        ("gough_design.b", True),
        ("gough_design.sub.d", True),
        ("gough_design.sub.e", False),  # the else branch runs
    }
    assert _targets("gough_design.a", "if typing.TYPE_CHECKING:\n    from . import b\n") == set()


def test_imports_of_a_package_and_its_parents() -> None:
    # In a package's __init__, "." is the package itself.
    assert _targets("gough_design.sub", "from . import c\n", is_package=True) == {
        ("gough_design.sub.c", False)
    }
    # Importing gough_design.sub.c from outside runs gough_design.sub's __init__ first.
    assert _targets("gough_design.a", "from .sub.c import x\n") == {
        ("gough_design.sub", False),
        ("gough_design.sub.c", False),
    }


def test_find_cycles_names_the_cycle() -> None:
    def edges(pairs: list[tuple[str, str]], deferred: bool = False) -> dict[str, list[Edge]]:
        out: dict[str, list[Edge]] = {}
        for i, (a, b) in enumerate(pairs, 1):
            out.setdefault(a, []).append(Edge(a, b, i, deferred))
            out.setdefault(b, [])
        return out

    assert find_cycles(edges([("a", "b"), ("b", "c"), ("a", "c")])) == []
    (cycle,) = find_cycles(edges([("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")]))
    assert [(e.importer, e.imported) for e in cycle] == [("a", "b"), ("b", "c"), ("c", "a")]
    assert describe(cycle).startswith("a -> b (line 1, at import) => b -> c")
    two = find_cycles(edges([("a", "b"), ("b", "a"), ("x", "y"), ("y", "x")], deferred=True))
    assert [[e.importer for e in c] for c in two] == [["a", "b"], ["x", "y"]]
    assert "inside a function" in describe(two[0])
    assert reaches(edges([("a", "b"), ("b", "c")]), "a", "c")
    assert not reaches(edges([("a", "b"), ("b", "c")]), "c", "a")
