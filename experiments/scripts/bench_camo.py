"""Benchmark CAMO: inference time (and HV) for 100 instances x 101 preferences, and training speed.

    python -m experiments.scripts.bench_camo [--checkpoint camo/checkpoints/camo.pt] [--threads 2]
        [--configs N20A2 N50A3 N100A4] [--starts 1 8 n] [--instances 100] [--no-ia] [--train]
        [--parco-rows N200A6 ...]

Inference: greedy decoding of the first ``--instances`` standard instances (batched across them),
for each K in ``--starts`` (``n`` = all nodes), without and with the 8-fold augmentation (IA). When
fewer than 100 instances are run the time for 100 is extrapolated linearly (decoding cost is linear
in the instance count) and marked so. ``--train`` measures training instances per hour for the
curriculum stages of the shipped run and the paper's mixed schedule (a few steps each, paper
architecture). Prints the process's peak memory.
"""

from __future__ import annotations

import argparse
import resource
import time

import torch

from momtsp_env import REFERENCE_POINTS, dataset, mean_normalized_hv, replay_many, uniform_preferences

#: training schedules timed by --train: (label, n_min, n_max, starts (0 = n))
TRAIN_SCHEDULES = (("n 20-30, K 20", 20, 30, 20), ("n 20-50, K 25", 20, 50, 25), ("paper: n 20-100, K n", 20, 100, 0))


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def bench_inference(model, configs, starts_list, count, ia_modes) -> None:
    from camo.inference import decode_instances

    prefs = uniform_preferences(101)
    print(f"{'config':<8} {'IA':<3} {'K':>4} {'instances':>9} {'s measured':>10} {'s / 100 inst':>13} {'HV':>8}")
    for config in configs:
        instances = dataset(config, num=count)
        n = instances[0].n
        for augment in ia_modes:
            for spec in starts_list:
                k = n if spec == "n" else min(int(spec), n)
                start = time.perf_counter()
                routes = decode_instances(model, instances, prefs, starts=k, augment=augment)
                seconds = time.perf_counter() - start
                fronts = [replay_many(i, r) for i, r in zip(instances, routes)]
                hv = mean_normalized_hv(fronts, REFERENCE_POINTS[config])
                per100 = seconds * 100 / count
                mark = "" if count == 100 else " (extrapolated)"
                print(
                    f"{config:<8} {'yes' if augment else 'no':<3} {k:>4} {count:>9} {seconds:>10.1f} {per100:>13.1f}{mark} {hv:>8.4f}",
                    flush=True,
                )


def bench_parco_rows(checkpoint: str, configs, count: int, preferences: int, repeats: int) -> None:
    """MO-PARCO at K = n with and without :attr:`MOPARCOModel.skip_forced_rows`, interleaved in one run,
    best of ``repeats`` each in CPU seconds of this process; the routes must be identical."""
    from camo.checkpoint import load_model
    from camo.inference import decode_instances
    from camo.parco import MOPARCOModel

    model = load_model(checkpoint)
    prefs = uniform_preferences(preferences)
    print(f"\nMO-PARCO checkpoint: {checkpoint}")
    print(f"{'config':<8} {'instances x prefs':>17} {'CPU s all rows':>15} {'CPU s skipping':>15} {'ratio':>6} routes")
    for config in configs:
        instances = dataset(config, num=count)
        best, routes = {False: float("inf"), True: float("inf")}, {}
        for _ in range(repeats):
            for skip in (False, True):
                MOPARCOModel.skip_forced_rows = skip
                start = time.process_time()
                routes[skip] = decode_instances(model, instances, prefs, starts=0)
                best[skip] = min(best[skip], time.process_time() - start)
        MOPARCOModel.skip_forced_rows = True
        same = "identical" if routes[False] == routes[True] else "DIFFER"
        print(
            f"{config:<8} {f'{count} x {preferences}':>17} {best[False]:>15.1f} {best[True]:>15.1f} "
            f"{best[False] / best[True]:>6.2f} {same}",
            flush=True,
        )


def bench_training(steps: int) -> None:
    from camo.model import CAMOModel
    from camo.train import TrainConfig, train_step

    print(f"\n{'training schedule':<22} {'steps':>5} {'s/step':>7} {'instances/h':>12} {'% bwd + Adam':>14}")
    for label, n_min, n_max, starts in TRAIN_SCHEDULES:
        cfg = TrainConfig(n_min=n_min, n_max=n_max, starts=starts)
        torch.manual_seed(0)
        model = CAMOModel().train()
        opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        train_step(model, model, opt, cfg, 0, 0, torch.device("cpu"))  # warm-up
        start = time.perf_counter()
        for step in range(1, steps + 1):
            train_step(model, model, opt, cfg, 0, step, torch.device("cpu"))
        per = (time.perf_counter() - start) / steps
        share = _backward_share(lambda: train_step(model, model, opt, cfg, 0, steps + 1, torch.device("cpu")))
        print(
            f"{label:<22} {steps:>5} {per:>7.2f} {3600 * cfg.batch_size / per:>12,.0f} {100 * share:>14.0f}", flush=True
        )


def _backward_share(step) -> float:
    """Share of one profiled training step spent in backward and the optimizer (its marked range)."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU]) as prof:
        step()
    from camo.train import BACKWARD_RANGE

    events = prof.key_averages()
    total = sum(e.self_cpu_time_total for e in events)
    backward = sum(e.cpu_time_total for e in events if e.key == BACKWARD_RANGE)
    return backward / total if total else float("nan")


def main(argv: list[str] | None = None) -> None:
    from camo.checkpoint import load_model
    from camo.solver import DEFAULT_CHECKPOINT

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT))
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--configs", nargs="*", default=["N20A2", "N50A3", "N100A4"])
    parser.add_argument("--starts", nargs="+", default=["1", "8", "n"], help="K values; 'n' = all nodes")
    parser.add_argument("--instances", type=int, default=100)
    parser.add_argument("--no-ia", action="store_true", help="skip the augmented (CAMO-IA) runs")
    parser.add_argument("--train", action="store_true", help="also time training steps")
    parser.add_argument("--train-steps", type=int, default=5)
    parser.add_argument(
        "--parco-rows",
        nargs="*",
        default=[],
        metavar="CONFIG",
        help="time MO-PARCO (mo-parco.pt, K = n, --instances x 11 preferences, best of 2) with and "
        "without skipping forced rollouts on these sets",
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    print(f"torch threads: {args.threads}; checkpoint: {args.checkpoint}")
    if args.configs:
        model = load_model(args.checkpoint)
        bench_inference(model, args.configs, args.starts, args.instances, [False] if args.no_ia else [False, True])
    if args.train:
        bench_training(args.train_steps)
    if args.parco_rows:
        from camo.solver import MOPARCO_CHECKPOINT

        bench_parco_rows(str(MOPARCO_CHECKPOINT), args.parco_rows, args.instances, 11, 2)
    print(f"peak memory: {_peak_mib():.0f} MiB")


if __name__ == "__main__":
    main()
