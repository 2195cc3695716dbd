"""Solvers from other packages: the example plugin of ``examples/plugin`` installed into a temporary folder (its
entry point in ``momtsp.solvers``), a module named by ``--plugin``, and a broken plugin said, not raised."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _momtsp(args: list[str], cwd: Path, site: Path | None = None, **env) -> subprocess.CompletedProcess:
    paths = [str(site)] if site else []
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join(paths + [str(ROOT)]), "OMP_NUM_THREADS": "1", **env}
    return subprocess.run(
        [sys.executable, "-m", "experiments.cli", *args], cwd=cwd, env=environment, capture_output=True, text=True
    )


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The example plugin package built and installed into a folder of its own (no network: its build needs only
    setuptools, already installed)."""
    pytest.importorskip("setuptools")
    target = tmp_path_factory.mktemp("site")
    source = tmp_path_factory.mktemp("plugin") / "plugin"  # a copy: the build writes nothing into the checkout
    shutil.copytree(ROOT / "examples" / "plugin", source, ignore=shutil.ignore_patterns("build", "*.egg-info"))
    done = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--target", str(target)]
        + [str(source)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    return target


def test_an_installed_plugin_is_a_solver_like_ours(site, tmp_path):
    listed = _momtsp(["solve", "--help"], tmp_path, site)
    assert "greedy-split" in listed.stdout
    solved = _momtsp(
        ["solve", "--method", "greedy-split", "--dataset", "N20A2", "--limit", "6", "--store", "st"]
        + ["--out", "gs.npz"],
        tmp_path,
        site,
    )
    assert solved.returncode == 0, solved.stderr
    ours = _momtsp(
        ["solve", "--method", "nsga2", "--dataset", "N20A2", "--limit", "6", "--set", "n_gen=30"]
        + ["--store", "st", "--out", "ns.npz"],
        tmp_path,
        site,
    )
    assert ours.returncode == 0, ours.stderr
    compared = _momtsp(["compare", "--store", "st", "--out", "cmp"], tmp_path, site)
    assert compared.returncode == 0, compared.stderr
    rows = {r["method"]: r for r in csv.DictReader((tmp_path / "cmp" / "compare.csv").open())}
    assert set(rows) == {"greedy-split", "NSGA-II"} and rows["greedy-split"]["vs NSGA-II: marker"] == "-"
    row = _momtsp(
        ["reproduce", "table1", "--methods", "NSGA-II", "greedy-split", "--sets", "N20A2", "--limit", "3"]
        + ["--set", "n_gen=20", "--out", "rep", "--workers", "1"],
        tmp_path,
        site,
    )
    assert row.returncode == 0, row.stderr
    assert "| greedy-split | " in (tmp_path / "rep" / "table1.md").read_text()


def test_a_plugin_module_registers_its_solver_and_a_broken_plugin_is_said(site, tmp_path):
    (tmp_path / "mine.py").write_text(
        "from dataclasses import dataclass\n"
        "from solvers import register\n"
        "from momtsp_greedy_split import GreedySplitSolver\n"
        "@dataclass\nclass Few:\n    restarts: int = 5\n"
        "register('few-splits', GreedySplitSolver, Few)\n"
    )
    with_module = _momtsp(
        ["--plugin", "mine", "solve", "--method", "few-splits", "--dataset", "N20A2"]
        + ["--limit", "2", "--out", "few.npz"],
        tmp_path,
        site,
    )
    assert with_module.returncode == 0, with_module.stderr
    by_env = _momtsp(
        ["solve", "--method", "few-splits", "--dataset", "N20A2", "--limit", "1", "--out", "e.npz"],
        tmp_path,
        site,
        MOMTSP_PLUGINS="mine",
    )
    assert by_env.returncode == 0, by_env.stderr
    missing = _momtsp(["--plugin", "not_a_module", "solve", "--help"], tmp_path, site)
    assert missing.returncode == 2 and "plugin module 'not_a_module' cannot be imported" in missing.stderr
    # a package whose entry point names a module that is not there
    info = site.parent / f"{site.name}-broken" / "broken_pkg-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-pkg\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[momtsp.solvers]\nbroken = no_such_module:Solver\n")
    both = os.pathsep.join([str(site), str(info.parent)])
    broken = _momtsp(["solve", "--method", "broken", "--dataset", "N20A2", "--limit", "1"], tmp_path, Path(both))
    assert broken.returncode == 2
    assert "solver 'broken' of broken-pkg (entry point 'no_such_module:Solver' in momtsp.solvers)" in broken.stderr
    assert "Traceback" not in broken.stderr
    fine = _momtsp(
        ["solve", "--method", "greedy-split", "--dataset", "N20A2", "--limit", "1", "--out", "f.npz"],
        tmp_path,
        Path(both),
    )
    assert fine.returncode == 0, fine.stderr  # the broken one breaks no other solver
    assert _momtsp(["--help"], tmp_path, Path(both)).returncode == 0
