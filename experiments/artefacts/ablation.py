"""The paper's ablation figure: the full CAMO against CAMO without gated aggregation and without conditional
attention, each trained from scratch on the same schedule with the same loop; the Gap column is to the full CAMO,
and a bar chart of it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from momtsp_env.plotting import save_figure

from experiments.harness.plots import figure
from experiments.harness.spec import Artefact, Method

__all__ = ["ARTEFACT", "ablation_chart"]

#: the three retrained by #39 at one budget with the fixed loop (camo/checkpoints/variants/README.md); the
#: earlier triple (camo-sampled, camo-wo-ga, camo-wo-ca: the loop before #39) stays for Table IV and the record
METHODS = (
    Method("CAMO", "camo", needs=("camo-ablation",)),
    Method("CAMO w/o GA", "camo", needs=("camo-ablation-wo-ga",)),
    Method("CAMO w/o CA", "camo", needs=("camo-ablation-wo-ca",)),
)


def ablation_chart(table: list[dict], path: Path) -> Path:
    """Bars of each variant's Gap to CAMO (%) per instance set."""
    sets = list(dict.fromkeys(d["set"] for d in table))
    variants = [m for m in dict.fromkeys(d["method"] for d in table) if m != "CAMO"]
    fig = figure(6.0, 3.4)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / max(1, len(variants))
    for k, m in enumerate(variants):
        values = [next((d.get("gap_to_camo") for d in table if d["method"] == m and d["set"] == s), None) for s in sets]
        xs = np.arange(len(sets)) + (k - (len(variants) - 1) / 2) * width
        heights = [v if v is not None else 0.0 for v in values]
        bars = ax.bar(xs, heights, width, label=m)
        for bar, v in zip(bars, values):
            ax.annotate(
                "n/a" if v is None else f"{v:.2f}",
                (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                ha="center",
                va="bottom",
                fontsize=7,
            )
    ax.set_xticks(np.arange(len(sets)), sets)
    ax.set_ylabel("Gap to CAMO (%)")
    ax.axhline(0, color="black", lw=0.8)
    ax.set_title("Ablation: HV gap of each variant to the full CAMO", fontsize=9)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def _section(plan, rows, table, out: Path) -> tuple[list[Path], str]:
    return [ablation_chart(table, out / "ablation.png")], ""


ARTEFACT = Artefact(
    "ablation",
    "Ablation: CAMO vs w/o GA vs w/o CA (the paper's ablation figure)",
    ("N20A2", "N50A3", "N100A4"),
    METHODS,
    {m.label: {"N20A2": 100, "N50A3": 20, "N100A4": 20} for m in METHODS},
    "Fig. Ablation",
    baseline="CAMO",
    section=_section,
)
