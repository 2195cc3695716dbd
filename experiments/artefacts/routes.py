"""The paper's robot figure: CAMO's solutions at lambda = [1, 0] and [0, 1] on a 50-target, 3-robot
scenario, drawn (PNG), animated (GIF) and in the front explorer (HTML)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from momtsp_env import REFERENCE_POINTS, Site, evaluate, pick, route_lengths, routes_from_giant_tour
from momtsp_env.atomic import atomic_save, atomic_write_text
from momtsp_env.events import position_at
from momtsp_env.plotting import plot_routes, save_figure
from solvers import ParetoSet

from experiments.explorer import explorer_html
from experiments.harness.plots import figure
from experiments.harness.spec import Artefact, Method
from experiments.provenance import portable_config

__all__ = ["ARTEFACT", "write_routes"]


def write_routes(plan, rows, out: Path) -> list[Path]:
    """The routes of the lambda = [1, 0] and [0, 1] solutions (PNG), an animated GIF of the team
    driving them at unit speed with the clock and each robot's finish, and the routes as JSON."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    row = rows[0]
    if row.status or not row.n:
        raise ValueError(f"routes: no CAMO front for the scenario ({row.status or 'not solved'})")
    cell = plan.cells[0]
    inst = cell.instances[0]
    entry = row.entries[0]
    routes = [routes_from_giant_tour(t, inst.n_agents) for t in entry.info["routes"]]
    picks = {lam: pick(entry.points, lam) for lam in ((1.0, 0.0), (0.0, 1.0))}
    fig = figure(10, 4.8)
    for k, (lam, i) in enumerate(picks.items()):
        ax = fig.add_subplot(1, 2, k + 1)
        plot_routes(ax, inst, routes[i])
        f1, f2 = evaluate(inst, routes[i])
        ax.set_title(f"lambda = [{lam[0]:g}, {lam[1]:g}]: total {f1:.3f}, makespan {f2:.3f}", fontsize=9)
    png = save_figure(fig, out / "routes.png")
    # the animation: both solutions side by side, one frame per 1/40 of the longer makespan
    lengths = {lam: route_lengths(inst.dist, routes[i]).tolist() for lam, i in picks.items()}
    horizon = max(max(v) for v in lengths.values())
    frames = 60
    fig = figure(10, 4.8)
    axes, markers, clocks = [], [], []
    for k, (lam, i) in enumerate(picks.items()):
        ax = fig.add_subplot(1, 2, k + 1)
        plot_routes(ax, inst, routes[i])
        axes.append(ax)
        markers.append(ax.scatter(*np.zeros((2, inst.n_agents)), s=70, c="red", zorder=6, edgecolors="black"))
        clocks.append(ax.text(0.02, 0.02, "", transform=ax.transAxes, fontsize=8, va="bottom"))

    def frame(step: int):
        t = horizon * step / (frames - 1)
        for k, (lam, i) in enumerate(picks.items()):
            pos = np.array([position_at(inst, r, t)[2] for r in routes[i]])
            markers[k].set_offsets(pos)
            done = sum(1 for length in lengths[lam] if length <= t)
            clocks[k].set_text(f"t = {t:.3f} / makespan {max(lengths[lam]):.3f}; robots home: {done}/{inst.n_agents}")
            axes[k].set_title(f"lambda = [{lam[0]:g}, {lam[1]:g}]", fontsize=9)
        return markers + clocks

    anim = FuncAnimation(fig, frame, frames=frames, blit=False)
    gif = atomic_save(out / "routes.gif", lambda tmp: anim.save(str(tmp), writer=PillowWriter(fps=12)))
    data = {
        "instance": {"name": inst.name, "coords": inst.coords.tolist(), "n_agents": inst.n_agents},
        "config": {**cell.meta, "config": portable_config(cell.meta["config"])},
        "front": entry.points.tolist(),
        "picked": {
            f"{lam[0]:g},{lam[1]:g}": {"routes": routes[i], "objectives": entry.points[i].tolist()}
            for lam, i in picks.items()
        },
    }
    front = ParetoSet(routes=routes, points=entry.points)
    page = atomic_write_text(
        out / "routes.html", explorer_html(front, Site.of_instance(inst), REFERENCE_POINTS["N50A3"], (0.5, 0.5))
    )
    return [png, gif, atomic_write_text(out / "routes.json", json.dumps(data, indent=1, default=str)), page]


ARTEFACT = Artefact(
    "routes",
    "The paper's robot scenario: 50 targets, 3 agents, lambda = [1, 0] and [0, 1]",
    ("robot",),
    (Method("CAMO", "camo"),),
    {},
    "Fig. robot",
    keep_routes=True,
    write=write_routes,
)
