"""The prepared GPU check (experiments/scripts/gpu_check.py) runs end to end on CPU at its tiny size."""

from __future__ import annotations

import json

from experiments.scripts.gpu_check import PAPER_SECONDS, main


def test_gpu_check_runs_on_cpu_at_a_tiny_size(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--tiny", "--device", "cpu"]) == 0
    report = json.loads((tmp_path / "gpu_check.json").read_text())
    assert [r["mode"] for r in report["training"]] == ["reinforce", "self-improve"]
    assert all(r["instances_per_hour"] > 0 for r in report["training"])
    assert report["training"][1]["labels"] == 8 and report["training"][1]["labels_per_hour"] > 0
    assert [r["config"] for r in report["inference"]] == list(PAPER_SECONDS)
    assert all(0 < r["hv"] < 1 and r["paper_a100_s"] == PAPER_SECONDS[r["config"]] for r in report["inference"])
    assert "| N100A4 |" in (tmp_path / "gpu_check.md").read_text() and not report["skipped"]


def test_gpu_check_skips_what_would_start_after_its_budget(tmp_path):
    assert main(["--out", str(tmp_path), "--tiny", "--device", "cpu", "--budget-s", "0"]) == 0
    report = json.loads((tmp_path / "gpu_check.json").read_text())
    assert report["training"] == [] and len(report["skipped"]) == 5
