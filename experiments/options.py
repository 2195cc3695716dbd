"""Command-line options made from config dataclasses: one flag per field, its help the field's docstring.

The dataclass is the one source of a command's settings (as CleanRL's ``Args``): a field added to
:class:`camo.config.TrainConfig` is a ``momtsp train`` flag with no other edit. ``--field-name`` takes
an ``int``, ``float`` or ``str`` field's value (``choices`` where given); a ``bool`` field gets
``--field-name`` / ``--no-field-name``. Every flag defaults to ``None``: only the flags given override.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import textwrap
from functools import lru_cache

__all__ = ["field_docs", "add_dataclass_arguments", "dataclass_overrides"]


@lru_cache(maxsize=None)
def field_docs(cls: type) -> dict[str, str]:
    """The docstring under each field of dataclass ``cls`` (and of its bases), first sentence."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        body = tree.body[0].body
        for node, after in zip(body, body[1:]):
            if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and isinstance(after, ast.Expr) \
                    and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str):
                docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def add_dataclass_arguments(parser: argparse.ArgumentParser, cls: type, *, exclude: tuple[str, ...] = (),
                            choices: dict[str, tuple] | None = None, title: str | None = None) -> list[str]:
    """Add one flag per scalar field of ``cls`` (not in ``exclude``); returns the fields added."""
    group = parser.add_argument_group(title or f"{cls.__name__} fields (default: the dataclass's)")
    docs, defaults = field_docs(cls), cls()
    added = []
    for f in dataclasses.fields(cls):
        if f.name in exclude:
            continue
        default = getattr(defaults, f.name)
        help_text = f"{docs.get(f.name, '')} (default {default!r})".strip()
        if isinstance(default, bool):
            group.add_argument(_flag(f.name), action=argparse.BooleanOptionalAction, default=None, help=help_text)
        elif isinstance(default, (int, float, str)):
            group.add_argument(_flag(f.name), type=type(default), default=None, help=help_text,
                               choices=(choices or {}).get(f.name))
        else:
            continue  # tuples and nested configs take a parser of their own in the command
        added.append(f.name)
    return added


def dataclass_overrides(args: argparse.Namespace, names: list[str]) -> dict:
    """``{field: value}`` of the flags among ``names`` that were given."""
    return {name: getattr(args, name) for name in names if getattr(args, name) is not None}
