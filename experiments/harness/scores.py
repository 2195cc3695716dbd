"""The scores of ``momtsp reproduce``: the rows of an artefact from its cache (per-instance HV with
the paper's reference points), the two Gaps, and the paper's own numbers.
The tables (:mod:`experiments.harness.report`) and the figures (the artefacts' own writers, :mod:`experiments.artefacts`) both read them.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from momtsp_env import gap, normalized_hv, reference_point, standard_reference_point

from experiments.store import Entry

__all__ = ["Row", "Printed", "paper_numbers", "collect", "tsplib_reference_point", "common_gap"]


#: the paper's own numbers, transcribed once with their table of origin
PAPER_FILE = Path(__file__).with_name("paper_numbers.csv")


class Printed(float):
    """A number of the paper that remembers how the paper prints it (``str`` gives that text: 0.7340,
    not 0.734)."""

    def __new__(cls, text: str) -> Printed:
        value = super().__new__(cls, text)
        value.text = text.strip()
        return value

    def __str__(self) -> str:
        return self.text


def paper_numbers() -> dict[tuple[str, str, str, str], Printed]:
    """``{(artefact, method, set, metric): value}`` from ``paper_numbers.csv``, each value a float that
    prints as the paper does (:class:`Printed`)."""
    text = "".join(line for line in PAPER_FILE.read_text().splitlines(keepends=True) if not line.startswith("#"))
    out = {}
    for row in csv.DictReader(io.StringIO(text)):
        if row["metric"] == "ref_point":
            continue
        out[(row["artefact"], row["method"], row["set"], row["metric"])] = Printed(row["value"])
    return out


@dataclass
class Row:
    """One (method, set) of an artefact, aggregated."""

    label: str
    set_name: str
    status: str | None
    entries: list[Entry] = field(default_factory=list)
    hv: np.ndarray = field(default_factory=lambda: np.zeros(0))
    names: list[str] = field(default_factory=list)
    planned: int = 0

    @property
    def n(self) -> int:
        return len(self.entries)

    @property
    def seconds(self) -> np.ndarray:
        return np.array([e.seconds for e in self.entries])


def tsplib_reference_point(rows: list[Row]) -> tuple[float, float]:
    """The paper's rule where no reference point is given: 1.1 x the largest objective value over
    all methods' fronts, rounded up."""
    pts = (
        np.concatenate([e.points for r in rows for e in r.entries]) if any(r.entries for r in rows) else np.ones((1, 2))
    )
    return reference_point(pts)


def collect(plan) -> list[Row]:
    """Rows of ``plan`` from its cache, instances in plan order (only those measured)."""
    rows = []
    for cell in plan.cells:
        row = Row(cell.method.label, cell.set_name, cell.status, planned=len(cell.keys))
        if cell.status is None:
            done = plan.cached(cell)
            row.entries = [done[k] for k in cell.keys if k in done]
            row.names = [e.instance for e in row.entries]
            ref = standard_reference_point(cell.set_name)  # a scenario set's: its base set's
            if ref is not None:
                row.hv = np.array([normalized_hv(e.points, ref) for e in row.entries])
        rows.append(row)
    return rows


def common_gap(row: Row, base: Row | None) -> float | None:
    """The paper's Gap of ``row`` to ``base`` over the instances both measured."""
    if base is None or not row.n or not base.n:
        return None
    own = dict(zip(row.names, row.hv))
    theirs = dict(zip(base.names, base.hv))
    common = [k for k in own if k in theirs]
    if not common:
        return None
    return gap(float(np.mean([own[k] for k in common])), float(np.mean([theirs[k] for k in common])))
