"""Profile the hot paths at large n: how each grows with n, and where its time goes at n = 1,000.

    python -m experiments.scripts.profile_large [--sizes 250 500 1000] [--out results/scaling/profile.md]

One core (BLAS/OpenMP/torch threads pinned to 1); instances ``generate_dataset(n, n / 50, 1, 2033)``
(n = 1,000 is the first instance of N1000A20). Components, each timed after a warm-up on the same size:

- ``local search``: :func:`solvers.local_search.improve` on 20 random solutions, 30 improving moves each
  (the MOEAs' setting), per call;
- ``local search to optimum``: the same from one greedy solution until no move improves (CAMO-LS's
  and the reference's use), per call;
- ``NSGA-II generation``: one generation of the default NSGA-II (population 100: crossover, mutation,
  local search on 10 %, non-dominated sorting and crowding): 51 generations less 1, over 50;
- ``non-dominated sort``: :func:`momtsp_env.non_dominated` of 10,000 points;
- ``replay``: :func:`momtsp_env.replay_many` per solution (every reported point is replayed);
- ``CAMO decode``: :func:`camo.inference.decode_instances` of 8 preferences, K = 1, per rollout;
- ``export``: :func:`experiments.export.export_front` of a 20-solution front (CSV, JSON, PNG, HTML).

Writes a markdown table (seconds per size, the fitted exponent of time in n, the exponent the algorithm
needs) and, at the largest size, each component's five most expensive functions (cProfile, own time).
Run it from another checkout with ``PYTHONPATH=<that checkout>`` to profile that code (before/after).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import cProfile
import io
import pstats
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from momtsp_env import Instance, Site, generate_dataset, non_dominated, replay_many, uniform_preferences
from solvers.base import pareto_set

#: what each component's time may grow as with n (agents = n / 50), and why
EXPECTED = {
    "local search": (
        "1",
        "O(n) to load each solution into route arrays, then 30 moves of O(k) candidates + O(n / A) to apply",
    ),
    "local search to optimum": ("~2", "O(n) improving moves from a greedy start, each O(k) + O(n / A)"),
    "NSGA-II generation": ("~1", "O(pop n) crossover and mutation, local search as above, sorting independent of n"),
    "non-dominated sort": ("0", "10,000 points, independent of n"),
    "replay": ("1", "n + A env steps per solution, O(A) bookkeeping each (A = n / 50)"),
    "CAMO decode": ("2", "n + A decoding steps per rollout, each attending over the n nodes"),
    "export": ("~1", "O(n) stops written and drawn per solution"),
}


def _site(inst: Instance) -> Site:
    """``Site.of_instance(inst)``, built by hand where an older checkout (the profile's "before") lacks it."""
    if hasattr(Site, "of_instance"):
        return Site.of_instance(inst)
    names = ("depot", *(str(i) for i in range(1, inst.n + 1)))
    return Site(inst, names, inst.coords, 1.0, inst.name or "instance", np.zeros(2))


def _random_solutions(inst: Instance, count: int, seed: int) -> list[list[list[int]]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        perm = rng.permutation(np.arange(1, inst.n + 1))
        cuts = np.sort(rng.choice(np.arange(1, inst.n), inst.n_agents - 1, replace=False))
        out.append([r.tolist() for r in np.split(perm, cuts)])
    return out


def components(inst: Instance) -> dict[str, Callable[[], object] | tuple[Callable[[], object], Callable[[], object]]]:
    """The timed calls on ``inst``: a closure, or (closure, baseline) whose difference is timed."""
    from solvers import get_solver
    from solvers.encoding import encode
    from solvers.greedy import greedy_routes
    from solvers.local_search import improve

    sols = _random_solutions(inst, 20, 0)
    X = np.stack([encode(s, inst.n) for s in sols])
    weights = np.tile([0.5, 0.5], (len(X), 1))
    seeds = np.arange(len(X))
    scale = np.array([inst.dist[0].sum() * 2, inst.dist[0].max() * 2])
    greedy = encode(greedy_routes(inst, (0.5, 0.5)), inst.n)[None]
    nsga = get_solver("nsga2", n_gen=51, budget="paper", progress=False)
    nsga_start = get_solver("nsga2", n_gen=1, budget="paper", progress=False)
    points = np.random.default_rng(1).random((10_000, 2))
    out = {
        "local search": lambda: improve(
            X, inst.dist, weights, seeds=seeds, scalarization="weighted_sum", scale=scale, max_steps=30
        ),
        "local search to optimum": lambda: improve(
            greedy, inst.dist, weights[:1], seeds=seeds[:1], scalarization="weighted_sum", scale=scale, max_steps=10**6
        ),
        "NSGA-II generation": (lambda: nsga.solve(inst, seed=0), lambda: nsga_start.solve(inst, seed=0)),
        "non-dominated sort": lambda: non_dominated(points),
        "replay": lambda: replay_many(inst, sols[:5]),
    }
    try:
        from camo.checkpoint import load_model
        from camo.inference import decode_instances
        from camo.solver import DEFAULT_CHECKPOINT

        model = load_model(str(DEFAULT_CHECKPOINT), policy="camo")
        out["CAMO decode"] = lambda: decode_instances(model, [inst], uniform_preferences(8), starts=1)
    except ImportError:  # torch missing: no CAMO row
        pass

    def export() -> None:
        from experiments.export import export_front

        with tempfile.TemporaryDirectory() as folder:
            export_front(front, site, folder)

    front = pareto_set(inst, sols)  # replayed once, outside the timed export
    site = _site(inst)
    out["export"] = export
    return out


#: how many units one timing divides by (per call, per solution, per rollout, per generation)
UNITS = {"replay": 5, "CAMO decode": 8, "NSGA-II generation": 50}


def timed(fn: Callable[[], object], repeats: int) -> float:
    """Best of ``repeats`` wall seconds of ``fn()`` (after one warm-up call)."""
    fn()
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def top_functions(fn: Callable[[], object], count: int = 5) -> str:
    profile = cProfile.Profile()
    profile.enable()
    fn()
    profile.disable()
    text = io.StringIO()
    pstats.Stats(profile, stream=text).sort_stats("tottime").print_stats(count)
    lines = [ln for ln in text.getvalue().splitlines() if ln.strip() and ln.strip()[0].isdigit()]
    return "\n".join(lines[1:])  # the first is the call count summary


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=None, help="markdown file to write (default: print only)")
    args = parser.parse_args(argv)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    seconds: dict[str, list[float]] = {}
    profiles: dict[str, str] = {}
    for n in args.sizes:
        inst = generate_dataset(n, max(2, n // 50), 1, 2033)[0]
        for name, fn in components(inst).items():
            reps = 1 if name in ("CAMO decode", "local search to optimum") else args.repeats
            fn, base = fn if isinstance(fn, tuple) else (fn, None)
            spent = timed(fn, reps) - (timed(base, reps) if base else 0.0)
            seconds.setdefault(name, []).append(spent / UNITS.get(name, 1))
            print(f"n={n:5d} {name:24s} {seconds[name][-1]:9.4f} s", flush=True)
            if n == args.sizes[-1]:
                profiles[name] = top_functions(fn)
    logn = np.log(args.sizes)
    lines = [
        "| component | " + " | ".join(f"n={n}" for n in args.sizes) + " | exponent | expected | why |",
        "|---|" + "---|" * len(args.sizes) + "---|---|---|",
    ]
    for name, values in seconds.items():
        slope = np.polyfit(logn, np.log(np.maximum(values, 1e-9)), 1)[0]
        expected, why = EXPECTED[name]
        lines.append(f"| {name} | " + " | ".join(f"{v:.4g}" for v in values) + f" | {slope:.2f} | {expected} | {why} |")
    text = (
        "\n".join(lines)
        + "\n\nSeconds per unit (call; replay: per solution; CAMO decode: per rollout), best of repeats.\n"
    )
    text += f"\n## Where the time goes at n = {args.sizes[-1]} (cProfile, own time; ncalls tottime percall cumtime percall function)\n"
    for name, prof in profiles.items():
        text += f"\n### {name}\n\n```\n{prof}\n```\n"
    print(text)
    if args.out:
        from momtsp_env.atomic import atomic_write

        atomic_write(args.out, lambda f: f.write(text.encode()))


if __name__ == "__main__":
    main()
