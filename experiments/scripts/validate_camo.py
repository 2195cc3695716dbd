"""Validation HV of CAMO checkpoints, to choose which one to ship.

    python -m experiments.scripts.validate_camo runs/x/best.pt runs/x/last.pt [--instances 100] [--starts 8]
        [--against camo/checkpoints/camo.pt] [--csv results/camo/validate.csv]

Greedy decoding with ``--starts`` starts and 101 preferences on the training validation sets
(``camo.config.VALIDATION``: N20A2, N50A3, N100A4, seeds 7001-7003), none of them a test set. Prints
each checkpoint's mean normalized HV per set and the mean over the three sets. With ``--against``, each
checkpoint is also held against that one on the same instances: the mean per-instance HV difference, the
wins / ties / losses and a two-sided Wilcoxon signed-rank test per set and over all the sets' instances
together, Holm's correction within each set (``experiments.harness.stats``: one family per set and baseline). ``--csv`` keeps every per-instance HV.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import time

import numpy as np
import torch

ALL = "all"  # the pooled comparison: every set's instances together


def comparisons(per_instance: dict[str, dict[str, np.ndarray]], baseline: str) -> list:
    """Each checkpoint but ``baseline`` against it, per set and pooled (:data:`ALL`), Holm-corrected
    within each set: a list of ``experiments.harness.stats.Paired``. ``per_instance``: checkpoint -> set ->
    (instances,) HV, every checkpoint on the same instances."""
    from experiments.harness.stats import mark_all, paired_test

    def with_pooled(sets: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {**sets, ALL: np.concatenate(list(sets.values()))}

    def by_index(values: np.ndarray) -> dict[str, float]:
        return {str(i): float(v) for i, v in enumerate(values)}

    base = with_pooled(per_instance[baseline])
    tests = []
    for path, sets in per_instance.items():
        if path == baseline:
            continue
        for name, row in with_pooled(sets).items():
            tests.append(paired_test(path, baseline, name, by_index(row), by_index(base[name])))
    return mark_all(tests)


def per_instance_csv(per_instance: dict[str, dict[str, np.ndarray]]) -> str:
    """``checkpoint,set,instance,hv`` rows of every per-instance HV."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["checkpoint", "set", "instance", "hv"])
    for path, sets in per_instance.items():
        for name, values in sets.items():
            writer.writerows([path, name, i, f"{v:.6f}"] for i, v in enumerate(values))
    return out.getvalue()


def main(argv: list[str] | None = None) -> None:
    from camo.checkpoint import load_model
    from camo.train import TrainConfig, validation_sets
    from camo.validation import validate_instances
    from momtsp_env.atomic import atomic_write_text

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("--instances", type=int, default=100, help="validation instances per set")
    parser.add_argument("--starts", type=int, default=8)
    parser.add_argument("--against", help="a checkpoint to hold every other against (paired tests); scored too")
    parser.add_argument("--csv", help="write every per-instance HV here (checkpoint,set,instance,hv)")
    parser.add_argument("--threads", type=int, default=0, help="torch CPU threads (0 = torch's default)")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    paths = list(dict.fromkeys(([args.against] if args.against else []) + args.checkpoints))
    sets = validation_sets(args.instances)
    cfg = dataclasses.replace(TrainConfig(), val_starts=args.starts)
    width = max(40, *(len(p) for p in paths))
    print(f"{'checkpoint':<{width}} " + " ".join(f"{s:>8}" for s in sets) + f" {'mean':>8} {'s':>6}")
    per_instance: dict[str, dict[str, np.ndarray]] = {}
    for path in paths:
        start = time.perf_counter()
        hv = validate_instances(load_model(path), sets, cfg, torch.device("cpu"))
        per_instance[path] = hv
        means = {name: float(values.mean()) for name, values in hv.items()}
        mean = sum(means.values()) / len(means)
        print(
            f"{path:<{width}} "
            + " ".join(f"{means[s]:>8.4f}" for s in sets)
            + f" {mean:>8.4f} {time.perf_counter() - start:>6.1f}",
            flush=True,
        )
    if args.csv:
        atomic_write_text(args.csv, per_instance_csv(per_instance))
    if args.against and len(paths) > 1:
        print(
            f"\nagainst {args.against}: mean HV difference, W/T/L (Holm's p, n); + higher, - lower, ≈ not significant"
        )
        tests = comparisons(per_instance, args.against)
        names = [*sets, ALL]
        print(f"{'checkpoint':<{width}} " + " ".join(f"{s:>30}" for s in names))
        for path in paths[1:]:
            cells = {t.set_name: t.cell() for t in tests if t.method == path}
            print(f"{path:<{width}} " + " ".join(f"{cells[s]:>30}" for s in names))


if __name__ == "__main__":
    main()
