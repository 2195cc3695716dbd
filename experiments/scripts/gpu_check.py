"""One prepared check for a CUDA machine (under 10 minutes there): training throughput of both loops
with AMP, and 100-instance inference at K = n against the paper's A100 times.

    python -m experiments.scripts.gpu_check --out gpu_check            # on the GPU machine (cuda if present)
    python -m experiments.scripts.gpu_check --out /tmp/gc --tiny        # a seconds-long CPU run (the tests' size)

1. ``--steps`` training steps of REINFORCE (the paper's settings: batch 64, n ~ U{20..100}, K = n)
   and of self-improvement (the same batch, labels of the same size made by the model first), from
   the shipped checkpoint, each in a throw-away run folder; instances per hour of each (for
   self-improvement: gradient instances, and labels per hour apart).
2. CAMO greedy at K = n, 101 preferences, on the first 100 instances of N20A2, N50A3 and N100A4,
   timed beside the paper's 10.55 / 20.77 / 55.31 s (Table I, one A100), with the mean HV.

Writes ``gpu_check.json`` and ``gpu_check.md`` into ``--out`` (atomically) and prints the table.
``--budget-s`` skips what would start after that many seconds, and the report says so.
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

import torch

from momtsp_env.atomic import atomic_write

#: the paper's CAMO times for 100 instances (Table I, NVIDIA A100)
PAPER_SECONDS = {"N20A2": 10.55, "N50A3": 20.77, "N100A4": 55.31}


def _device(name: str | None) -> torch.device:
    return torch.device(name or ("cuda" if torch.cuda.is_available() else "cpu"))


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def train_throughput(mode: str, steps: int, device: torch.device, tiny: bool) -> dict:
    """Instances per hour of ``steps`` steps of ``mode`` ("reinforce" or "self-improve")."""
    from camo.config import CAMOConfig, TrainConfig
    from camo.solver import DEFAULT_CHECKPOINT
    from camo.train import train

    size = (
        dict(batch_size=4, n_min=6, n_max=8, labels_per_epoch=8, label_samples=2)
        if tiny
        else dict(batch_size=64, n_min=20, n_max=100, labels_per_epoch=64 * max(1, steps // 4), label_samples=16)
    )
    cfg = TrainConfig(
        mode=mode,
        epochs=1,
        instances_per_epoch=steps * size["batch_size"],
        val_instances=0,
        amp=True,
        starts=0,
        save_every_s=1e9,
        **size,
    )
    model_cfg = CAMOConfig(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1) if tiny else None
    with tempfile.TemporaryDirectory() as tmp:
        _sync(device)
        start = time.perf_counter()
        train(tmp, cfg, model_cfg, init_from=None if tiny else DEFAULT_CHECKPOINT, device=str(device), progress=False)
        _sync(device)
        seconds = time.perf_counter() - start
        row = torch.load(Path(tmp) / "last.pt", weights_only=True)["log"][-1]
    result = {
        "mode": mode,
        "steps": steps,
        "batch_size": cfg.batch_size,
        "seconds": round(seconds, 2),
        "instances_per_hour": round(steps * cfg.batch_size / seconds * 3600),
    }
    if mode == "self-improve":
        result.update(
            labels=row["labelled"],
            label_s=row["label_s"],
            labels_per_hour=round(row["labelled"] / max(row["label_s"], 1e-9) * 3600),
            step_instances_per_hour=round(steps * cfg.batch_size / max(seconds - row["label_s"], 1e-9) * 3600),
        )
    return result


def inference_time(config: str, count: int, device: torch.device, tiny: bool) -> dict:
    """Seconds (and mean HV) of CAMO greedy, K = n, 101 preferences, on ``count`` instances of ``config``."""
    from momtsp_env import REFERENCE_POINTS, dataset, mean_normalized_hv
    from solvers import get_solver

    instances = dataset(config, num=count)
    solver = get_solver("camo", device=str(device), n_preferences=3 if tiny else 101)
    solver.solve_many(instances[:1])  # load the model and warm the kernels up
    _sync(device)
    start = time.perf_counter()
    fronts = solver.solve_many(instances)
    _sync(device)
    seconds = time.perf_counter() - start
    per_100 = seconds * 100 / count
    return {
        "config": config,
        "instances": count,
        "seconds": round(seconds, 2),
        "seconds_per_100": round(per_100, 2),
        "paper_a100_s": PAPER_SECONDS[config],
        "ratio_to_paper": round(per_100 / PAPER_SECONDS[config], 2),
        "hv": round(float(mean_normalized_hv([f.points for f in fronts], REFERENCE_POINTS[config])), 4),
    }


def _markdown(report: dict) -> str:
    lines = [
        f"# GPU check on {report['device']}",
        "",
        f"torch {report['torch']}, {report['when']}",
        "",
        "| loop | steps | batch | s | instances / h | labels / h |",
        "|---|---|---|---|---|---|",
    ]
    for r in report["training"]:
        lines.append(
            f"| {r['mode']} | {r['steps']} | {r['batch_size']} | {r['seconds']} | {r['instances_per_hour']:,} "
            f"| {r.get('labels_per_hour', '') and format(r['labels_per_hour'], ',')} |"
        )
    lines += [
        "",
        "| set | instances | s | s / 100 inst | paper (A100) s | ratio | HV |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in report["inference"]:
        lines.append(
            f"| {r['config']} | {r['instances']} | {r['seconds']} | {r['seconds_per_100']} | {r['paper_a100_s']} "
            f"| {r['ratio_to_paper']} | {r['hv']} |"
        )
    if report["skipped"]:
        lines += ["", "Skipped (over --budget-s): " + ", ".join(report["skipped"])]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="folder for gpu_check.json and gpu_check.md")
    parser.add_argument("--device", default=None, help="cuda, cuda:1, cpu (default: cuda when present)")
    parser.add_argument("--steps", type=int, default=200, help="training steps per loop")
    parser.add_argument("--instances", type=int, default=100, help="instances per inference set")
    parser.add_argument("--budget-s", type=float, default=540.0, help="start nothing after this many seconds")
    parser.add_argument("--tiny", action="store_true", help="tiny model and sizes (a CPU smoke run)")
    args = parser.parse_args(argv)
    device = _device(args.device)
    steps, count = (3, 1) if args.tiny else (args.steps, args.instances)
    started = time.perf_counter()
    report = {
        "device": torch.cuda.get_device_name(device)
        if device.type == "cuda"
        else f"cpu ({platform.processor() or 'cpu'})",
        "torch": torch.__version__,
        "when": time.strftime("%Y-%m-%d %H:%M:%S"),
        "training": [],
        "inference": [],
        "skipped": [],
    }
    jobs = [
        ("training", lambda m=m: train_throughput(m, steps, device, args.tiny), m)
        for m in ("reinforce", "self-improve")
    ]
    jobs += [("inference", lambda c=c: inference_time(c, count, device, args.tiny), c) for c in PAPER_SECONDS]
    for part, job, name in jobs:
        if time.perf_counter() - started > args.budget_s:
            report["skipped"].append(f"{part} {name}")
            continue
        report[part].append(job())
        print(json.dumps(report[part][-1]), flush=True)
    out = Path(args.out)
    atomic_write(out / "gpu_check.json", lambda f: f.write(json.dumps(report, indent=2).encode()))
    text = _markdown(report)
    atomic_write(out / "gpu_check.md", lambda f: f.write(text.encode()))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
