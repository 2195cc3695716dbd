"""Do the two MOEA engines ("array" and pymoo's "pymoo") find equally good fronts?

    python -m experiments.scripts.engine_check [--methods nsga2 nsga3 moead] [--dataset N50A3] [--instances 10]
                                       [--seeds 2] [--n-gen 4000] [--workers 1] [--out results/moea/engine_check]

Both engines run every method on the first ``--instances`` instances of ``--dataset`` with seeds
``0..--seeds-1`` (the same runs for both). Per method it prints the mean normalized HV of each
engine, the mean paired difference (array - pymoo) with a 95 % bootstrap interval, the two-sided
Wilcoxon signed-rank p-value, and the mean seconds per run. The runs are kept in ``--out`` (one
resumable file per method, engine and seed), so an interrupted check resumes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.stats import wilcoxon

from momtsp_env import REFERENCE_POINTS, dataset

from experiments.run_files import solve_instances


def paired_summary(a: np.ndarray, b: np.ndarray, seed: int = 0) -> tuple[float, float, float, float]:
    """``(mean of a - b, 95 % bootstrap low, high, Wilcoxon p)`` for paired samples."""
    diff = a - b
    rng = np.random.default_rng(seed)
    boots = rng.choice(diff, size=(10_000, len(diff)), replace=True).mean(axis=1)
    low, high = np.quantile(boots, [0.025, 0.975])
    p = 1.0 if np.all(diff == 0) else float(wilcoxon(a, b).pvalue)
    return float(diff.mean()), float(low), float(high), p


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--methods", nargs="+", default=["nsga2", "nsga3", "moead"], choices=["nsga2", "nsga3", "moead"]
    )
    parser.add_argument("--dataset", default="N50A3", choices=sorted(REFERENCE_POINTS))
    parser.add_argument("--instances", type=int, default=10)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--n-gen", type=int, default=4000)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("results/moea/engine_check"))
    args = parser.parse_args(argv)
    insts = dataset(args.dataset, num=args.instances)
    ref = REFERENCE_POINTS[args.dataset]
    print(f"{args.dataset}, {args.instances} instances x {args.seeds} seeds, {args.n_gen} generations")
    print(
        f"{'method':<7} {'HV array':>9} {'HV pymoo':>9} {'diff':>10} {'95 % interval':>22} {'Wilcoxon p':>10} "
        f"{'s array':>8} {'s pymoo':>8}"
    )
    for method in args.methods:
        hv, seconds = {}, {}
        for engine in ("array", "pymoo"):
            runs = [
                solve_instances(
                    method,
                    insts,
                    label=args.dataset,
                    seed=1000 * s,
                    overrides={"engine": engine, "n_gen": args.n_gen},
                    ref=ref,
                    store=args.out / "cache",
                    out=args.out / f"{method}_{engine}_{args.dataset}_s{s}.npz",
                    workers=args.workers,
                )
                for s in range(args.seeds)
            ]
            hv[engine] = np.concatenate([r.hv for r in runs])
            seconds[engine] = float(np.mean(np.concatenate([r.seconds for r in runs])))
        mean, low, high, p = paired_summary(hv["array"], hv["pymoo"])
        print(
            f"{method:<7} {hv['array'].mean():>9.5f} {hv['pymoo'].mean():>9.5f} {mean:>+10.6f} "
            f"{f'[{low:+.6f}, {high:+.6f}]':>22} {p:>10.3f} {seconds['array']:>8.1f} {seconds['pymoo']:>8.1f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
