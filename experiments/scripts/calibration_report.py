"""The calibration report (#39): every curve of ``results/camo/calibration/*.csv`` as one table
(gap at the milestone budgets, with CPU seconds), one long csv and one plot, gap against training
instances and against CPU seconds. ``python -m experiments.scripts.calibration_report``."""

from __future__ import annotations

import csv
import io
import sys
from collections import defaultdict
from pathlib import Path

from momtsp_env.atomic import atomic_write

from .calibrate_rl4co import FIELDS, OUT, read_rows

#: the budgets the table reports (training instances, rounded: 10 k = 10,048 = one epoch)
MILESTONES = {1: "10 k", 3: "30 k", 10: "100 k", 30: "300 k"}


#: the commands behind the curves (the CAMO runs' folders are scratch, not kept: their logs' rows are in the csv)
HOW = """- RL4CO POMO, seed S (RL4CO 0.7.0 in `.venv-rl4co`: `python3 -m venv .venv-rl4co && .venv-rl4co/bin/pip install
  torch==2.13.0 rl4co==0.7.0`): `python -m experiments.scripts.calibrate_rl4co rl4co --seed S --epochs E`
  (`POMO(TSPEnv(num_loc=21), batch_size=64)`, Adam 1e-4, K = 21, RL4COTrainer's gradient clipping 1.0; float32,
  as CAMO's loop: the trainer's default 16-mixed falls back to bf16-mixed on a CPU, and this CPU has no bfloat16
  instructions; epochs of 10,048 instances, no validation runs).
- CAMO, seed S: `momtsp train --out DIR --agents-min 1 --agents-max 1 --n-min 20 --n-max 20
  --instances-per-epoch 10048 --val-instances 0 --snapshot-every 1 --threads 1 --seed S --epochs E` (the loop
  before #39), plus `--final-norm --grad-clip 1.0` (the fixed loop), plus `--first rotate` (the control, trained
  POMO's way); then `python -m experiments.scripts.calibrate_rl4co camo --run DIR --label LABEL --name NAME --seed S`.
"""


def curves(folder: Path) -> dict[tuple[str, int], list[dict]]:
    """``(label, seed) -> rows`` of every curve in ``folder``, epochs ascending."""
    found: dict[tuple[str, int], list[dict]] = defaultdict(list)
    for path in sorted(folder.glob("*.csv")):
        for row in read_rows(path):
            found[(row["label"], int(row["seed"]))].append(row)
    return {key: sorted(rows, key=lambda r: int(r["epoch"])) for key, rows in found.items()}


def _cell(row: dict | None, column: str) -> str:
    if row is None or not row.get(column):
        return "-"
    return f"{float(row[column]):.2f} % ({float(row['cpu_s']):,.0f} s)"


def table(found: dict[tuple[str, int], list[dict]]) -> str:
    """Markdown: one line per (loop, seed), the gap (CPU seconds) at each milestone, then POMO's protocol."""
    head = "| loop | seed | protocol | " + " | ".join(MILESTONES.values()) + " |"
    lines = [head, "|" + "---|" * (3 + len(MILESTONES))]
    for (label, seed), rows in found.items():
        by_epoch = {int(r["epoch"]): r for r in rows}
        for column, protocol in (("gap_pct", "own"), ("rotated_gap_pct", "every node the depot")):
            if not any(r.get(column) for r in rows):
                continue
            cells = [_cell(by_epoch.get(e), column) for e in MILESTONES]
            lines.append(f"| {label} | {seed} | {protocol} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(found: dict[tuple[str, int], list[dict]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from matplotlib.ticker import FuncFormatter

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=True)
    labels = list(dict.fromkeys(label for label, _ in found))
    for (label, seed), rows in found.items():
        color = f"C{labels.index(label)}"
        for column, style, what in (("gap_pct", "-", "own protocol"), ("rotated_gap_pct", "--", "every node the depot")):
            kept = [r for r in rows if r.get(column)]
            if not kept:
                continue
            for ax, x in zip(axes, ("instances", "cpu_s")):
                ax.plot([float(r[x]) for r in kept], [float(r[column]) for r in kept], style, color=color,
                        marker="os"[seed % 2], label=f"{label}, seed {seed}, {what}")
    for ax, xlabel in zip(axes, ("training instances", "training CPU seconds (one thread)")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if f"{v:g}".lstrip("0.")[:1] in ("2", "3", "5") else ""))
        ax.set_xlabel(xlabel)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("greedy gap to the optimum (%), 100 TSP instances")
    axes[0].legend(fontsize=7)
    fig.suptitle("21-city TSP (one agent): CAMO's loop beside RL4CO's POMO")
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120))
    plt.close(fig)


def write_report(folder: Path = OUT) -> Path:
    """``calibration.md``, ``.csv`` and ``.png`` beside ``folder``; returns the md's path."""
    found = curves(folder)
    base = folder.parent / "calibration"
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=FIELDS, extrasaction="ignore")
    writer.writeheader()
    for rows in found.values():
        writer.writerows(rows)
    atomic_write(base.with_suffix(".csv"), lambda f: f.write(text.getvalue().encode()))
    plot(found, base.with_suffix(".png"))
    md = base.with_suffix(".md")
    body = (
        "# CAMO's loop held against RL4CO's POMO (#39)\n\n"
        "Written by `python -m experiments.scripts.calibration_report` from the curves in `results/camo/calibration/`\n"
        "(`python -m experiments.scripts.calibrate_rl4co --help` says how each is made). Task: 20 uniform targets and\n"
        "the depot, one agent; test: 100 instances (seed 9100), optima from the project's exact solver. Each cell:\n"
        "mean gap of greedy decoding to the optimum, and the training process's CPU seconds (one thread) at that\n"
        "budget. `own` protocol: RL4CO K = 21 starts (every node first); CAMO K = 20 (depot first, the first target\n"
        "forced to each target). `every node the depot`: CAMO decoded POMO's way (each node made the depot once,\n"
        "one free greedy rollout each, best of 21).\n\n"
        f"{table(found)}\n\n![curves](calibration.png)\n\n## How each curve was made (one thread each)\n\n{HOW}"
    )
    atomic_write(md, lambda f: f.write(body.encode()))
    return md


if __name__ == "__main__":
    print(write_report())
    sys.exit(0)
