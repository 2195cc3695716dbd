"""Export a front for a fleet: ``front.csv``, ``routes.json``, ``front.png``, ``front.html`` (the
interactive explorer, :mod:`experiments.explorer`) and, with a preference, ``pick.json`` (what a
dispatcher runs), all in the instance file's units.

    from experiments.export import export_front
    site = momtsp_env.load_site("examples/warehouse.csv", n_agents=3)
    front = get_solver("camo-ls").solve(site.instance, seed=0)
    export_front(front, site, "plan/", preference=(0.5, 0.5))
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

from momtsp_env import Instance, Site, Situation, reference_point
from momtsp_env.atomic import atomic_write
from momtsp_env.plotting import plot_front, plot_replan, plot_routes
from solvers import ParetoSet

from experiments.explorer import explorer_html
from experiments.plan_files import pick_document, routes_document

__all__ = ["export_front"]


def export_front(front: ParetoSet, site: Site, directory: str | os.PathLike, preference=None,
                 situation: Situation | None = None, ref: tuple[float, float] | None = None) -> list[Path]:
    """Write the export files of ``front`` (solved on ``site.instance``, from ``situation`` for a
    re-plan: whole routes, executed stops first) into ``directory``: every file is made in memory
    first, so a failure writes none of them; each is then written atomically. ``ref``: the HV
    reference point the page shows, in the file's units (default: the paper's rule on this front)."""
    out = Path(directory)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--export {out} is a file; give a folder")
    if len(front) == 0:
        raise ValueError("cannot export an empty front: the solver returned no solution to show")
    ref = tuple(ref) if ref is not None else reference_point(site.to_user(front.points))
    routes = routes_document(front, site.instance, site.names, site.scale, situation)
    files = {"front.csv": front.to_csv(site.scale).encode(),
             "routes.json": json.dumps(routes, indent=1).encode(),
             "front.png": _figure_png(front, site, situation),
             "front.html": explorer_html(front, site, ref, preference, situation)}
    if preference is not None:
        files["pick.json"] = json.dumps(pick_document(routes, front.pick(preference), preference), indent=1).encode()
    return [atomic_write(out / name, lambda f, data=data: f.write(data)) for name, data in files.items()]


def _figure_png(front: ParetoSet, site: Site, situation: Situation | None) -> bytes:
    """The front and the routes of both extremes, in the file's units, as PNG bytes (a re-plan: the
    executed part dashed, the robots where they were, the new routes solid)."""
    from matplotlib.figure import Figure

    shown = Instance(site.coords, site.instance.n_agents, name=site.instance.name)  # the file's units
    fig = Figure(figsize=(15, 4.8), dpi=100)
    ax = fig.add_subplot(1, 3, 1)
    plot_front(ax, site.to_user(front.points), label=f"{len(front)} solutions")
    ax.set_title("front (file units)", fontsize=9)
    extremes = {"shortest total": front.pick((1.0, 0.0)), "shortest makespan": front.pick((0.0, 1.0))}
    for k, (label, index) in enumerate(extremes.items()):
        ax = fig.add_subplot(1, 3, k + 2)
        if situation is None:
            plot_routes(ax, shown, front.routes[index])
        else:
            plot_replan(ax, site.coords, situation, front.routes[index], situation.point * site.scale + site.origin,
                        situation.added)
        f1, f2 = site.to_user(front.points[index])
        ax.set_title(f"{label}: total {f1:.4g}, makespan {f2:.4g}", fontsize=9)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=fig.dpi, bbox_inches="tight")
    return buffer.getvalue()
