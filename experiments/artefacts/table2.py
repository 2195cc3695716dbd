"""Table II of the paper: every method on sizes larger than the training ones."""

from __future__ import annotations

from experiments.artefacts.methods import table_versus, TABLE2_COUNTS, TABLE_METHODS
from experiments.harness.spec import Artefact

ARTEFACT = Artefact(
    "table2",
    "Generalization to larger instances (the paper's Table II)",
    ("N100A6", "N150A4", "N150A6", "N200A4", "N200A6"),
    TABLE_METHODS,
    TABLE2_COUNTS,
    "Table II",
    versus=table_versus,
    deltas=True,
)
