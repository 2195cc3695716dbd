"""The calibration report (#39): every curve of ``results/camo/calibration/*.csv``, per task one table
(gap at the milestone budgets, with CPU seconds) and one plot (gap against training instances and
against CPU seconds), and one long csv. ``python -m experiments.scripts.calibration_report``."""

from __future__ import annotations

import csv
import io
import math
import sys
from collections import defaultdict
from pathlib import Path
from typing import NamedTuple

import numpy as np

from momtsp_env.atomic import atomic_write

from .calibrate_rl4co import DECODINGS, DECODINGS_CSV, FIELDS, OUT, TASKS, read_rows

#: a curve whose label starts so is an ablation of item 2: it goes in its own plot, beside the curves of
#: :data:`ABLATED` and the peer's, drawn under POMO's protocol only
ABLATION = "ablation:"
#: the loop the ablations change one thing of
ABLATED = "CAMO fixed loop, free starts from the depot (--first sample)"

#: the budgets the table reports (training instances, rounded: 10 k = 10,048 = one epoch)
MILESTONES = {1: "10 k", 3: "30 k", 5: "50 k", 10: "100 k", 20: "200 k", 30: "300 k"}


#: the commands behind the curves (the CAMO runs' folders are scratch, not kept: their logs' rows are in the csv)
HOW = """- RL4CO POMO, seed S (RL4CO 0.7.0 in `.venv-rl4co`: `python3 -m venv .venv-rl4co && .venv-rl4co/bin/pip install
  torch==2.13.0 rl4co==0.7.0`): `python -m experiments.scripts.calibrate_rl4co rl4co --seed S --epochs E`
  (`POMO(TSPEnv(num_loc=21), batch_size=64)`, Adam 1e-4, K = 21, RL4COTrainer's gradient clipping 1.0; float32,
  as CAMO's loop: the trainer's default 16-mixed falls back to bf16-mixed on a CPU, and this CPU has no bfloat16
  instructions; epochs of 10,048 instances, no validation runs).
- CAMO, seed S: `momtsp train --out DIR --agents-min 1 --agents-max 1 --n-min 20 --n-max 20
  --instances-per-epoch 10048 --val-instances 0 --snapshot-every 1 --threads 1 --seed S --epochs E` (the loop
  before #39), plus `--final-norm --grad-clip 1.0` (the fixed loop), plus `--first rotate` (the control, trained
  POMO's way: 21 encodings per instance) or `--first sample` (K = 20 free rollouts from the depot of one encoding,
  their mean the baseline: POMO's shared baseline without forced starts, at the depot loop's cost); then `python -m experiments.scripts.calibrate_rl4co camo --run DIR --label LABEL --name NAME --seed S`.
- `... (--first sample), rerun on the CPU of 2026-12-24`: the `--first sample` command, seed 0, again (20 epochs), on a
  CPU with bfloat16 instructions (AVX512-BF16; float32 throughout). Its vector kernels round differently from the
  first run's CPU, so the same seed gave another run (epoch 1: 5.69 % against 5.75 % under CAMO's protocol): it
  counts as a third run of the loop, not as the first one continued.
- `... (--first sample), bfloat16 autocast (--cpu-bf16)`: the `--first sample` command, seed 0, 10 epochs, plus
  `--cpu-bf16` (the training step under bfloat16 autocast; 2026-12-24, a CPU with AVX512-BF16), evaluated in
  float32 as every curve: item 4's accuracy check of bfloat16 against the float32 runs of the same loop.
- Item 2's ablations (seeds 0 and 1, 10 epochs): the `--first sample` command with one change, `--preference 0.5,0.5`,
  `--no-conditional-attention` or `--no-gated-aggregation`, labelled `ablation: ...`.
- mtsp2 (two agents, the makespan alone): RL4CO's `AttentionModel(MTSPEnv(num_loc=21, 2 agents, cost_type="minmax"),
  batch_size=64)` with its defaults (`... rl4co --task mtsp2 --seed S --epochs E`; RL4CO 0.7.0's POMO fails on
  this env: its multi-start indexes past the 20 targets); CAMO with `--agents-min 2 --agents-max 2 --preference 0,1`
  and the rest as above, decoded at preference (0, 1) (`... camo --task mtsp2 ...`).
"""


def curves(folder: Path) -> dict[str, dict[tuple[str, int], list[dict]]]:
    """``task -> (label, seed) -> rows`` of every curve in ``folder``, epochs ascending (a row without a
    task is a tsp row: the first curves predate the column)."""
    found: dict[str, dict[tuple[str, int], list[dict]]] = defaultdict(lambda: defaultdict(list))
    for path in sorted(folder.glob("*.csv")):
        for row in read_rows(path):
            row["task"] = row.get("task") or "tsp"
            found[row["task"]][(row["label"], int(row["seed"]))].append(row)
    return {
        task: {key: sorted(rows, key=lambda r: int(r["epoch"])) for key, rows in by_key.items()}
        for task, by_key in sorted(found.items(), key=lambda kv: list(TASKS).index(kv[0]))
    }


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


#: the first epoch a rate is fitted from (10 k instances: earlier points are the loops' first steep fall)
FIT_FROM = 1
#: the fewest points a rate is fitted to
FIT_POINTS = 3
#: a halving factor past this is printed as "over": the fit is flat
HALVE_MAX = 1000


class Rate(NamedTuple):
    """A fitted power law ``gap = a * instances ** -b`` of one curve: ``b``, its R² in log-log, the number of
    points and the first and last training instances they span."""

    b: float
    r2: float
    points: int
    first: int
    last: int


def rate(rows: list[dict], column: str) -> Rate | None:
    """The power law fitted by least squares in log-log to the rows of epoch :data:`FIT_FROM` on; None below
    :data:`FIT_POINTS` points."""
    kept = [r for r in rows if int(r["epoch"]) >= FIT_FROM and r.get(column) and float(r[column]) > 0]
    if len(kept) < FIT_POINTS:
        return None
    x = np.log([float(r["instances"]) for r in kept])
    y = np.log([float(r[column]) for r in kept])
    slope, intercept = np.polyfit(x, y, 1)
    residual = float(np.sum((y - (slope * x + intercept)) ** 2))
    total = float(np.sum((y - y.mean()) ** 2))
    r2 = (1.0 - residual / total) if total > 0 else math.nan
    return Rate(-float(slope), r2, len(kept), int(kept[0]["instances"]), int(kept[-1]["instances"]))


def rates_table(found: dict[tuple[str, int], list[dict]]) -> str:
    """Markdown: per (loop, seed, protocol) the fitted exponent b of :func:`rate`, its R², the range it was
    fitted on, and the factor of instances that halves the gap at that rate (``2 ** (1 / b)``)."""
    lines = [
        "| loop | seed | protocol | fitted on | b | R² | instances to halve the gap |",
        "|---|---|---|---|---|---|---|",
    ]
    for (label, seed), rows in found.items():
        for column, protocol in (("gap_pct", "own"), ("rotated_gap_pct", "every node the depot")):
            fit = rate(rows, column)
            if fit is None:
                continue
            factor = 2 ** (1 / fit.b) if fit.b > 0 else math.inf
            halve = f"x{factor:,.1f}" if factor < HALVE_MAX else f"over x{HALVE_MAX:,} (the fit barely falls)"
            lines.append(
                f"| {label} | {seed} | {protocol} | {fit.points} points, {fit.first:,}-{fit.last:,} | {fit.b:.3f} | "
                f"{fit.r2:.2f} | {halve} |"
            )
    return "\n".join(lines)


def decodings_table(rows: list[dict], task: str = "tsp") -> str:
    """Markdown: one line per (loop, seed, training instances), the gap under each decoding of
    :data:`DECODINGS` (``calibrate_rl4co decodings``); '' without rows for ``task``."""
    rows = [r for r in rows if r["task"] == task]
    if not rows:
        return ""
    names = [d for d in DECODINGS if any(r["decoding"] == d for r in rows)]
    cells: dict[tuple, dict[str, str]] = defaultdict(dict)
    for r in rows:
        cells[(r["label"], int(r["seed"]), int(r["instances"]))][r["decoding"]] = f"{float(r['gap_pct']):.2f} %"
    lines = ["| loop | seed | instances | " + " | ".join(names) + " |", "|" + "---|" * (3 + len(names))]
    for (label, seed, instances), by_name in sorted(cells.items(), key=lambda kv: (kv[0][0], kv[0][2], kv[0][1])):
        lines.append(f"| {label} | {seed} | {instances:,} | " + " | ".join(by_name.get(d, "-") for d in names) + " |")
    return "\n".join(lines)


def plot(
    found: dict[tuple[str, int], list[dict]],
    path: Path,
    title: str,
    columns: tuple[str, ...] = ("gap_pct", "rotated_gap_pct"),
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from matplotlib.ticker import FuncFormatter

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=True)
    labels = list(dict.fromkeys(label for label, _ in found))
    for (label, seed), rows in found.items():
        color = f"C{labels.index(label)}"
        for column, style, what in (
            ("gap_pct", "-", "own protocol"),
            ("rotated_gap_pct", "--", "every node the depot"),
        ):
            own_only = column == "gap_pct" and not any(r.get("rotated_gap_pct") for r in rows)  # the peer's
            kept = [r for r in rows if r.get(column) and (column in columns or own_only)]
            if not kept:
                continue
            for ax, x in zip(axes, ("instances", "cpu_s")):
                ax.plot(
                    [float(r[x]) for r in kept],
                    [float(r[column]) for r in kept],
                    style,
                    color=color,
                    marker="os"[seed % 2],
                    label=f"{label}, seed {seed}, {what}",
                )
    for ax, xlabel in zip(axes, ("training instances", "training CPU seconds (one thread)")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.yaxis.set_minor_formatter(
            FuncFormatter(lambda v, _: f"{v:g}" if f"{v:g}".lstrip("0.")[:1] in ("2", "3", "5") else "")
        )
        ax.set_xlabel(xlabel)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("greedy gap to the optimum (%), 100 test instances")
    handles, names = axes[0].get_legend_handles_labels()
    rows = (len(names) + 1) // 2
    fig.set_figheight(4.6 + 0.2 * rows)
    fig.legend(handles, names, loc="lower center", ncol=2, fontsize=7, frameon=False)  # below the axes, not over them
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.2 * rows / (4.6 + 0.2 * rows) + 0.02, 1, 1))
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120))
    plt.close(fig)


#: per task: the plot's file and title, and the table's heading
TITLES = {
    "tsp": ("calibration.png", "20 targets and the depot, one agent (TSP): CAMO's loop beside RL4CO's POMO"),
    "mtsp2": ("calibration-mtsp2.png", "20 targets, two agents, the makespan alone: CAMO's loop beside RL4CO's AM"),
}


def write_report(folder: Path = OUT) -> Path:
    """``calibration.md``, ``.csv`` and a png per task beside ``folder``; returns the md's path."""
    found = curves(folder)
    base = folder.parent / "calibration"
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=FIELDS, extrasaction="ignore")
    writer.writeheader()
    for by_key in found.values():
        for rows in by_key.values():
            writer.writerows(rows)
    atomic_write(base.with_suffix(".csv"), lambda f: f.write(text.getvalue().encode()))
    sections = []
    for task, by_key in found.items():
        png, title = TITLES[task]
        main = {key: rows for key, rows in by_key.items() if not key[0].startswith(ABLATION)}
        plot(main, folder.parent / png, title)
        sections.append(f"## {title}\n\n{table(main)}\n\n![curves]({png})\n")
        sections.append(
            "### The rate of each curve: gap = a · instances^-b, fitted in log-log from 10 k on\n\n"
            f"{rates_table(by_key)}\n\n"
            "A straight line in the plots' log-log axes; b is what the curve has shown so far, not a promise "
            "beyond its last point (a curve that flattens gives a smaller b on more points).\n"
        )
        ablations = {key: rows for key, rows in by_key.items() if key[0].startswith(ABLATION)}
        if ablations:
            png = png.replace(".png", "-ablations.png")
            beside = {key: rows for key, rows in main.items() if key[0] == ABLATED or key[0].startswith("RL4CO")}
            plot({**beside, **ablations}, folder.parent / png, f"{title}: one change at a time", ("rotated_gap_pct",))
            sections.append(
                f"### Item 2's ablations: one change at a time to `{ABLATED}`\n\n"
                f"{table({**{k: v for k, v in beside.items() if k[0] == ABLATED}, **ablations})}\n\n"
                f"![ablations]({png}) (dashed: every node the depot; solid: the peer's own protocol)\n"
            )
        decoded = decodings_table(read_rows(folder.parent / DECODINGS_CSV.name), task)
        if decoded:
            sections.append(
                "### The same models decoded every way (greedy unless sampled; 100 test instances)\n\n"
                "`python -m experiments.scripts.calibrate_rl4co decodings --run DIR --epoch E --label L "
                "--seed S` (`calibration_decodings.csv`): the best of K = 20 rollouts from the depot with "
                "the first target forced to each target (CAMO's protocol), of one free greedy rollout, of "
                "K free rollouts sampled (seed 0), of one free greedy rollout from each node made the "
                f"depot (POMO's symmetry).\n\n{decoded}\n"
            )
    md = base.with_suffix(".md")
    body = (
        "# CAMO's loop held against RL4CO (#39)\n\n"
        "Written by `python -m experiments.scripts.calibration_report` from the curves in `results/camo/calibration/`\n"
        "(`python -m experiments.scripts.calibrate_rl4co --help` says how each is made). Test: 100 instances of 20\n"
        "uniform targets and the depot (seed 9100), optima from the project's exact solver (one agent: the tour; two:\n"
        "the least makespan of the exact front). Each cell: mean gap of greedy decoding to the optimum, and the training\n"
        "process's CPU seconds (one thread) at that budget. `own` protocol: RL4CO's POMO K = 21 starts (every node\n"
        "first), its AM one greedy rollout; CAMO K = 20 (depot first, the first target forced to each target).\n"
        "`every node the depot` (one agent): CAMO decoded POMO's way (each node made the depot once, one free greedy\n"
        "rollout each, best of 21). CPU seconds compare only between curves run side by side in one session: the\n"
        "curves come from several sessions, and machines of this project differ up to 3.6x for the same CPU name.\n\n"
        + "\n".join(sections)
        + f"\n## How each curve was made (one thread each)\n\n{HOW}"
    )
    atomic_write(md, lambda f: f.write(body.encode()))
    return md


if __name__ == "__main__":
    print(write_report())
    sys.exit(0)
