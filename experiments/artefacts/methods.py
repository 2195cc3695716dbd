"""The table rows several artefacts share: the four MOEAs (with and without local search), the neural
solvers, the hybrids, and the exact and reference solvers, with Table I's and Table II's instance counts."""

from __future__ import annotations

from experiments.harness.spec import Method

__all__ = [
    "PAPER_BUDGET",
    "MOEAS",
    "DEFAULT_MOEAS",
    "NO_LS",
    "NEURAL",
    "HYBRIDS",
    "EXACT",
    "REFERENCE",
    "TABLE_METHODS",
    "TABLE1_COUNTS",
    "TABLE2_COUNTS",
    "SUCCESSORS",
    "table_versus",
    "versus_nsga2_at_its_limit",
]

#: the paper's fixed generation counts (:data:`solvers.stop.BUDGETS`): the rows of the paper's tables and
#: of the artefacts on its sizes, so that no committed row changes with the default ("scaled") budget
PAPER_BUDGET = {"budget": "paper"}
MOEAS = (
    Method("MOEA/D", "moead", PAPER_BUDGET, paper="moead"),
    Method("MOGLS", "mogls", PAPER_BUDGET, paper="mogls"),
    Method("NSGA-II", "nsga2", PAPER_BUDGET, paper="nsga2"),
    Method("NSGA-III", "nsga3", PAPER_BUDGET, paper="nsga3"),
)
#: the four MOEAs at their default budgets (generations per target held beyond 100 targets)
DEFAULT_MOEAS = tuple(Method(m.label, m.solver) for m in MOEAS)
NO_LS = tuple(
    Method(f"{m.label} (no LS)", m.solver, {**m.overrides, "ls_prob": 0.0}, note="the paper's regime: no local search")
    for m in MOEAS
    if m.solver != "mogls"
)
NEURAL = (
    Method(
        "MO-PARCO",
        "mo-parco",
        paper="mo-parco",
        note="self-improvement + REINFORCE from the REINFORCE model (camo/checkpoints/mo-parco.md)",
    ),
    Method(
        "MO-PARCO (REINFORCE)",
        "mo-parco",
        needs=("mo-parco-reinforce",),
        note="the REINFORCE model shipped before self-improvement",
    ),
    Method("CAMO", "camo", paper="camo"),
    Method("CAMO-IA", "camo-ia", paper="camo-ia"),
    Method(
        "CAMO-IA (best view)",
        "camo-ia",
        {"keep": "best_view"},
        note="the paper's reading of IA: the one augmentation whose front has the best HV",
    ),
    Method(
        "CAMO (REINFORCE)",
        "camo",
        needs=("camo-reinforce",),
        note="the REINFORCE model shipped before self-improvement (camo/checkpoints/variants/camo-reinforce.md)",
    ),
    Method(
        "CAMO-IA (REINFORCE)",
        "camo-ia",
        needs=("camo-reinforce",),
        note="CAMO-IA with the REINFORCE model shipped before self-improvement",
    ),
)
HYBRIDS = (
    Method("CAMO-LS", "camo-ls", note="beyond the paper: CAMO + the MOEAs' local search"),
    Method("CAMO-IA-LS", "camo-ia-ls", note="beyond the paper: CAMO-IA + local search"),
)
EXACT = Method("exact", "exact", sets=("N20A2",), note="Held-Karp + partitions")
REFERENCE = Method("reference (PyVRP)", "reference", note="epsilon-constraint sweep with PyVRP")

#: the rows of Tables I and II
TABLE_METHODS = MOEAS + NEURAL + (EXACT, REFERENCE) + HYBRIDS + NO_LS

#: instances per (method, set): each method's row of an artefact within about an hour of one core of this
#: machine, 100 per set where that allows (the tables print the count measured; per-instance seconds:
#: results/moea/bench.txt, results/camo/bench.txt, results/reference/table.md, the cache's own timings)
_MOEA_LABELS = [m.label for m in MOEAS + NO_LS]
TABLE1_COUNTS = {label: {"N20A2": 100, "N50A3": 20, "N100A4": 20} for label in _MOEA_LABELS}
TABLE1_COUNTS.update(
    {
        "reference (PyVRP)": 10,
        "CAMO-IA": {"N20A2": 100, "N50A3": 20, "N100A4": 20},
        "CAMO-IA (REINFORCE)": {"N20A2": 100, "N50A3": 20, "N100A4": 20},
        "CAMO-IA (best view)": {"N20A2": 100, "N50A3": 20, "N100A4": 0},
        "CAMO-IA-LS": {"N20A2": 100, "N50A3": 20, "N100A4": 20},
        "MO-PARCO": {"N20A2": 100, "N50A3": 20, "N100A4": 20},
        "MO-PARCO (REINFORCE)": {"N20A2": 100, "N50A3": 20, "N100A4": 20},
    }
)
TABLE2_COUNTS = {m.label: 10 for m in TABLE_METHODS}
TABLE2_COUNTS.update(
    {
        "CAMO": 20,
        "CAMO (REINFORCE)": 20,
        "MO-PARCO": 5,
        "MO-PARCO (REINFORCE)": 5,
        "CAMO-LS": 20,
        "reference (PyVRP)": 3,
        "CAMO-IA": 3,
        "CAMO-IA (REINFORCE)": 3,
        "CAMO-IA-LS": 3,
        "CAMO-IA (best view)": 0,
    }
)


#: a model's earlier version (row label) -> the shipped model's row it is also tested against
SUCCESSORS = {"CAMO (REINFORCE)": "CAMO", "CAMO-IA (REINFORCE)": "CAMO-IA"}


def table_versus(label: str) -> tuple[str, ...]:
    """What every row of Tables I and II is tested against: CAMO-IA, as the paper compares, and NSGA-II; an
    earlier model's row (:data:`SUCCESSORS`) also against the shipped model's, pair by pair."""
    bases = ("CAMO-IA", "NSGA-II")
    return bases + ((SUCCESSORS[label],) if SUCCESSORS.get(label, bases[0]) not in bases else ())


def versus_nsga2_at_its_limit(label: str) -> tuple[str, ...]:
    """What a row of the anytime and scaling artefacts is tested against: NSGA-II under the same wall-clock limit
    (``X @ 1 s`` against ``NSGA-II @ 1 s``), a default budget against NSGA-II's."""
    return (f"NSGA-II @ {label.split(' @ ')[1]}",) if " @ " in label else ("NSGA-II",)
