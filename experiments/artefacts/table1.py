"""Table I of the paper: every method on the training sizes N20A2, N50A3 and N100A4."""

from __future__ import annotations

from experiments.artefacts.methods import table_versus, TABLE1_COUNTS, TABLE_METHODS
from experiments.harness.spec import Artefact

ARTEFACT = Artefact(
    "table1",
    "Baseline comparison (the paper's Table I)",
    ("N20A2", "N50A3", "N100A4"),
    TABLE_METHODS,
    TABLE1_COUNTS,
    "Table I",
    versus=table_versus,
    deltas=True,
)
