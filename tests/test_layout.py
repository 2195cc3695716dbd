"""The layout's rules, read from the sources: no import circles between the project's modules, and
no upward imports (momtsp_env < solvers < camo < experiments: the core knows no solver, the solvers
know no experiment; inside experiments, the engine (store, execute, run_files, options, provenance,
export, ...) < harness < artefacts < commands < cli and scripts). ``python -m experiments.scripts.layout`` writes the graph to results/layout.md."""

from __future__ import annotations

from experiments.scripts.layout import LAYERS, cycles, import_graph

#: the layers inside experiments, bottom first (a module not in a subpackage is the engine)
EXPERIMENT_LAYERS = ("engine", "harness", "artefacts", "commands", "top")
TOP = {"experiments.cli", "experiments.scripts"}


def test_no_import_circles():
    assert cycles(import_graph()) == []


def test_no_upward_imports():
    rank = {layer: i for i, layer in enumerate(LAYERS)}
    upward = sorted(
        (a, b)
        for a, targets in import_graph().items()
        for b in targets
        if rank[b.split(".")[0]] > rank[a.split(".")[0]]
    )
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
    upward = sorted(
        (a, b)
        for a, targets in graph.items()
        for b in targets
        if a.startswith("experiments") and b.startswith("experiments") and _experiment_layer(b) > _experiment_layer(a)
    )
    assert upward == []
    assert "experiments.harness.plan" in graph["experiments.commands.reproduce"]  # the checker sees the subpackages


def test_the_checker_sees_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    graph = import_graph()
    assert "momtsp_env.plotting" in graph["momtsp_env.rendering"]  # a lazy `from . import plotting` counts
