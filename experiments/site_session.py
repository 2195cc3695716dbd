"""What ``momtsp solve --instance`` and ``momtsp replan`` do alike with a user's site: check the
``--export`` / ``--preference`` pair, print a front in the file's units, and export it (with the
solution the preference picks)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from momtsp_env import Site, Situation
from solvers import ParetoSet

from experiments.options import parse_preference

__all__ = ["export_options", "print_front", "export_and_report"]


def export_options(export: Path | None, preference: str | None, force: bool = False) -> np.ndarray | None:
    """The parsed ``--preference`` (None without one), after checking that it comes with ``--export`` and
    that ``--export`` can be an export folder (:func:`experiments.export.check_export_folder`, ``force``
    its ``--force``): before anything is solved."""
    from experiments.export import check_export_folder

    if preference is not None and export is None:
        raise ValueError("--preference is used with --export")
    parsed = parse_preference(preference)
    if export is not None:
        check_export_folder(export, force)
    return parsed


def print_front(points: np.ndarray) -> None:
    """One line per solution: its index, f1 and f2 (``points: (m, 2)``, the file's units)."""
    print(f"{'solution':>8} {'f1 total':>12} {'f2 makespan':>12}")
    for i, (f1, f2) in enumerate(points):
        print(f"{i:>8} {f1:>12.4f} {f2:>12.4f}")


def export_and_report(
    front: ParetoSet,
    site: Site,
    export: Path | None,
    preference: np.ndarray | None,
    situation: Situation | None = None,
    ref: tuple[float, float] | None = None,
) -> None:
    """With ``export``: write the export files (:func:`experiments.export.export_front`) and say which
    solution ``preference`` picks."""
    if export is None:
        return
    from experiments.export import export_front

    written = export_front(front, site, export, preference, situation, ref=ref)
    print("exported " + ", ".join(str(p) for p in written))
    if preference is not None:
        print(f"preference {preference.round(4).tolist()} picks solution {front.pick(preference)}")
