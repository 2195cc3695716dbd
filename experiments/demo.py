"""``momtsp demo``: solve a built-in N20A2 instance and show its front (table, HV, PNG).

The front comes from NSGA-II (the project's strongest solver so far; CAMO joins with its issue),
shown against a preference-weighted greedy policy played through the env over 101 preferences.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from momtsp_env import REFERENCE_POINTS, dataset, normalized_hv, non_dominated, replay_many, uniform_preferences
from momtsp_env.render import plot_front, plot_routes, save_figure
from solvers import get_solver
from solvers.greedy import greedy_routes


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--index", type=int, default=0, help="which instance of the standard N20A2 set (0..99)")
    parser.add_argument("--n-gen", type=int, default=1000, help="NSGA-II generations (the paper's budget is 4000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("momtsp_demo"), help="folder for the PNG")


def run(args: argparse.Namespace) -> int:
    if not 0 <= args.index < 100:
        raise ValueError(f"--index must be in 0..99, got {args.index}")
    instance = dataset("N20A2")[args.index]
    ref = REFERENCE_POINTS["N20A2"]
    print(f"instance {instance.name}: n={instance.n}, agents={instance.n_agents}; HV reference point {ref}")

    start = time.perf_counter()
    result = get_solver("nsga2", n_gen=args.n_gen).solve(instance, seed=args.seed)
    nsga_time = time.perf_counter() - start
    nsga_hv = normalized_hv(result.points, ref)

    start = time.perf_counter()
    greedy = [greedy_routes(instance, lam) for lam in uniform_preferences(101)]
    greedy_points = replay_many(instance, greedy)
    greedy_front = greedy_points[non_dominated(greedy_points)]
    greedy_time = time.perf_counter() - start
    greedy_hv = normalized_hv(greedy_front, ref)

    print(f"\nNSGA-II front ({args.n_gen} generations, seed {args.seed}):")
    print(f"{'#':>3} {'f1 total':>10} {'f2 makespan':>12}  routes")
    for rank, (routes, point) in enumerate(zip(result.routes, result.points)):
        text = " | ".join("-".join(map(str, [0, *r, 0])) for r in routes)
        print(f"{rank:>3} {point[0]:>10.4f} {point[1]:>12.4f}  {text}")
    print(f"\n{'method':<28} {'points':>6} {'HV':>8} {'time s':>8}")
    print(f"{'NSGA-II':<28} {len(result):>6} {nsga_hv:>8.4f} {nsga_time:>8.2f}")
    print(f"{'greedy, 101 preferences':<28} {len(greedy_front):>6} {greedy_hv:>8.4f} {greedy_time:>8.2f}")

    from matplotlib.figure import Figure

    fig = Figure(figsize=(15, 5), dpi=100)
    axes = fig.subplots(1, 3)
    for ax, i, label in ((axes[0], 0, "min total length"), (axes[1], len(result) - 1, "min makespan")):
        plot_routes(ax, instance, result.routes[i])
        ax.set_title(f"NSGA-II {label}: f = ({result.points[i, 0]:.3f}, {result.points[i, 1]:.3f})")
    plot_front(axes[2], result.points, label=f"NSGA-II, HV {nsga_hv:.4f}")
    plot_front(axes[2], greedy_front, label=f"greedy, HV {greedy_hv:.4f}")
    axes[2].set_title(f"{instance.name} fronts")
    path = save_figure(fig, args.out / "demo.png")
    print(f"wrote {path}")
    return 0
