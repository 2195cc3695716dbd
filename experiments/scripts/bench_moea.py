"""Benchmark the evolutionary solvers: full-budget seconds per instance, both engines in one run,
and where a generation's time goes.

    python -m experiments.scripts.bench_moea [--configs N20A2 N50A3 N100A4] [--methods nsga2 nsga3 moead mogls]
                                     [--engines pymoo array] [--quick] [--repeats 1] [--no-profile] [--twin]

One core (threads pinned to 1), the first instance of each standard dataset, seed 0, the paper's
budgets (NSGA-II/NSGA-III/MOEA-D 4,000 generations, MOGLS 10,000 iterations; MOGLS has one
engine). ``--quick`` runs 200 generations and extrapolates the full budget. For every (config,
method) it prints seconds and HV per engine and the pymoo/array ratio; ``--repeats`` keeps the
fastest of several runs. The profile (array engine, full budget) splits a run into the local search,
the variation kernels (OX, inversion, duplicate hashes, evaluation), the survival or replacement
step (pymoo's functions) and the rest (Python glue, selection, replay). ``--twin`` runs NSGA-II's all-numba
twin (:mod:`experiments.scripts.nsga2_twin`: the same algorithm and kernels, its whole loop in numba) beside
NSGA-II's engines at the same budget, with the solver/twin time ratio and both HVs (the twin's front is its
final population's non-dominated set, scored as the solver's is). Ends with the peak memory.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import contextlib
import resource
import time

from momtsp_env import REFERENCE_POINTS, dataset, non_dominated, normalized_hv
from solvers import get_solver, solver_config

#: each method's generations field (its config's GENERATIONS, :func:`solvers.stop.stop_of`)
BUDGET_FIELD = {m: type(solver_config(m)).GENERATIONS for m in ("nsga2", "nsga3", "moead", "mogls")}
ENGINE_METHODS = ("nsga2", "nsga3", "moead")

#: profiled parts: name -> [(module, attribute)] whose calls are timed
PARTS = {
    "local search": [("solvers.operators", "search_rows")],  # every MOEA's calls go through MTSPProblem
    "variation kernels": [
        ("solvers.operators", "order_crossover"),
        ("solvers.operators", "inversion"),
        ("solvers.operators", "canonical_hashes"),
        ("solvers.operators", "population_objectives"),
    ],
    "survival / replacement": [
        ("solvers.array_moea", "rank_and_crowding"),
        ("solvers.array_moea.ArrayNSGA3", "_survive"),
        ("solvers.array_moea", "moead_replacement"),
    ],
}


@contextlib.contextmanager
def timed_parts():
    """Time every call of the functions in :data:`PARTS`; yields ``{part: seconds}``."""
    import importlib

    totals = {part: 0.0 for part in PARTS}
    saved = []
    for part, targets in PARTS.items():
        for module, name in targets:
            path = module.split(".")
            try:
                owner = importlib.import_module(module)
            except ModuleNotFoundError:  # a class inside a module
                owner = getattr(importlib.import_module(".".join(path[:-1])), path[-1])
            original = getattr(owner, name)

            def wrapper(*args, _f=original, _part=part, **kwargs):
                start = time.perf_counter()
                try:
                    return _f(*args, **kwargs)
                finally:
                    totals[_part] += time.perf_counter() - start

            setattr(owner, name, wrapper)
            saved.append((owner, name, original))
    try:
        yield totals
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)


def fastest(solve, config: str, repeats: int) -> tuple[float, float]:
    """Fastest of ``repeats`` calls of ``solve() -> front points (k, 2)`` (seconds) and the normalized HV reached."""
    best, hv = float("inf"), 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        points = solve()
        best = min(best, time.perf_counter() - start)
        hv = normalized_hv(points, REFERENCE_POINTS[config])
    return best, hv


def run(method: str, config: str, inst, budget: int, engine: str | None, repeats: int) -> tuple[float, float]:
    """Fastest of ``repeats`` solves (seconds) and the normalized HV reached."""
    options = {
        BUDGET_FIELD[method]: budget,
        "budget": "paper",
        **({"engine": engine} if engine else {}),
    }  # exactly budget
    return fastest(lambda: get_solver(method, progress=False, **options).solve(inst, seed=0).points, config, repeats)


def run_twin(config: str, inst, budget: int, repeats: int) -> tuple[float, float]:
    """Fastest of ``repeats`` runs of NSGA-II's all-numba twin (seconds) and the normalized HV reached, with the
    settings :func:`run` gives the solver (the paper budget)."""
    from experiments.scripts.nsga2_twin import nsga2_twin

    cfg = solver_config("nsga2", budget="paper")

    def solve():
        _, F = nsga2_twin(inst, cfg, budget, seed=0)
        return F[non_dominated(F)]

    return fastest(solve, config, repeats)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--configs", nargs="+", default=["N20A2", "N50A3", "N100A4"])
    parser.add_argument("--methods", nargs="+", default=list(BUDGET_FIELD), choices=list(BUDGET_FIELD))
    parser.add_argument("--engines", nargs="+", default=["pymoo", "array"], choices=["pymoo", "array"])
    parser.add_argument("--quick", action="store_true", help="run 200 generations and extrapolate the full budget")
    parser.add_argument("--generations", type=int, default=None, help="run this many generations and extrapolate")
    parser.add_argument("--repeats", type=int, default=1, help="keep the fastest of this many runs")
    parser.add_argument("--no-profile", action="store_true", help="skip the profile of the array engine")
    parser.add_argument("--twin", action="store_true", help="run NSGA-II's all-numba twin beside its engines")
    args = parser.parse_args(argv)
    head = (
        f"{'config':<8} {'method':<7} {'engine':<7} {'budget':>7} {'full budget s':>14} {'HV':>8} {'pymoo/array':>12}"
    )
    print(head)
    profiles = []
    for config in args.configs:
        inst = dataset(config, num=1)[0]
        for method in args.methods:
            field = BUDGET_FIELD[method]
            full = getattr(solver_config(method), field)
            budget = args.generations or (200 if args.quick else full)
            engines = args.engines if method in ENGINE_METHODS else [None]
            seconds = {}
            for engine in engines:
                run(method, config, inst, 3, engine, 1)  # JIT warm-up
                s, hv = run(method, config, inst, budget, engine, args.repeats)
                seconds[engine] = s * full / budget
                ratio = (
                    f"{seconds['pymoo'] / seconds['array']:>12.2f}" if engine == "array" and "pymoo" in seconds else ""
                )
                note = f" (extrapolated; HV after {budget})" if budget != full else ""
                print(
                    f"{config:<8} {method:<7} {engine or '-':<7} {budget:>7} {seconds[engine]:>14.2f} {hv:>8.5f} {ratio}{note}",
                    flush=True,
                )
            if args.twin and method == "nsga2":
                run_twin(config, inst, 3, 1)  # JIT warm-up
                s, hv = run_twin(config, inst, budget, args.repeats)
                twin = s * full / budget
                note = f" (extrapolated; HV after {budget})" if budget != full else ""
                ratios = "  ".join(f"{e}/twin {seconds[e] / twin:.2f}" for e in engines if e)
                print(
                    f"{config:<8} {method:<7} {'twin':<7} {budget:>7} {twin:>14.2f} {hv:>8.5f} {ratios}{note}",
                    flush=True,
                )
            if not args.no_profile and ("array" in engines or engines == [None]):
                with timed_parts() as totals:
                    s, _ = run(method, config, inst, budget, "array" if engines != [None] else None, 1)
                profiles.append((config, method, s * full / budget, {k: v * full / budget for k, v in totals.items()}))
    if profiles:
        parts = list(PARTS)
        print("\nwhere the time goes (array engine; MOGLS its own loop), seconds at the full budget")
        print(
            f"{'config':<8} {'method':<7} {'total':>7} "
            + " ".join(f"{p:>24}" for p in parts)
            + f" {'rest':>7} {'limit*':>7}"
        )
        for config, method, total, totals in profiles:
            rest = total - sum(totals.values())
            limit = totals["local search"] + totals["variation kernels"]
            cells = " ".join(f"{totals[p]:>15.2f} ({100 * totals[p] / total:>4.1f} %)" for p in parts)
            print(f"{config:<8} {method:<7} {total:>7.2f} {cells} {rest:>7.2f} {limit:>7.2f}")
        print("* limit: local search + variation kernels alone, what no bookkeeping change can remove")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory: {peak:.0f} MiB")


if __name__ == "__main__":
    main()
