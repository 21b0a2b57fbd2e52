"""The runtime's import structure: dependencies point one way.

Parses every module of the tripfinger package (no import is executed) and fails on
(a) an import of a tripfinger module inside a function or method body, which hides a
dependency from the reader and usually an import cycle, and (b) any cycle in the module
import graph, with package-relative imports resolved. Third-party imports inside functions
(matplotlib, dask: kept out of start-up) are not this test's concern.
"""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = "tripfinger"
ROOT = Path(__file__).resolve().parent.parent / PACKAGE


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def imported(node: ast.Import | ast.ImportFrom, name: str, is_package: bool,
             known: set[str]) -> list[str]:
    """The project modules `node` (in module `name`) imports, resolved to dotted names."""
    if isinstance(node, ast.Import):
        targets = [alias.name for alias in node.names]
    else:
        if node.level:
            base = name.split(".") if is_package else name.split(".")[:-1]
            base = base[:len(base) - (node.level - 1)]
            stem = ".".join(base + ([node.module] if node.module else []))
        else:
            stem = node.module or ""
        # `from . import x` and `from .pkg import x` name submodules when x is one.
        targets = [f"{stem}.{a.name}" if f"{stem}.{a.name}" in known else stem
                   for a in node.names]
    out = []
    for target in targets:
        while target and target not in known:
            target = target.rpartition(".")[0]
        if target:
            out.append(target)
    return out


def graph_and_local_imports() -> tuple[dict[str, set[str]], list[str]]:
    known = modules()
    graph: dict[str, set[str]] = {name: set() for name in known}
    local: list[str] = []
    for name, path in known.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        is_package = path.name == "__init__.py"

        def visit(node: ast.AST, in_function: bool) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.Import, ast.ImportFrom)):
                    targets = imported(child, name, is_package, set(known))
                    if in_function and targets:
                        local.append(f"{path.relative_to(ROOT.parent)}:{child.lineno} "
                                     f"imports {', '.join(sorted(set(targets)))} inside a "
                                     "function")
                    graph[name].update(t for t in targets if t != name)
                visit(child, in_function or isinstance(
                    child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))

        visit(tree, False)
    return graph, local


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def strongconnect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strongconnect(w)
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

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    return found


def test_no_project_imports_inside_functions() -> None:
    _, local = graph_and_local_imports()
    assert not local, "\n".join(local)


def test_no_import_cycles() -> None:
    graph, _ = graph_and_local_imports()
    assert not cycles(graph), cycles(graph)


def test_the_checks_can_fail() -> None:
    """The cycle finder sees a planted two-module cycle and the resolver a relative import."""
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
    node = ast.parse("from .params import pack").body[0]
    assert isinstance(node, ast.ImportFrom)
    assert imported(node, "tripfinger.ik", False, {"tripfinger.params"}) == ["tripfinger.params"]
    node = ast.parse("from . import results").body[0]
    assert isinstance(node, ast.ImportFrom)
    assert imported(node, "tripfinger.sweep", True, {"tripfinger.sweep.results", "tripfinger"}) \
        == ["tripfinger.sweep.results"]
