"""The package's import graph: no cycle, and the dependency rule of docs/style.md.

The graph is built from the source with :mod:`ast` (nothing is imported): one node per module
of the ``auvctl`` package (a package's ``__init__.py`` is the package's node), one edge per
``import``/``from ... import`` naming another auvctl module, wherever the statement is:
module level, inside a function (a lazy import) or under ``if TYPE_CHECKING:``. A lazy import
only moves the moment the dependency is loaded, not the dependency itself, so it counts (the
issue asks for module dependencies; import-linter and grimp count them too). ``from .pkg
import name`` is an edge to ``pkg.name`` when that is a module, else to ``pkg``; importing
``a.b.c`` is not taken to depend on ``a/__init__`` and ``a.b/__init__`` (as in grimp), so a
package that re-exports its modules is no cycle with them.

Two graphs are checked: the module graph, and the graph of the top-level components (each
subpackage of auvctl, e.g. ``auvctl.stages``, and each top-level module, e.g. ``auvctl.spec``,
is one node; edges inside a component dropped). The expected values come from the rule itself
(docs/style.md: "Dependencies point one way ... report reads artifacts through the artifact
records and imports no stage"); the synthetic graphs below check the cycle finder can fail.
"""

from __future__ import annotations

import ast
from pathlib import Path

import auvctl

PACKAGE_DIR = Path(auvctl.__file__).resolve().parent


def module_files(root: Path = PACKAGE_DIR) -> dict[str, Path]:
    """{dotted module name: file} of every module of the package."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(module: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute dotted name of a relative import ``from <level dots><name>`` in ``module``."""
    if level == 0:
        return name or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[:len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def import_graph(root: Path = PACKAGE_DIR) -> dict[str, set[str]]:
    """{module: set of auvctl modules it imports}, every import statement of the source counted."""
    files = module_files(root)
    top = root.name
    graph: dict[str, set[str]] = {m: set() for m in files}
    for mod, path in files.items():
        is_pkg = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(mod, is_pkg, node.level, node.module)
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    targets.append(sub if sub in files else base)
            for target in targets:
                if not (target == top or target.startswith(top + ".")):
                    continue
                # the longest prefix that is a module (``import auvctl.a.b`` names a.b; an attribute path
                # resolves to its module)
                while target not in files and "." in target:
                    target = target.rsplit(".", 1)[0]
                if target in files and target != mod:
                    graph[mod].add(target)
    return graph


def component(module: str, top: str = PACKAGE_DIR.name) -> str:
    """The top-level component of a module: ``auvctl.stages.simulate`` -> ``auvctl.stages``."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == top else module


def component_graph(graph: dict[str, set[str]], top: str = PACKAGE_DIR.name) -> dict[str, set[str]]:
    """The graph of the top-level components (see :func:`component`), edges inside one dropped."""
    out: dict[str, set[str]] = {}
    for mod, deps in graph.items():
        here = component(mod, top)
        out.setdefault(here, set()).update(c for c in (component(d, top) for d in deps) if c != here)
    return out


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as a closed path ``[a, b, ..., a]``, or None (depth-first search)."""
    WHITE, GREY, BLACK = 0, 1, 2
    colour = {n: WHITE for n in graph}
    stack: list[str] = []

    def visit(n):
        colour[n] = GREY
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if colour.get(m, WHITE) == GREY:
                return stack[stack.index(m):] + [m]
            if colour.get(m, WHITE) == WHITE:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        colour[n] = BLACK
        return None

    for n in sorted(graph):
        if colour[n] == WHITE:
            found = visit(n)
            if found:
                return found
    return None


def all_cycles_report(graph: dict[str, set[str]]) -> str:
    """Every cycle found by removing one found cycle's closing edge at a time (for the failure message)."""
    g = {k: set(v) for k, v in graph.items()}
    lines = []
    while (cyc := find_cycle(g)) is not None and len(lines) < 50:
        lines.append(" -> ".join(cyc))
        g[cyc[-2]].discard(cyc[-1])
    return "\n".join(lines)


# --- the cycle finder itself (synthetic graphs; expected by inspection) -------------------------------

def test_find_cycle_on_synthetic_graphs():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"a2"}, "a2": set(), "b": {"c"}, "c": {"b"}}) == ["b", "c", "b"]


def test_relative_imports_resolve_to_modules(tmp_path):
    # a tiny package: p/__init__ imports p.a; p/a imports p.b lazily, p/sub/c imports ..a and p.b.x (an attribute)
    pkg = tmp_path / "p"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from . import a\n")
    (pkg / "a.py").write_text("def f():\n    from .b import x\n    return x\n")
    (pkg / "b.py").write_text("x = 1\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "c.py").write_text("from ..a import f\nimport p.b\nfrom p.b import x\n")
    g = import_graph(pkg)
    assert g == {"p": {"p.a"}, "p.a": {"p.b"}, "p.b": set(), "p.sub": set(), "p.sub.c": {"p.a", "p.b"}}
    assert component_graph(g, "p") == {"p": {"p.a"}, "p.a": {"p.b"}, "p.b": set(), "p.sub": {"p.a", "p.b"}}


# --- the package ---------------------------------------------------------------------------------------

def test_the_graph_sees_the_package():
    # a check that could pass on an empty graph would prove nothing: known edges of the code must be found
    g = import_graph()
    assert "auvctl.stages.simulate" in g and "auvctl.report.figures" in g
    assert "auvctl.artifacts" in g["auvctl.stages.simulate"]
    assert "auvctl.errors" in g["auvctl.artifacts"]


def test_no_module_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "module import cycles:\n" + all_cycles_report(import_graph())


def test_no_cycle_between_components():
    graph = component_graph(import_graph())
    cycle = find_cycle(graph)
    assert cycle is None, "cycles between auvctl's subpackages/top-level modules:\n" + all_cycles_report(graph)


def test_report_imports_no_stage():
    g = import_graph()
    bad = sorted(f"{m} imports {d}" for m, deps in g.items() if component(m) == "auvctl.report"
                 for d in deps if component(d) == "auvctl.stages")
    assert not bad, "report/ must read artifacts through auvctl.contract, not the stages:\n" + "\n".join(bad)
