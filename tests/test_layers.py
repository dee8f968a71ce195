"""The import graph of scarp reads one way: no module imports one that imports it back, and each
subpackage imports only those below it. Imports inside functions count, since they are how heavy or
higher layers are reached lazily."""

import ast
import graphlib
from pathlib import Path

import pytest

import scarp

ROOT = Path(scarp.__file__).parent

LAYERS = [
    {"_version", "errors", "kdtree"},
    {"io", "cluster", "open3d_import", "model"},
    {"metrics", "geometry", "viz", "info"},
    {"data"},
    {"inference"},
    {"grasp"},
    {"scene"},
    {"train"},
]
"""Subpackages (and top-level modules) from the bottom up; ``scarp/__init__`` is the facade over all."""


def _module_name(path: Path) -> str:
    parts = ("scarp", *path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Each scarp module's scarp imports; ``from package import module`` names the module."""
    modules = {_module_name(path): path for path in ROOT.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "scarp":
                for alias in node.names:
                    found.add(f"{node.module}.{alias.name}" if f"{node.module}.{alias.name}" in modules else node.module)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.split(".")[0] == "scarp")
        graph[name] = found - {name}
    return graph


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_the_graph_sees_lazy_imports_and_named_submodules():
    graph = import_graph()
    # Imported inside a function, and as `from scarp.io import ply`.
    assert "scarp.inference.weights" in graph["scarp.inference.completer"]
    assert "scarp.io.ply" in graph["scarp.io.formats"]


def test_no_module_imports_one_that_imports_it_back():
    try:
        graphlib.TopologicalSorter(import_graph()).prepare()
    except graphlib.CycleError as error:
        pytest.fail(f"import cycle: {' -> '.join(error.args[1])}")


def test_a_cycle_is_found():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}}
    with pytest.raises(graphlib.CycleError):
        graphlib.TopologicalSorter(graph).prepare()


def test_each_subpackage_imports_only_those_below_it():
    rank = {name: k for k, layer in enumerate(LAYERS) for name in layer}
    graph = import_graph()
    assert {_layer(m) for m in graph} - {""} <= rank.keys(), "a new subpackage needs a place in LAYERS"
    upward = sorted(f"{source} -> {target}" for source, targets in graph.items() for target in targets
                    if _layer(source) and _layer(source) != _layer(target)
                    and rank[_layer(target)] >= rank[_layer(source)])
    assert not upward
