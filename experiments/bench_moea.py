"""Benchmark the evolutionary solvers: seconds per 100 generations and full-budget time per instance.

    python -m experiments.bench_moea [--configs N20A2 N50A3 N100A4] [--methods nsga2 nsga3 moead mogls]
                                     [--quick] [--quick-methods moead]

One core (threads pinned to 1), the first instance of each standard dataset, seed 0, the paper's
budgets (NSGA-II/NSGA-III/MOEA-D 4,000 generations, MOGLS 10,000 iterations). For MOGLS a
"generation" is one iteration, so its per-100 figure is per 100 iterations. ``--quick`` runs 200
generations (iterations) and extrapolates the full budget instead of running it. Also prints the
normalized HV reached and the process's peak memory.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import resource
import time

from momtsp_env import REFERENCE_POINTS, dataset, normalized_hv
from solvers import get_solver, solver_config

BUDGET_FIELD = {"nsga2": "n_gen", "nsga3": "n_gen", "moead": "n_gen", "mogls": "n_iter"}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--configs", nargs="+", default=["N20A2", "N50A3", "N100A4"])
    parser.add_argument("--methods", nargs="+", default=list(BUDGET_FIELD))
    parser.add_argument("--quick", action="store_true", help="run 200 generations and extrapolate the full budget")
    parser.add_argument("--quick-methods", nargs="*", default=[], help="methods measured as with --quick")
    args = parser.parse_args(argv)
    print(f"{'config':<8} {'method':<7} {'budget':>7} {'s/100 gen':>10} {'full budget s':>14} {'HV':>8}")
    for config in args.configs:
        inst = dataset(config, num=1)[0]
        for method in args.methods:
            field = BUDGET_FIELD[method]
            full = getattr(solver_config(method), field)
            get_solver(method, progress=False, **{field: 3}).solve(inst, seed=0)  # JIT warm-up
            quick = args.quick or method in args.quick_methods
            budget = 200 if quick else full
            start = time.perf_counter()
            result = get_solver(method, progress=False, **{field: budget}).solve(inst, seed=0)
            seconds = time.perf_counter() - start
            per100 = 100 * seconds / budget
            total = per100 * full / 100 if quick else seconds
            hv = normalized_hv(result.points, REFERENCE_POINTS[config])
            note = " (extrapolated; HV after 200)" if quick else ""
            print(f"{config:<8} {method:<7} {budget:>7} {per100:>10.3f} {total:>14.1f} {hv:>8.4f}{note}", flush=True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory: {peak:.0f} MiB")


if __name__ == "__main__":
    main()
