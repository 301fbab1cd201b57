"""The site's modules (scene format and search, map building, map files,
validation) take part in no import cycle, counting imports inside functions
too: a cycle dodged by a function-level import is still a cycle."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

FRAMEWORK = Path(__file__).resolve().parents[2] / "framework"
SITE = ("scene", "maps", "mapfile", "validate")


def module_name(path: Path, root: Path, package: str) -> str:
    parts = [package, *path.relative_to(root).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_type_checking(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def imports_of(source: str, module: str, is_package: bool, known: set[str]) -> set[str]:
    """The modules of ``known`` that ``source`` (module ``module``) imports
    anywhere (top level, functions, methods), except under ``if TYPE_CHECKING:``."""
    package = module if is_package else module.rpartition(".")[0]
    found: set[str] = set()
    todo = list(ast.parse(source).body)
    while todo:
        node = todo.pop()
        if _is_type_checking(node):
            continue
        todo.extend(ast.iter_child_nodes(node))
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            subs = {f"{target}.{a.name}" for a in node.names} & known
            found |= subs or ({target} & known)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names} & known
    found.discard(module)
    return found


def import_graph(root: Path, package: str) -> nx.DiGraph:
    paths = {module_name(p, root, package): p for p in root.rglob("*.py")}
    graph = nx.DiGraph()
    graph.add_nodes_from(paths)
    for name, path in paths.items():
        for target in imports_of(path.read_text(), name, path.name == "__init__.py", set(paths)):
            graph.add_edge(name, target)
    return graph


def cycles_through(graph: nx.DiGraph, modules: set[str]) -> list[list[str]]:
    return [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1 and c & modules]


def test_no_site_module_is_in_an_import_cycle():
    graph = import_graph(FRAMEWORK, "reparto.framework")
    site = {f"reparto.framework.{m}" for m in SITE}
    assert site <= set(graph)
    assert graph.has_edge("reparto.framework.scene", "reparto.framework.mapfile")  # the graph sees real imports
    assert cycles_through(graph, site) == []


def test_a_cycle_dodged_inside_a_function_is_found(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "scene.py").write_text("def site_info():\n    from .maps import load_map\n")
    (pkg / "maps.py").write_text("from .scene import Scene\n")
    (pkg / "typed.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .scene import Scene\n")
    graph = import_graph(pkg, "pkg")
    assert cycles_through(graph, {"pkg.scene"}) == [["pkg.maps", "pkg.scene"]]
    assert not graph.has_edge("pkg.typed", "pkg.scene")
