"""The README's benchmark and table commands run end to end at tiny budgets (smoke tests)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"


def _run(*args, timeout=300):
    proc = subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


pytestmark = pytest.mark.slow


def test_bench_env():
    out = _run("experiments.scripts.bench_env", "--episodes", "2")
    assert "parallel" in out and "peak memory" in out


def test_bench_moea_both_engines_and_profile():
    out = _run(
        "experiments.scripts.bench_moea", "--configs", "N20A2", "--methods", "nsga2", "mogls", "--generations", "5"
    )
    assert "pymoo/array" in out and "where the time goes" in out and "local search" in out


def test_engine_check(tmp_path):
    out = _run(
        "experiments.scripts.engine_check",
        "--methods",
        "nsga2",
        "--instances",
        "2",
        "--seeds",
        "1",
        "--n-gen",
        "5",
        "--out",
        str(tmp_path),
    )
    assert "Wilcoxon" in out and "nsga2" in out


def test_moea_table(tmp_path):
    _run(
        "experiments.scripts.moea_table",
        "--methods",
        "nsga2",
        "--n20",
        "2",
        "--n50",
        "0",
        "--n100",
        "0",
        "--set",
        "n_gen=5",
        "--workers",
        "1",
        "--cache",
        str(tmp_path),
        "--table",
        str(tmp_path / "t.md"),
    )
    assert "| nsga2 |" in (tmp_path / "t.md").read_text()


def test_check_exact():
    out = _run("experiments.scripts.check_exact", "--sizes", "8:2", "6:3")
    assert "8" in out


def test_reference_table(tmp_path):
    pytest.importorskip("pyvrp")
    _run(
        "experiments.scripts.reference_table",
        "--n20",
        "1",
        "--n50",
        "0",
        "--n100",
        "0",
        "--budget",
        "0.05",
        "--workers",
        "1",
        "--out",
        str(tmp_path),
    )
    assert (tmp_path / "table.md").is_file()


def test_bench_camo():
    out = _run(
        "experiments.scripts.bench_camo",
        "--configs",
        "N20A2",
        "--starts",
        "1",
        "--instances",
        "1",
        "--no-ia",
        "--threads",
        "1",
    )
    assert "N20A2" in out


def test_reproduce_dry_run_of_everything():
    if not (SHARED / "data" / "tsplib").is_dir():
        pytest.skip("table3 needs ../shared/data/tsplib")
    out = _run("experiments.cli", "reproduce", "all", "--dry-run", "--tsplib-dir", str(SHARED / "data" / "tsplib"))
    from experiments.artefacts import NAMES

    for name in NAMES:
        assert f"{name}:" in out
    assert out.count("estimated remaining") == len(NAMES) == 12


def test_marl_clients(tmp_path):
    pytest.importorskip("supersuit")
    _run("experiments.scripts.marl_clients", "--clients", "supersuit", "--out", str(tmp_path / "m.md"))
    assert "| supersuit |" in (tmp_path / "m.md").read_text()


def test_moea_budget_curves_resume_and_summarise(tmp_path):
    from experiments.scripts.moea_budget import checkpoints, read_curves

    assert checkpoints(4000) >= {1, 4000} and len(checkpoints(4000)) <= 41
    argv = (
        "experiments.scripts.moea_budget",
        "--methods",
        "nsga2",
        "--sets",
        "N20A2",
        "--instances",
        "1",
        "--scale",
        "0.05",
        "--store",
        str(tmp_path / "none"),
        "--out",
        str(tmp_path),
    )
    assert "nsga2_N20A2_0.csv: done" in _run(*argv)
    rows = read_curves(tmp_path)
    assert [r["generation"] for r in rows] == sorted(checkpoints(200)) and min(r["gap_best_pct"] for r in rows) == 0.0
    assert "done" not in _run(*argv)  # the run's file exists: not made again
    assert "| nsga2 | N20A2 | 1 |" in (tmp_path / "curves.md").read_text()
