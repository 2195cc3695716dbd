"""Export a front for a fleet: ``front.csv``, ``routes.json``, ``front.png``, ``front.html`` (the
interactive explorer, :mod:`experiments.explorer`) and, with a preference, ``pick.json`` (what a
dispatcher runs), all in the instance file's units, and last ``export.json``, the manifest (each file's
sha256). An export is written as one: a kill leaves a marker that ``momtsp replan`` refuses, and a new
export never leaves an earlier one's files beside its own; a folder holding files no export wrote is
refused unless ``--force``.

    from experiments.export import export_front
    site = momtsp_env.load_site(momtsp_env.examples.path("warehouse.csv"), n_agents=3)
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
from experiments.options import check_folder
from experiments.plan_files import (
    MANIFEST,
    UNFINISHED,
    exported_names,
    manifest_document,
    pick_document,
    routes_document,
)

__all__ = ["export_front", "check_export_folder"]


def export_front(
    front: ParetoSet,
    site: Site,
    directory: str | os.PathLike,
    preference=None,
    situation: Situation | None = None,
    ref: tuple[float, float] | None = None,
) -> list[Path]:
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
    routes = routes_document(front, site, situation)
    files = {
        "front.csv": front.to_csv(site.scale).encode(),
        "routes.json": json.dumps(routes, indent=1).encode(),
        "front.png": _figure_png(front, site, situation),
        "front.html": explorer_html(front, site, ref, preference, situation),
    }
    if preference is not None:
        files["pick.json"] = json.dumps(pick_document(routes, front.pick(preference), preference), indent=1).encode()
    return _write_export(out, files)


def check_export_folder(out: Path, force: bool = False) -> Path:
    """Refuse ``out`` before anything is solved: a file, a place that cannot be written, or (without
    ``force``) a folder holding files that no export of ours wrote there (a user's own ``front.csv``, say);
    with ``force`` those of our names are overwritten and the others left alone."""
    check_folder(out, "--export")
    if out.is_dir() and not force:
        ours = exported_names(out) | {MANIFEST, UNFINISHED}
        foreign = sorted(p.name for p in out.iterdir() if p.name not in ours and not _temporary(p.name))
        if foreign:
            shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
            raise ValueError(
                f"--export {out} holds files no momtsp export wrote there ({shown}); choose another "
                f"folder, or pass --force to overwrite the export's own file names in it"
            )
    return out


def _temporary(name: str) -> bool:
    """A temporary file of :func:`momtsp_env.atomic.atomic_write` (left by a kill)."""
    return name.startswith(".") and name.endswith(".tmp")


def _write_export(out: Path, files: dict[str, bytes]) -> list[Path]:
    """Write ``files`` into ``out`` as one export: the unfinished marker first, the previous export's files
    that this one does not write removed, each file atomically, the manifest, then the marker removed. A
    kill leaves the marker, which :func:`experiments.plan_files.read_plan` refuses."""
    out.mkdir(parents=True, exist_ok=True)
    marker = out / UNFINISHED
    previous = exported_names(out)
    listed = json.dumps({"files": sorted(previous | set(files))}).encode()  # ours, should this export be killed
    atomic_write(marker, lambda f: f.write(listed))
    (out / MANIFEST).unlink(missing_ok=True)
    for name in sorted(previous - set(files)):  # e.g. an earlier pick.json: not mixed into this export
        (out / name).unlink(missing_ok=True)
    written = [atomic_write(out / name, lambda f, data=data: f.write(data)) for name, data in files.items()]
    manifest = json.dumps(manifest_document(files), indent=1).encode()
    atomic_write(out / MANIFEST, lambda f: f.write(manifest))
    marker.unlink()
    return written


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
            plot_replan(
                ax,
                site.coords,
                situation,
                front.routes[index],
                situation.point * site.scale + site.origin,
                situation.added,
            )
        f1, f2 = site.to_user(front.points[index])
        ax.set_title(f"{label}: total {f1:.4g}, makespan {f2:.4g}", fontsize=9)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=fig.dpi, bbox_inches="tight")
    return buffer.getvalue()
