"""The layout's rules, read from the sources: no import circles between the project's modules, and
no upward imports (momtsp_env < solvers < camo < experiments: the core knows no solver, the solvers
know no experiment; inside experiments, the engine (store, execute, runs, options, provenance,
export) < harness < artefacts < commands < cli and scripts). ``python tests/test_layout.py`` prints the graph."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAYERS = ("momtsp_env", "solvers", "camo", "experiments")
#: the layers inside experiments, bottom first (a module not in a subpackage is the engine)
EXPERIMENT_LAYERS = ("engine", "harness", "artefacts", "commands", "top")
TOP = {"experiments.cli", "experiments.scripts"}


def _module(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _exists(name: str) -> bool:
    base = ROOT.joinpath(*name.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def import_graph() -> dict[str, set[str]]:
    """Project module -> the project modules it imports (anywhere in the file, lazily too)."""
    edges: dict[str, set[str]] = defaultdict(set)
    for layer in LAYERS:
        for path in (ROOT / layer).rglob("*.py"):
            mod = _module(path)
            package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Import):
                    targets = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    base = node.module or ""
                    if node.level:
                        anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                        base = ".".join(anchor + ([node.module] if node.module else []))
                    subs = [f"{base}.{a.name}" for a in node.names if _exists(f"{base}.{a.name}")]
                    targets = subs if subs or node.module is None else [base]
                else:
                    continue
                for target in targets:
                    parts = target.split(".")
                    while parts and not _exists(".".join(parts)):
                        parts.pop()
                    name = ".".join(parts)
                    if parts and parts[0] in LAYERS and name != mod:
                        edges[mod].add(name)
    return edges


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    state: dict[str, int] = {}
    found: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                found.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
    return found


def test_no_import_circles():
    assert _cycles(import_graph()) == []


def test_no_upward_imports():
    rank = {layer: i for i, layer in enumerate(LAYERS)}
    upward = sorted((a, b) for a, targets in import_graph().items() for b in targets
                    if rank[b.split(".")[0]] > rank[a.split(".")[0]])
    assert upward == []


def _experiment_layer(module: str) -> int:
    parts = module.split(".")
    if ".".join(parts[:2]) in TOP:
        return EXPERIMENT_LAYERS.index("top")
    if len(parts) > 1 and parts[1] in EXPERIMENT_LAYERS:
        return EXPERIMENT_LAYERS.index(parts[1])
    return EXPERIMENT_LAYERS.index("engine")


def test_no_upward_imports_inside_experiments():
    graph = import_graph()
    upward = sorted((a, b) for a, targets in graph.items() for b in targets
                    if a.startswith("experiments") and b.startswith("experiments") and _experiment_layer(b) > _experiment_layer(a))
    assert upward == []
    assert "experiments.harness.plan" in graph["experiments.commands.reproduce"]  # the checker sees the subpackages


def test_the_checker_sees_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    graph = import_graph()
    assert "momtsp_env.plotting" in graph["momtsp_env.rendering"]  # a lazy `from . import plotting` counts


if __name__ == "__main__":
    for module, targets in sorted(import_graph().items()):
        print(f"{module} -> {', '.join(sorted(targets))}")
