"""Sphinx directives that generate the docs' tables from the code, so that no default is copied by hand.

- ``config-table`` *dotted.ConfigClass*: one row per field of a solver's config dataclass (name, default,
  the docstring under the field).
- ``solver-table``: every registered solver with its config class and the class's first line.
- ``artefact-table``: every artefact of ``momtsp reproduce`` (name, title, sets, rows).
"""

from __future__ import annotations

import dataclasses
import importlib
import re

from docutils import nodes
from sphinx.util.docutils import SphinxDirective

#: ``:role:`target``` and ``` ``code`` ``` in a docstring: both shown as code
_MARKUP = re.compile(r":[\w:]+:`~?([^`]+)`|``([^`]+)``|`([^`]+)`")


def _inline(text: str) -> list[nodes.Node]:
    """``text`` as docutils inline nodes, its code and cross-references as literals."""
    out: list[nodes.Node] = []
    pos = 0
    for m in _MARKUP.finditer(text):
        if m.start() > pos:
            out.append(nodes.Text(text[pos : m.start()]))
        out.append(nodes.literal(text=next(g for g in m.groups() if g is not None)))
        pos = m.end()
    if pos < len(text):
        out.append(nodes.Text(text[pos:]))
    return out


def _table(header: list[str], rows: list[list[list[nodes.Node]]], widths: list[int]) -> nodes.table:
    table = nodes.table(classes=["momtsp-generated"])
    group = nodes.tgroup(cols=len(header))
    table += group
    for w in widths:
        group += nodes.colspec(colwidth=w)
    head = nodes.thead()
    group += head
    head_row = nodes.row()
    head += head_row
    for h in header:
        head_row += nodes.entry("", nodes.paragraph(text=h))
    body = nodes.tbody()
    group += body
    for cells in rows:
        row = nodes.row()
        body += row
        for cell in cells:
            row += nodes.entry("", nodes.paragraph("", "", *cell))
    return table


def _resolve(path: str):
    module, _, name = path.rpartition(".")
    return getattr(importlib.import_module(module), name)


class ConfigTable(SphinxDirective):
    """The fields of one config dataclass: name, default, description."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        from experiments.options import field_docs

        cls = _resolve(self.arguments[0])
        if not dataclasses.is_dataclass(cls):
            raise self.error(f"{self.arguments[0]} is not a dataclass")
        docs, defaults = field_docs(cls), cls()
        rows = [
            [
                [nodes.literal(text=f.name)],
                [nodes.literal(text=repr(getattr(defaults, f.name)))],
                _inline(docs.get(f.name, "")),
            ]
            for f in dataclasses.fields(cls)
        ]
        return [_table(["field", "default", "meaning"], rows, [18, 14, 68])]


class SolverTable(SphinxDirective):
    """Every registered solver: name, config class, what it is."""

    def run(self) -> list[nodes.Node]:
        from solvers import available_solvers, solver_config

        rows = []
        for name in available_solvers():
            cls = type(solver_config(name))
            first = (cls.__doc__ or "").strip().split("\n")[0]
            rows.append(
                [[nodes.literal(text=name)], [nodes.literal(text=f"{cls.__module__}.{cls.__name__}")], _inline(first)]
            )
        return [_table(["name", "config", "what"], rows, [14, 36, 50])]


class ArtefactTable(SphinxDirective):
    """Every artefact of ``momtsp reproduce``: name, title, sets, rows."""

    def run(self) -> list[nodes.Node]:
        from experiments.artefacts import NAMES, get_artefact

        rows = []
        for name in NAMES:
            art = get_artefact(name)
            rows.append(
                [
                    [nodes.literal(text=name)],
                    _inline(art.title),
                    _inline(", ".join(art.sets) or "-"),
                    [nodes.Text(str(len(art.methods)))],
                ]
            )
        return [_table(["artefact", "what", "sets", "rows"], rows, [12, 48, 32, 8])]


def setup(app):
    app.add_directive("config-table", ConfigTable)
    app.add_directive("solver-table", SolverTable)
    app.add_directive("artefact-table", ArtefactTable)
    return {"version": "1", "parallel_read_safe": True}
