"""``momtsp demo``: solve a built-in N20A2 instance with CAMO and show its front (table, HV, PNG).

The front comes from CAMO-IA with the best shipped checkpoint (``camo/checkpoints/camo.pt``), shown
against NSGA-II (the strongest evolutionary baseline) and a preference-weighted greedy policy played
through the env over 101 preferences. No downloads: the instance is generated from its seed.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from momtsp_env import REFERENCE_POINTS, dataset, non_dominated, normalized_hv, replay_many, uniform_preferences
from momtsp_env.plotting import plot_front, plot_routes, save_figure
from solvers import get_solver
from solvers.greedy import greedy_routes


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from camo.solver import DEFAULT_CHECKPOINT

    parser.add_argument("--index", type=int, default=0, help="which instance of the standard N20A2 set (0..99)")
    parser.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT), help="CAMO checkpoint")
    parser.add_argument("--n-gen", type=int, default=1000, help="NSGA-II generations (the paper's budget is 4000)")
    parser.add_argument("--seed", type=int, default=0, help="NSGA-II seed")
    parser.add_argument("--out", type=Path, default=Path("momtsp_demo"), help="folder for the PNG")


def _timed(solver, instance, seed):
    """``solver``'s front of ``instance`` and the seconds of the solve (its kernels compiled first)."""
    solver.prepare()
    start = time.perf_counter()
    result = solver.solve(instance, seed=seed)
    return result, time.perf_counter() - start


def run(args: argparse.Namespace) -> int:
    if not 0 <= args.index < 100:
        raise ValueError(f"--index must be in 0..99, got {args.index}")
    instance = dataset("N20A2")[args.index]
    ref = REFERENCE_POINTS["N20A2"]
    print(f"instance {instance.name}: n={instance.n}, agents={instance.n_agents}; HV reference point {ref}")

    camo, camo_time = _timed(get_solver("camo-ia", checkpoint=args.checkpoint), instance, 0)
    nsga, nsga_time = _timed(get_solver("nsga2", n_gen=args.n_gen), instance, args.seed)
    start = time.perf_counter()
    greedy = replay_many(instance, [greedy_routes(instance, lam) for lam in uniform_preferences(101)])
    greedy = greedy[non_dominated(greedy)]
    greedy_time = time.perf_counter() - start

    print(f"\nCAMO-IA front (101 preferences, K = n starts, 8 augmentations; {args.checkpoint}):")
    print(f"{'#':>3} {'f1 total':>10} {'f2 makespan':>12}  routes")
    for rank, (routes, point) in enumerate(zip(camo.routes, camo.points)):
        text = " | ".join("-".join(map(str, [0, *r, 0])) for r in routes)
        print(f"{rank:>3} {point[0]:>10.4f} {point[1]:>12.4f}  {text}")
    rows = [
        ("CAMO-IA", camo.points, camo_time),
        (f"NSGA-II, {args.n_gen} generations", nsga.points, nsga_time),
        ("greedy, 101 preferences", greedy, greedy_time),
    ]
    print(f"\n{'method':<28} {'points':>6} {'HV':>8} {'time s':>8}")
    for label, points, seconds in rows:
        print(f"{label:<28} {len(points):>6} {normalized_hv(points, ref):>8.4f} {seconds:>8.2f}")

    from matplotlib.figure import Figure

    fig = Figure(figsize=(15, 5), dpi=100)
    axes = fig.subplots(1, 3)
    for ax, i, label in ((axes[0], 0, "min total length"), (axes[1], len(camo) - 1, "min makespan")):
        plot_routes(ax, instance, camo.routes[i])
        ax.set_title(f"CAMO-IA {label}: f = ({camo.points[i, 0]:.3f}, {camo.points[i, 1]:.3f})")
    for label, points, _ in rows:
        plot_front(axes[2], points, label=f"{label.split(',')[0]}, HV {normalized_hv(points, ref):.4f}")
    axes[2].set_title(f"{instance.name} fronts")
    path = save_figure(fig, args.out / "demo.png")
    print(f"wrote {path}")
    return 0
