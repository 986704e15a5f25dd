"""The package's layers, computed from its imports: no circle, and nothing imports back up.

Every ``import`` and ``from ... import`` of ``crosscheck/**/*.py`` is read with ``ast``, at
module level and inside functions both: a function-level import is a dependency as real as
any other (it is how the report reached back into the figures of the §10 sections, and it
is the only kind of import a lazy public API has), and counting it is what keeps a circle
from being hidden by moving one of its imports into a function.  Imports under
``if TYPE_CHECKING:`` are left out: they never run.

``from PACKAGE import NAME`` counts as an import of the module ``PACKAGE.NAME`` when that is
a module, else of ``PACKAGE`` itself (its ``__init__``).
"""

from __future__ import annotations

import ast
from pathlib import Path

from tests.conftest import ROOT

PACKAGE = ROOT / "crosscheck"

#: imports that close a circle today and are known, each with the reason it stands; the
#: test fails once one is gone, so that this list only shrinks
KNOWN: dict[tuple[str, str], str] = {}


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules(root: Path = ROOT) -> dict[str, Path]:
    """The package's modules, name -> file."""
    return {
        module_name(p, root): p
        for p in sorted((root / "crosscheck").rglob("*.py"))
        if "__pycache__" not in p.parts
    }


def _type_checking_only(tree: ast.Module) -> set[int]:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for n in ast.walk(node))
    return skip


def import_edges(root: Path = ROOT) -> set[tuple[str, str]]:
    """(importer, imported) for every import between two of the package's modules."""
    known = modules(root)
    edges: set[tuple[str, str]] = set()
    for name, path in known.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        here = name if path.name == "__init__.py" else name.rpartition(".")[0]
        skip = _type_checking_only(tree)
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    parts = here.split(".")[: len(here.split(".")) - node.level + 1]
                    base = ".".join(parts + ([node.module] if node.module else []))
                else:
                    base = node.module or ""
                for a in node.names:
                    full = f"{base}.{a.name}"
                    targets.append(full if full in known else base)
            for target in targets:
                while target and target not in known:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    edges.add((name, target))
    return edges


def circles(edges: set[tuple[str, str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iteratively)."""
    graph: dict[str, list[str]] = {}
    for a, b in sorted(edges):
        graph.setdefault(a, []).append(b)
        graph.setdefault(b, [])
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(graph[start]))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(graph[w])))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return found


def back_up(edges: set[tuple[str, str]], known: dict[str, Path]) -> list[tuple[str, str]]:
    """Imports from a module to the ``__init__`` of a package that contains it: that
    ``__init__`` runs before the module and hands names on from its submodules, so such an
    import either finds it half-done or ties the module to everything the package exports."""
    return sorted(
        (a, b) for a, b in edges if known[b].name == "__init__.py" and a.startswith(b + ".")
    )


def test_the_checks_find_a_planted_circle_and_a_planted_import_back_up():
    edges = {("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.c", "p.d"), ("p.a", "p")}
    known = {m: Path(m.replace(".", "/") + ".py") for m in ("p.a", "p.b", "p.c", "p.d")}
    known["p"] = Path("p/__init__.py")
    assert circles(edges) == [["p.a", "p.b", "p.c"]]
    assert back_up(edges, known) == [("p.a", "p")]


def test_the_reader_sees_function_level_and_relative_imports():
    edges = import_edges()
    assert ("crosscheck.cli", "crosscheck.errors") in edges  # module level, relative
    assert ("crosscheck.cli", "crosscheck.scenario") in edges  # inside a function
    assert ("crosscheck.backends.base", "crosscheck.deadline") in edges  # from .. import NAME
    # under TYPE_CHECKING only: never runs
    assert ("crosscheck", "crosscheck.trajectory") not in edges


def test_no_import_circle_between_the_packages_modules():
    edges = import_edges()
    for edge, reason in KNOWN.items():
        assert edge in edges, f"{edge} is gone: remove it from KNOWN ({reason})"
    assert circles(edges - set(KNOWN)) == []


def test_no_module_imports_the_init_of_a_package_above_it():
    edges = import_edges()
    assert [e for e in back_up(edges, modules()) if e not in KNOWN] == []
