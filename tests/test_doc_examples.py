"""Every python and bash block of the README and the docs runs (``tests/doc_blocks.py`` says how blocks
opt out), from a folder outside the checkout, so a block that leans on the checkout's files fails here;
every python block runs alone, in a namespace of its own, as a reader who pastes it would run it."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import types
from pathlib import Path

import pytest

from doc_blocks import ROOT, blocks, pages

PAGES = [p for p in pages() if blocks(p)]


def _runnable(page: Path, language: str) -> list:
    out = []
    for block in blocks(page):
        if block.language != language or block.needs is not None:
            continue
        missing = [m for m in block.requires if importlib.util.find_spec(m) is None]
        if missing:
            continue
        out.append(block)
    return out


def test_every_block_that_does_not_run_says_why():
    for page in pages():
        for block in blocks(page):
            if block.needs is not None:
                assert len(block.needs) > 8, f"{block.page}:{block.line}: '# needs:' must say what it needs"


def _free_names(code: str) -> set[str]:
    """Names ``code`` reads that it neither defines, imports nor gets from the builtins."""
    import ast
    import builtins

    tree = ast.parse(code)
    bound, read = set(dir(builtins)), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            (read if isinstance(node.ctx, ast.Load) else bound).add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            bound.add(node.name)
        elif isinstance(node, ast.alias):
            bound.add((node.asname or node.name).split(".")[0])
        elif isinstance(node, ast.arg):
            bound.add(node.arg)
        elif isinstance(node, ast.ExceptHandler) and node.name:
            bound.add(node.name)
    return read - bound


def test_every_python_block_stands_alone_even_those_not_run_here():
    """A block pasted alone must not need a name an earlier block defined (round five: docs/marl.md's RLlib
    block raised NameError: ParallelPettingZooEnv), including the ``# needs:`` blocks the suite never runs."""
    leaning = [
        f"{block.page}:{block.line}: uses {sorted(free)} without defining or importing them"
        for page in pages()
        for block in blocks(page)
        if block.language == "python" and (free := _free_names(block.code))
    ]
    assert not leaning, "\n".join(leaning)


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_python_blocks_run(page, tmp_path, monkeypatch):
    runnable = _runnable(page, "python")
    if not runnable:
        pytest.skip("no python block to run on this page")
    import solvers

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(solvers, "_REGISTRY", dict(solvers._REGISTRY))  # a page may register a solver
    for block in runnable:  # each block alone, in a namespace of its own: a reader pastes one block
        module = types.ModuleType("doc_example")  # a real module: dataclasses look their module up
        monkeypatch.setitem(sys.modules, module.__name__, module)
        try:
            exec(compile(block.code, f"{block.page}:{block.line}", "exec"), module.__dict__)
        except Exception as exc:  # the page and line of the block, not this file's
            pytest.fail(f"{block.page}:{block.line}: {type(exc).__name__}: {exc}")


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_bash_blocks_run(page, tmp_path):
    runnable = _runnable(page, "bash")
    if not runnable:
        pytest.skip("no bash block to run on this page")
    env = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
        "OMP_NUM_THREADS": "1",
    }
    for block in runnable:
        proc = subprocess.run(
            ["bash", "-euo", "pipefail", "-c", block.code],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert proc.returncode == 0, f"{block.page}:{block.line} exited {proc.returncode}:\n{proc.stderr[-3000:]}"


#: a development session's number is nothing a reader can look up: what users read dates its runs by date,
#: commit or machine
SESSION_NUMBER = re.compile(r"\b[Ss]essions? \d+")
#: the text users read: the docs, the README, the model cards, results/ and the training runs' index
READ_BY_USERS = ("README.md", "docs", "camo/checkpoints", "results", "runs/README.md")
TEXT = {".md", ".txt", ".csv", ".rst", ".html"}


def test_what_users_read_dates_runs_by_date_commit_or_machine_not_by_session_number():
    found = []
    for part in READ_BY_USERS:
        top = ROOT / part
        for path in [top] if top.is_file() else sorted(p for p in top.rglob("*") if p.suffix in TEXT):
            for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                found += [f"{path.relative_to(ROOT)}:{number}: {m[0]}" for m in SESSION_NUMBER.finditer(line)]
    assert found == [], "\n".join(found[:20])
