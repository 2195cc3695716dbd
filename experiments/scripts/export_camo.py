"""Ship a trained CAMO model: weights-only checkpoint plus its model card.

    python -m experiments.scripts.export_camo runs/camo-cpu/last.pt camo/checkpoints/camo.pt \
        --hardware "2-core CPU, 1 torch thread" --note "..."

Writes the target (no optimiser state) and its card (``--card``, default ``<target stem>.md`` beside
it; the shipped model's is ``camo/checkpoints/MODEL_CARD.md``): the model and training configs,
instances seen, wall time, hardware, and the validation HV of every epoch.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from camo.checkpoint import export_weights, read_checkpoint
from camo.train import VALIDATION
from momtsp_env.atomic import atomic_write


def model_card(data: dict, name: str) -> str:
    progress, log, card = data.get("progress", {}), data.get("log", []), data.get("card", {})
    policy = "MO-PARCO" if data.get("policy") == "mo-parco" else "CAMO"
    lines = [f"# {policy} model card: `{name}`", ""]
    lines += [f"- {k}: {v}" for k, v in card.items()]
    lines += [
        f"- instances seen: {progress.get('instances', 0):,}",
        f"- training wall time: {progress.get('wall_s', 0.0) / 3600:.2f} h"
        + (f" (CPU time {progress['cpu_s'] / 3600:.2f} h)" if "cpu_s" in progress else ""),
        f"- epochs finished: {progress.get('epoch', 0)} (+ {progress.get('step', 0)} steps of the next)",
        "",
        "## Model config",
        "",
        "```",
        *(f"{k} = {v}" for k, v in data["model_config"].items()),
        "```",
        "",
        "## Training config",
        "",
        "```",
        *(f"{k} = {v}" for k, v in data.get("train_config", {}).items()),
        "```",
        "",
        "## Per-epoch log (validation: greedy, 101 preferences, val_starts starts; seeds 7001-7003)",
        "",
    ]
    sets = [name for name, *_ in VALIDATION if any(f"val_hv_{name}" in row for row in log)]
    lines += [
        "| epoch | instances | wall h | CPU h | loss | reward | label gain % | labelled | "
        + " | ".join(f"val HV {s}" for s in sets)
        + " |",
        "|---|---|---|---|---|---|---|---|" + "---|" * len(sets),
    ]

    def cell(row: dict, key: str, spec: str, scale: float = 1.0) -> str:
        return format(row[key] / scale, spec) if key in row else ""

    for row in log:  # REINFORCE rows have a reward, self-improvement rows a label gain and a label count
        lines.append(
            f"| {row['epoch']} | {row['instances']:,} | {row['wall_s'] / 3600:.2f} | {cell(row, 'cpu_s', '.2f', 3600)} | "
            f"{row['loss']:.4f} | {cell(row, 'reward', '.4f')} | {cell(row, 'label_gain', '.2f')} | {cell(row, 'labelled', ',.0f')} | "
            + " | ".join(f"{row.get(f'val_hv_{s}', float('nan')):.4f}" for s in sets)
            + " |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("source", type=Path, help="training checkpoint (last.pt)")
    parser.add_argument("target", type=Path, help="shipped checkpoint to write")
    parser.add_argument("--hardware", default="", help="what it was trained on")
    parser.add_argument("--note", action="append", default=[], help="a line for the card (repeatable)")
    parser.add_argument("--card", type=Path, default=None, help="the card's path (default: <target stem>.md beside it)")
    args = parser.parse_args(argv)
    card = {"hardware": args.hardware} if args.hardware else {}
    for i, note in enumerate(args.note):
        card[f"note {i + 1}"] = note
    path = export_weights(args.source, args.target, card)
    text = model_card(read_checkpoint(path), path.name)
    card_path = args.card or path.with_name(f"{path.stem}.md")
    atomic_write(card_path, lambda f: f.write(text.encode()))
    print(f"wrote {path} and {card_path}")


if __name__ == "__main__":
    main()
