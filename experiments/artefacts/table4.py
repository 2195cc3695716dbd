"""Table IV of the paper: CAMO trained on sampled sizes against CAMO trained on N100A4 alone, with each
checkpoint's training record below the tables."""

from __future__ import annotations

from pathlib import Path

from experiments.harness.scores import paper_numbers
from experiments.harness.spec import Artefact, Method

__all__ = ["ARTEFACT", "table4_cards"]

METHODS = (
    Method("CAMO (N100A4)", "camo", needs=("camo-n100a4",), paper="camo-n100a4"),
    Method("CAMO", "camo", needs=("camo-sampled",), paper="camo-sampled"),
)
#: CAMO takes about 3 / 13 / 60 s per instance at N50A3 / N100A4 / N200A4 on one core: 100 / 20 / 20
#: instances are about half an hour per model
COUNTS = {m.label: {"N50A3": 100, "N100A4": 20, "N200A4": 20} for m in METHODS}


def table4_cards(plan) -> str:
    """Training time and instances seen of each Table IV checkpoint, from the checkpoint itself."""
    from camo.checkpoint import read_checkpoint

    paper = paper_numbers()
    lines = [
        "",
        "## Training (from each checkpoint's own record)",
        "",
        "| method | checkpoint | instances seen | training wall h | hardware | paper training h |",
        "|---|---|---|---|---|---|",
    ]
    for cell in {c.method.label: c for c in plan.cells}.values():
        path = cell.meta.get("config", {}).get("checkpoint")
        paper_h = paper.get(("table4", cell.method.paper, "", "train_time_s"))
        paper_text = f"{paper_h / 3600:.2f}" if paper_h else ""
        if not path:
            lines.append(f"| {cell.method.label} | {cell.status} | | | | {paper_text} |")
            continue
        data = read_checkpoint(path)
        progress, card = data.get("progress", {}), data.get("card", {})
        lines.append(
            f"| {cell.method.label} | `{Path(path).name}` | {progress.get('instances', 0):,} | "
            f"{progress.get('wall_s', 0) / 3600:.2f} | {card.get('hardware', '')} | {paper_text} |"
        )
    return "\n".join(lines) + "\n"


def _versus(label: str) -> tuple[str, ...]:
    """Each row is tested against the model trained on sampled sizes, as the paper compares them."""
    return ("CAMO",)


def _section(plan, rows, table, out: Path) -> tuple[list[Path], str]:
    return [], table4_cards(plan)


ARTEFACT = Artefact(
    "table4",
    "Sampled sizes vs fixed N100A4 training (the paper's Table IV)",
    ("N50A3", "N100A4", "N200A4"),
    METHODS,
    COUNTS,
    "Table IV",
    section=_section,
    versus=_versus,
)
