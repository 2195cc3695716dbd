"""``momtsp demo``: solve a built-in N20A2 instance and show its front (table, HV, PNG).

Until the neural and evolutionary solvers land, the front comes from the preference-weighted greedy
policy of :mod:`solvers.greedy` played through the env over a sweep of preferences.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from momtsp_env import REFERENCE_POINTS, dataset, normalized_hv, non_dominated, replay, uniform_preferences
from momtsp_env.render import plot_front, plot_routes, save_figure
from solvers.greedy import greedy_routes


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--index", type=int, default=0, help="which instance of the standard N20A2 set (0..99)")
    parser.add_argument("--preferences", type=int, default=101, help="number of preferences in the sweep")
    parser.add_argument("--out", type=Path, default=Path("momtsp_demo"), help="folder for the PNG")


def run(args: argparse.Namespace) -> int:
    if not 0 <= args.index < 100:
        raise SystemExit(f"--index must be in 0..99, got {args.index}")
    instance = dataset("N20A2")[args.index]
    ref = REFERENCE_POINTS["N20A2"]
    start = time.perf_counter()
    prefs = uniform_preferences(args.preferences)
    solutions = [greedy_routes(instance, lam) for lam in prefs]
    points = np.array([replay(instance, routes) for routes in solutions])
    elapsed = time.perf_counter() - start
    front = non_dominated(points)
    hv = normalized_hv(points[front], ref)

    print(f"instance {instance.name}: n={instance.n}, agents={instance.n_agents}")
    print(f"method   greedy over {len(prefs)} preferences (the CAMO and NSGA-II solvers are not in yet)")
    print(f"{'#':>3} {'w_total':>8} {'f1 total':>10} {'f2 makespan':>12}  routes")
    for rank, i in enumerate(front):
        routes = " | ".join("-".join(map(str, [0, *r, 0])) for r in solutions[i])
        print(f"{rank:>3} {prefs[i, 0]:>8.2f} {points[i, 0]:>10.4f} {points[i, 1]:>12.4f}  {routes}")
    print(f"normalized HV (ref {ref}): {hv:.4f}   points: {len(front)}   time: {elapsed:.2f} s")

    from matplotlib.figure import Figure

    fig = Figure(figsize=(15, 5), dpi=100)
    axes = fig.subplots(1, 3)
    for ax, i, label in ((axes[0], front[0], "min total length"), (axes[1], front[-1], "min makespan")):
        plot_routes(ax, instance, solutions[i])
        ax.set_title(f"{label}: f = ({points[i, 0]:.3f}, {points[i, 1]:.3f})")
    plot_front(axes[2], points[front], label=f"greedy, HV {hv:.4f}")
    axes[2].set_title(f"{instance.name} front")
    path = save_figure(fig, args.out / "demo.png")
    print(f"wrote {path}")
    return 0
