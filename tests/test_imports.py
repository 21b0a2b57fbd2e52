"""The runtime's import structure: dependencies point one way, down the layers.

Parses every module of the tripfinger package (no import is executed) and fails on
(a) an import of a tripfinger module inside a function or method body, which hides a
dependency from the reader and usually an import cycle, (b) any cycle in the module
import graph, with package-relative imports resolved, and (c) an import from a layer to a
layer above it: the subpackages of tripfinger/ form the stack LAYERS (docs/architecture.md
draws it), and a module may import its own subpackage and those below it only. The package
root (tripfinger/__init__.py, the public API) sits above every layer and nothing imports it;
a `__main__` module is an entry point, at the commands' level. Third-party imports inside
functions (matplotlib, dask: kept out of start-up) are not this test's concern.
"""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = "tripfinger"
# Bottom to top; each layer may import only itself and the layers before it.
LAYERS = ("base", "compiled", "config", "run", "plotting", "storage", "analysis", "studies",
          "sweep", "commands")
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


def layer(module: str) -> int:
    """The index in LAYERS of a module's subpackage; the root package is above them all."""
    parts = module.split(".")
    if len(parts) == 1:
        return len(LAYERS)
    if parts[-1] == "__main__":
        return LAYERS.index("commands")
    return LAYERS.index(parts[1])


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    return [f"{a} (layer {LAYERS[layer(a)] if layer(a) < len(LAYERS) else 'root'}) imports "
            f"{b} (layer {LAYERS[layer(b)] if layer(b) < len(LAYERS) else 'root'})"
            for a in sorted(graph) for b in sorted(graph[a]) if layer(b) > layer(a)]


def test_every_module_is_in_a_layer() -> None:
    """No module lives at the package root beside the layers (only __init__.py does)."""
    loose = [p.name for p in ROOT.glob("*.py") if p.name != "__init__.py"]
    assert not loose, f"modules outside the layers: {loose}"
    unknown = sorted({m.split(".")[1] for m in modules() if "." in m} - set(LAYERS))
    assert not unknown, f"subpackages not in LAYERS: {unknown}"


def test_imports_point_down_the_layers() -> None:
    graph, _ = graph_and_local_imports()
    up = upward_imports(graph)
    assert not up, "\n".join(up)


def test_the_checks_can_fail() -> None:
    """The cycle finder sees a planted two-module cycle and the resolver a relative import."""
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
    node = ast.parse("from .params import pack").body[0]
    assert isinstance(node, ast.ImportFrom)
    assert imported(node, "tripfinger.config.ik", False, {"tripfinger.config.params"}) == ["tripfinger.config.params"]
    node = ast.parse("from . import results").body[0]
    assert isinstance(node, ast.ImportFrom)
    assert imported(node, "tripfinger.sweep", True, {"tripfinger.sweep.results", "tripfinger"}) \
        == ["tripfinger.sweep.results"]
    # a planted upward import (the result folder importing the commands) is reported
    planted = {"tripfinger.storage.results": {"tripfinger.commands.cli"},
               "tripfinger.commands.cli": {"tripfinger.storage.results"}, "tripfinger": set()}
    assert upward_imports(planted) == ["tripfinger.storage.results (layer storage) imports "
                                       "tripfinger.commands.cli (layer commands)"]
    assert upward_imports({"tripfinger.run.simulate": {"tripfinger"}})  # nothing imports root
