"""Ship a trained CAMO model: weights-only checkpoint plus its model card.

    python -m experiments.scripts.export_camo runs/camo-cpu/last.pt camo/checkpoints/camo.pt \
        --hardware "2-core CPU, 1 torch thread" --note "..."

``--as-is`` ships a file already without optimiser state (a run's snapshot) byte for byte instead: its
sha256, by which the solve cache keys every cached row of it, stays, and the card's facts go only into
the card. Writes the target (no optimiser state) and its card (``--card``, default ``<target stem>.md`` beside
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


def _card(args: argparse.Namespace, card: dict) -> dict:
    """``card`` with ``--hardware`` and the ``--note`` lines added, numbered after its own notes."""
    if args.hardware:
        card["hardware"] = args.hardware
    first = sum(1 for key in card if key.startswith("note ")) + 1
    for i, note in enumerate(args.note):
        card[f"note {first + i}"] = note
    return card


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("source", type=Path, help="training checkpoint (last.pt)")
    parser.add_argument("target", type=Path, help="shipped checkpoint to write")
    parser.add_argument("--hardware", default="", help="what it was trained on")
    parser.add_argument("--note", action="append", default=[], help="a line for the card (repeatable)")
    parser.add_argument("--card", type=Path, default=None, help="the card's path (default: <target stem>.md beside it)")
    parser.add_argument(
        "--as-is",
        action="store_true",
        help="copy SOURCE byte for byte (a weights-only snapshot: its sha256, the solve cache's key, stays)",
    )
    args = parser.parse_args(argv)
    if args.as_is:
        data = read_checkpoint(args.source)
        if "optimizer" in data:
            raise ValueError(f"--as-is ships a weights-only file; {args.source} holds optimiser state: drop --as-is")
        path, blob = args.target, args.source.read_bytes()
        atomic_write(path, lambda f: f.write(blob))
        data = {**data, "card": _card(args, dict(data.get("card", {})))}  # its own facts first, then these
    else:
        path = export_weights(args.source, args.target, _card(args, {}))
        data = read_checkpoint(path)
    text = model_card(data, path.name)
    card_path = args.card or path.with_name(f"{path.stem}.md")
    atomic_write(card_path, lambda f: f.write(text.encode()))
    print(f"wrote {path} and {card_path}")


if __name__ == "__main__":
    main()
