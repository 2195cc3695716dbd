"""Validation HV of CAMO checkpoints, to choose which one to ship.

    python -m experiments.scripts.validate_camo runs/x/best.pt runs/x/last.pt [--instances 10] [--starts 8]

Greedy decoding with ``--starts`` starts and 101 preferences on the training validation sets
(``camo.train.VALIDATION``: N20A2, N50A3, N100A4, seeds 7001-7003), none of them a test set. Prints
each checkpoint's mean normalized HV per set and the mean over the three sets.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import torch


def main(argv: list[str] | None = None) -> None:
    from camo.checkpoint import load_model
    from camo.train import TrainConfig, validate, validation_sets

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("--instances", type=int, default=10)
    parser.add_argument("--starts", type=int, default=8)
    parser.add_argument("--threads", type=int, default=0, help="torch CPU threads (0 = torch's default)")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    sets = validation_sets(args.instances)
    cfg = dataclasses.replace(TrainConfig(), val_starts=args.starts)
    print(f"{'checkpoint':<40} " + " ".join(f"{s:>8}" for s in sets) + f" {'mean':>8} {'s':>6}")
    for path in args.checkpoints:
        start = time.perf_counter()
        hv = validate(load_model(path), sets, cfg, torch.device("cpu"))
        mean = sum(hv.values()) / len(hv)
        print(
            f"{path:<40} "
            + " ".join(f"{hv[s]:>8.4f}" for s in sets)
            + f" {mean:>8.4f} {time.perf_counter() - start:>6.1f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
