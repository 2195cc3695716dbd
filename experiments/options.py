"""The parsers every command shares: options made from config dataclasses (one flag per field, its
help the field's docstring), ``--set`` overrides and ``--fronts`` files.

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
import json
import os
import re
import tempfile
import textwrap
from functools import lru_cache
from pathlib import Path

import numpy as np

from momtsp_env import normalize_preference

__all__ = [
    "field_docs",
    "add_dataclass_arguments",
    "dataclass_overrides",
    "parse_set",
    "method_overrides",
    "parse_preference",
    "check_folder",
    "file_part",
    "read_fronts",
    "ROBOT_INSTANCE",
    "resolve_instances",
    "TSPLIB_ENV",
]


def file_part(text: str) -> str:
    """``text`` (a method label, an instance or set name: data) as one part of a file name, the one rule for
    every file name made from data: each run of characters other than letters, digits, ``_``, ``-`` and
    ``.`` becomes one ``-`` and leading dots and dashes are dropped, so the result never leaves its folder
    (``x/../../escaped`` -> ``x-..-..-escaped``); ``"x"`` where nothing is left."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", str(text)).lstrip(".-") or "x"


#: the environment variable naming the TSPLIB folder when --tsplib-dir is not given (Table III)
TSPLIB_ENV = "MOMTSP_TSPLIB_DIR"

#: the routes figure's scenario: the paper's robots had 50 targets and 3 agents (its coordinates
#: are not published: a fixed uniform instance stands in)
ROBOT_INSTANCE = {"n": 50, "n_agents": 3, "seed": 51}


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
            if (
                isinstance(node, ast.AnnAssign)
                and isinstance(node.target, ast.Name)
                and isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def add_dataclass_arguments(
    parser: argparse.ArgumentParser,
    cls: type,
    *,
    exclude: tuple[str, ...] = (),
    choices: dict[str, tuple] | None = None,
    title: str | None = None,
) -> list[str]:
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
            group.add_argument(
                _flag(f.name), type=type(default), default=None, help=help_text, choices=(choices or {}).get(f.name)
            )
        else:
            continue  # tuples and nested configs take a parser of their own in the command
        added.append(f.name)
    return added


def dataclass_overrides(args: argparse.Namespace, names: list[str]) -> dict:
    """``{field: value}`` of the flags among ``names`` that were given."""
    return {name: getattr(args, name) for name in names if getattr(args, name) is not None}


def parse_set(items: list[str]) -> list[tuple[str | None, str, object]]:
    """``--set [SOLVER.]FIELD=VALUE`` items as ``(solver or None, field, value)``; a value is read as
    JSON where it parses (numbers, true, lists), else kept as text."""
    out = []
    for item in items:
        match = re.fullmatch(r"(?:([\w-]+)\.)?(\w+)=(.*)", item)
        if not match:
            raise ValueError(f"--set takes [SOLVER.]FIELD=VALUE, got {item!r}")
        solver, name, text = match.groups()
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        out.append((solver, name, value))
    return out


def method_overrides(items: list[str], method: str) -> dict:
    """``--set`` items of one method (a ``SOLVER.`` prefix must name it)."""
    out = {}
    for solver, name, value in parse_set(items):
        if solver not in (None, method):
            raise ValueError(f"--set {solver}.{name}: this run solves with {method}, not {solver}")
        out[name] = value
    return out


def parse_preference(text: str | None):
    """``--preference W1,W2`` as a normalised preference (None when not given)."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"--preference takes W1,W2 (two numbers), got {text!r}") from None
    return normalize_preference(values)


def check_folder(path: str | os.PathLike, flag: str) -> Path:
    """Refuse ``path`` as an output folder before anything runs: it, or the first of its parents that
    exists, must be a folder that this process can write in (a probe file is made there and removed), so
    that ``--export afile/sub`` or a read-only or full place fails before the work, not after it."""
    path = Path(path)
    for where in (path, *path.parents):
        if where.exists():
            if not where.is_dir():
                raise ValueError(f"{flag} {path}: {where} is a file, not a folder")
            try:
                fd, probe = tempfile.mkstemp(prefix=".momtsp-probe.", dir=where)
                os.close(fd)
                os.unlink(probe)
            except OSError as exc:
                raise ValueError(f"{flag} {path}: cannot write in {where} ({exc.strerror or exc})") from None
            return path
    return path


def read_fronts(path: Path, count: int | None = None, n: int | None = None) -> np.ndarray:
    """``--fronts``: the per-instance normalized HV (``hv_norm``) of known fronts in ``path``, the first
    ``count`` of them; checked before any solving (its instances must have ``n`` nodes where the file
    says)."""
    from momtsp_env import open_npz

    with open_npz(path, "--fronts file") as data:
        if "hv_norm" not in data:
            raise ValueError(
                f"--fronts {path}: has no 'hv_norm' array (found {list(data)}); it must hold the "
                f"per-instance normalized HV of the known fronts"
            )
        hv = np.asarray(data["hv_norm"], dtype=float)
        coords = np.asarray(data["coords"]) if "coords" in data else None
    if n is not None and coords is not None and coords.shape[1:] != (n + 1, 2):
        raise ValueError(f"--fronts {path}: holds instances of {coords.shape[1] - 1} nodes, these have {n}")
    if hv.ndim != 1 or len(hv) < max(1, count or 0):
        raise ValueError(f"--fronts {path}: hv_norm holds {hv.shape} values, {count or 1} instances need one each")
    return hv if count is None else hv[:count]


def resolve_instances(spec: str, limit: int | None = None, tsplib_dir: str | Path | None = None) -> tuple[list, str]:
    """The instances an instance spec names, and a label for file names: a standard set (``N20A2``
    ...), a dataset ``.npz``, a TSPLIB ``name-A<k>`` (from ``tsplib_dir``) or ``robot`` (the routes
    figure's scenario); the first ``limit`` of them."""
    from momtsp_env import dataset, load_dataset, tsplib_instance, uniform

    if limit is not None and limit < 1:
        raise ValueError(f"--limit must be >= 1, got {limit}")
    if spec == "robot":
        return [
            uniform(ROBOT_INSTANCE["n"], ROBOT_INSTANCE["n_agents"], seed=ROBOT_INSTANCE["seed"], name="robot")
        ], spec
    if re.fullmatch(r".+-A\d+", spec) and not spec.endswith(".npz"):
        return [tsplib_instance(spec, tsplib_dir)], spec
    if spec.endswith(".npz"):
        insts, label = load_dataset(spec), Path(spec).stem
    else:
        insts, label = dataset(spec, num=limit), spec
    return (insts[:limit] if limit is not None else insts), label
