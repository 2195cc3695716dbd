"""The project's layout, read from the sources: one line per module (its docstring's first sentence) and the
import graph between the project's modules (every import, lazy ones too). ``tests/test_layout.py`` holds the
graph to its rules (no circles, no upward imports).

    python -m experiments.scripts.layout            # writes results/layout.md
"""

from __future__ import annotations

import argparse
import ast
from collections import defaultdict
from pathlib import Path

from momtsp_env.atomic import atomic_write_text

__all__ = ["ROOT", "LAYERS", "import_graph", "cycles", "module_lines"]

ROOT = Path(__file__).resolve().parents[2]
#: the project's packages, bottom layer first
LAYERS = ("momtsp_env", "solvers", "camo", "experiments")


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


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    state: dict[str, int] = {}
    found: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                found.append(stack[stack.index(nxt) :] + [nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
    return found


def module_lines() -> list[str]:
    """``path: first sentence of its docstring`` for every module of the project's four packages."""
    out = []
    for layer in LAYERS:
        for path in sorted((ROOT / layer).rglob("*.py")):
            doc = ast.get_docstring(ast.parse(path.read_text())) or ""
            first = " ".join(doc.split("\n\n")[0].split())
            first = first.split(". ")[0].rstrip(".")
            out.append(f"{path.relative_to(ROOT)}: {first[:160]}")
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "layout.md")
    args = parser.parse_args(argv)
    graph = import_graph()
    lines = [
        "# The project's layout",
        "",
        "Made by `python -m experiments.scripts.layout` from the sources.",
        "",
        "## Modules (one line each: the first sentence of its docstring)",
        "",
        "```",
        *module_lines(),
        "```",
        "",
        "## Import graph (module -> the project modules it imports, lazy imports included)",
        "",
        f"Circles: {len(cycles(graph))}.",
        "",
        "```",
    ]
    lines += [f"{module} -> {', '.join(sorted(targets))}" for module, targets in sorted(graph.items())]
    lines += ["```", ""]
    atomic_write_text(args.out, "\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
