"""Package layout: no import cycle, no module over 450 lines, the library never imports the CLI.

The import graph is built from the source with ``ast``, so imports inside functions count too:
a function-level import hides a cycle from the interpreter, not from the design.
"""

from __future__ import annotations

import ast
from collections import Counter
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "probdet"
MAX_LINES = 450


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def _resolve_base(node: ast.ImportFrom, name: str, path: Path) -> str:
    """Absolute module named by ``from <base> import ...`` in the module ``name`` at ``path``."""
    if node.level == 0:
        return node.module or ""
    package = name.split(".") if _is_package(path) else name.split(".")[:-1]
    package = package[: len(package) - (node.level - 1)]
    return ".".join(package + ([node.module] if node.module else []))


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """Modules of probdet that the module imports anywhere in its body, functions included."""
    targets: set[str] = set()

    def add(dotted: str) -> None:
        # the longest prefix that is a module of the package
        parts = dotted.split(".")
        while parts and ".".join(parts) not in modules:
            parts.pop()
        if parts:
            targets.add(".".join(parts))

    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve_base(node, name, path)
            for alias in node.names:
                submodule = f"{base}.{alias.name}"
                add(submodule if submodule in modules else base)
    targets.discard(name)
    return targets


def import_graph() -> dict[str, set[str]]:
    """Module name -> the probdet modules it imports."""
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One concrete cycle per strongly connected component with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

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
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [_cycle_in(graph, set(c)) for c in components]


def _cycle_in(graph: dict[str, set[str]], component: set[str]) -> list[str]:
    """A shortest cycle through the first module of a strongly connected component (breadth first)."""
    start = min(component)
    parent: dict[str, str] = {start: start}
    frontier = [start]
    while frontier:
        following = []
        for v in frontier:
            for w in sorted(graph[v] & component):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return path[::-1] + [start]
                if w not in parent:
                    parent[w] = v
                    following.append(w)
        frontier = following
    raise AssertionError(f"no cycle through {start}")  # pragma: no cover - a component always has one


def test_import_graph_sees_function_level_and_relative_imports(tmp_path):
    # the graph builder itself: a relative import inside a function, and a submodule named in `from ... import`
    modules = {
        "probdet.a": tmp_path / "a.py",
        "probdet.b": tmp_path / "b.py",
        "probdet.pkg": tmp_path / "__init__.py",
        "probdet.pkg.c": tmp_path / "c.py",
    }
    modules["probdet.a"].write_text("def f():\n    from .b import g\n    from probdet.pkg import c\n")
    assert _imports("probdet.a", modules["probdet.a"], modules) == {"probdet.b", "probdet.pkg.c"}
    assert _cycles({"x": {"y"}, "y": {"z"}, "z": {"x"}, "w": {"x"}}) == [["x", "y", "z", "x"]]
    assert _cycles({"x": {"y"}, "y": set()}) == []


def test_no_import_cycle():
    cycles = _cycles(import_graph())
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_module_over_450_lines():
    too_long = {}
    for name, path in _modules().items():
        n = len(path.read_text(encoding="utf-8").splitlines())
        if n > MAX_LINES:
            too_long[name] = n
    assert not too_long, f"modules over {MAX_LINES} lines: {too_long}"


def test_library_does_not_import_the_cli():
    offenders = {
        name: sorted(t for t in targets if t == "probdet.cli" or t.startswith("probdet.commands"))
        for name, targets in import_graph().items()
        if not (name == "probdet.cli" or name == "probdet.commands" or name.startswith("probdet.commands."))
    }
    offenders = {k: v for k, v in offenders.items() if v}
    assert not offenders, f"library modules importing the command line: {offenders}"


def test_library_module_names_are_unique():
    library = [p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" and "commands" not in p.parts]
    repeated = {base: n for base, n in Counter(p.name for p in library).items() if n > 1}
    assert not repeated, f"module names used more than once in the library: {repeated}"
