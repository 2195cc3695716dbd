"""What each artefact of ``momtsp reproduce`` measures: methods, instance sets and instance counts.

A :class:`Method` is one row of a table: a registered solver, config overrides, and the files it
needs (checkpoints). An :class:`Artefact` lists its methods and sets and the default number of
instances per (method, set): 100 where the method's cost fits this 2-core machine, fewer where it
does not (the table prints the count it measured). ``--limit`` caps every count.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from momtsp_env import TABLE_III

from experiments.harness.scenarios import SCENARIO_SETS

__all__ = ["Method", "Artefact", "ARTEFACTS", "CHECKPOINTS", "TIME_LIMITS", "REPLAN_LIMITS", "REPLAN_METHODS", "LEARNING_RUNS",
           "SCALING_SETS", "SCALING_LIMITS", "SCALING_METHODS", "SCALING_COUNTS", "SCALING_NOT_PLANNED", "NEURAL_FAMILIES",
           "LEARNING_ABLATIONS", "LEARNING_STARTS", "LearningRun", "Phase", "phase_snapshots", "learning_artefact"]

_ROOT = Path(__file__).resolve().parents[2]
_CKPT = _ROOT / "camo" / "checkpoints"

#: the checkpoints the artefacts use beyond the shipped model, and how each is made
CHECKPOINTS = {
    "camo-sampled": (_CKPT / "variants" / "camo-sampled.pt",
                     "the full CAMO trained from scratch on the variants' schedule: see camo/checkpoints/variants/README.md"),
    "camo-wo-ga": (_CKPT / "variants" / "camo-wo-ga.pt",
                   "momtsp train ... --no-gated-aggregation (the variants' schedule: camo/checkpoints/variants/README.md)"),
    "camo-wo-ca": (_CKPT / "variants" / "camo-wo-ca.pt",
                   "momtsp train ... --no-conditional-attention (the variants' schedule: camo/checkpoints/variants/README.md)"),
    "camo-n100a4": (_CKPT / "variants" / "camo-n100a4.pt",
                    "momtsp train ... --n-min 100 --n-max 100 --agents-min 4 --agents-max 4 (camo/checkpoints/variants/README.md)"),
    "mo-parco-reinforce": (_CKPT / "variants" / "mo-parco-reinforce.pt",
                           "MO-PARCO trained by REINFORCE (runs/mo-parco; its card mo-parco-reinforce.md beside it)"),
}


@dataclass(frozen=True)
class Method:
    """A table row: ``solver`` (registry name) with ``overrides``; ``paper`` names its row in
    ``paper_numbers.csv``; ``needs`` are checkpoint keys of :data:`CHECKPOINTS`; ``sets`` limits the
    instance sets it runs on (None = all of the artefact's)."""

    label: str
    solver: str
    overrides: dict = field(default_factory=dict)
    paper: str | None = None
    needs: tuple[str, ...] = ()
    sets: tuple[str, ...] | None = None
    note: str = ""

    def __hash__(self) -> int:
        return hash(self.label)

    def overrides_with_files(self) -> dict:
        """``overrides`` plus the checkpoint path of what it needs."""
        out = dict(self.overrides)
        for key in self.needs:
            out["checkpoint"] = str(CHECKPOINTS[key][0])
        return out


@dataclass(frozen=True)
class Artefact:
    """One table or figure of the paper (or beyond it)."""

    name: str
    title: str
    sets: tuple[str, ...]
    methods: tuple[Method, ...]
    counts: dict = field(default_factory=dict)
    """instances per method label (an int for every set, or {set: int}); default 100"""
    origin: str = ""

    def count(self, method: Method, set_name: str) -> int:
        value = self.counts.get(method.label, 100)
        if isinstance(value, dict):
            value = value.get(set_name, 100)
        return value


# -- the methods -----------------------------------------------------------------------------
MOEAS = (
    Method("MOEA/D", "moead", paper="moead"),
    Method("MOGLS", "mogls", paper="mogls"),
    Method("NSGA-II", "nsga2", paper="nsga2"),
    Method("NSGA-III", "nsga3", paper="nsga3"),
)
NO_LS = tuple(
    Method(f"{m.label} (no LS)", m.solver, {"ls_prob": 0.0}, note="the paper's regime: no local search")
    for m in MOEAS if m.solver != "mogls"
)
NEURAL = (
    Method("MO-PARCO", "mo-parco", paper="mo-parco",
           note="self-improvement + REINFORCE from the REINFORCE model (camo/checkpoints/mo-parco.md)"),
    Method("MO-PARCO (REINFORCE)", "mo-parco", needs=("mo-parco-reinforce",),
           note="the REINFORCE model shipped before self-improvement"),
    Method("CAMO", "camo", paper="camo"),
    Method("CAMO-IA", "camo-ia", paper="camo-ia"),
    Method("CAMO-IA (best view)", "camo-ia", {"keep": "best_view"},
           note="the paper's reading of IA: the one augmentation whose front has the best HV"),
)
HYBRIDS = (
    Method("CAMO-LS", "camo-ls", note="beyond the paper: CAMO + the MOEAs' local search"),
    Method("CAMO-IA-LS", "camo-ia-ls", note="beyond the paper: CAMO-IA + local search"),
)
EXACT = Method("exact", "exact", sets=("N20A2",), note="Held-Karp + partitions")
REFERENCE = Method("reference (PyVRP)", "reference", note="epsilon-constraint sweep with PyVRP")

TABLE_METHODS = MOEAS + NEURAL + (EXACT, REFERENCE) + HYBRIDS + NO_LS

#: instances per (method, set): each method's row of an artefact within about an hour of one core of this
#: machine, 100 per set where that allows (the tables print the count measured; per-instance seconds:
#: results/moea/bench.txt, results/camo/bench.txt, results/reference/table.md, the cache's own timings)
_MOEA_LABELS = [m.label for m in MOEAS + NO_LS]
TABLE1_COUNTS = {label: {"N20A2": 100, "N50A3": 20, "N100A4": 20} for label in _MOEA_LABELS}
TABLE1_COUNTS.update({
    "reference (PyVRP)": 10,
    "CAMO-IA": {"N20A2": 100, "N50A3": 20, "N100A4": 20},
    "CAMO-IA (best view)": {"N20A2": 100, "N50A3": 20, "N100A4": 0},
    "CAMO-IA-LS": {"N20A2": 100, "N50A3": 20, "N100A4": 20},
    "MO-PARCO": {"N20A2": 100, "N50A3": 20, "N100A4": 20},
    "MO-PARCO (REINFORCE)": {"N20A2": 100, "N50A3": 20, "N100A4": 20},
})
TABLE2_COUNTS = {m.label: 10 for m in TABLE_METHODS}
TABLE2_COUNTS.update({"CAMO": 20, "MO-PARCO": 5, "MO-PARCO (REINFORCE)": 5, "CAMO-LS": 20, "reference (PyVRP)": 3, "CAMO-IA": 3, "CAMO-IA-LS": 3,
                      "CAMO-IA (best view)": 0})

ABLATION_METHODS = (
    Method("CAMO", "camo", needs=("camo-sampled",)),
    Method("CAMO w/o GA", "camo", needs=("camo-wo-ga",)),
    Method("CAMO w/o CA", "camo", needs=("camo-wo-ca",)),
)
TABLE4_METHODS = (
    Method("CAMO (N100A4)", "camo", needs=("camo-n100a4",), paper="camo-n100a4"),
    Method("CAMO", "camo", needs=("camo-sampled",), paper="camo-sampled"),
)
#: CAMO takes about 3 / 13 / 60 s per instance at N50A3 / N100A4 / N200A4 on one core: 100 / 20 / 20
#: instances are about half an hour per model
TABLE4_COUNTS = {m.label: {"N50A3": 100, "N100A4": 20, "N200A4": 20} for m in TABLE4_METHODS}

#: the anytime artefact's wall-clock limits per instance (seconds)
TIME_LIMITS = (0.5, 1.0, 2.0, 4.0, 8.0)
ANYTIME_METHODS = (
    tuple(Method(f"NSGA-II @ {t:g} s", "nsga2", {"time_limit": t}) for t in TIME_LIMITS)
    + (Method("NSGA-II", "nsga2"),)
    + tuple(Method(f"MOGLS @ {t:g} s", "mogls", {"time_limit": t}) for t in TIME_LIMITS)
    + (Method("MOGLS", "mogls"),)
    + (Method("CAMO K=1", "camo", {"starts": 1}), Method("CAMO K=8", "camo", {"starts": 8}), Method("CAMO", "camo"),
       Method("CAMO-IA", "camo-ia"))
    + tuple(Method(f"NSGA-II from CAMO-LS @ {t:g} s", "nsga2", {"time_limit": t, "init": "camo-ls"}) for t in TIME_LIMITS)
    + (Method("MOEA/D", "moead"), Method("NSGA-III", "nsga3"), Method("MO-PARCO", "mo-parco"), Method("CAMO-LS", "camo-ls"))
)

#: the event simulator's wall-clock limits per re-plan (seconds)
REPLAN_LIMITS = (0.1, 0.5, 2.0)
_EVENT_SETS = tuple(s for s in SCENARIO_SETS if not s.endswith(" start"))
REPLAN_METHODS = (
    (Method("naive repair", "repair", sets=_EVENT_SETS, note="cheapest insertion of the orphaned and new targets"),)
    + tuple(Method(f"{m.label} @ {t:g} s", m.solver, {"time_limit": t}) for m in MOEAS for t in REPLAN_LIMITS)
    + tuple(Method(m.label, m.solver, note="full budget: the limit") for m in MOEAS)
    + tuple(Method(f"reference (PyVRP) @ {t:g} s", "reference", {"time_limit": t, "time_per_solve": t / 20})
            for t in REPLAN_LIMITS[1:])
    + (Method("CAMO K=1", "camo", {"starts": 1}), Method("CAMO", "camo"), Method("CAMO-LS", "camo-ls"),
       Method("MO-PARCO K=1", "mo-parco", {"starts": 1}),
       Method("MO-PARCO", "mo-parco", sets=tuple(s for s in SCENARIO_SETS if s.startswith("N50A3")),
              note="K = n at N100A4 takes about a minute per re-plan: N50A3 only"))
)

#: the scaling artefact (issue 27): sizes from the paper's to 1,000 targets, and the wall-clock limits per instance
SCALING_SETS = ("N20A2", "N50A3", "N100A4", "N200A4", "N500A10", "N1000A20")
SCALING_LIMITS = (1.0, 10.0, 60.0)
_SCALING_DEFAULTS = MOEAS + (Method("CAMO", "camo"), Method("MO-PARCO", "mo-parco"), Method("CAMO-LS", "camo-ls"),
                             REFERENCE, EXACT)
#: the methods under each limit; the MOEAs without a generation cap (they run until the limit), the others
#: stop early where everything they would do fits (CAMO: all preferences at K = n; CAMO-LS: all at K = 1)
_TIMED = (("NSGA-II", "nsga2", {"n_gen": 10**9}), ("MOGLS", "mogls", {"n_iter": 10**9}), ("CAMO", "camo", {}),
          ("MO-PARCO", "mo-parco", {}), ("CAMO-LS", "camo-ls", {}), ("reference (PyVRP)", "reference", {}))
SCALING_METHODS = (
    _SCALING_DEFAULTS
    + tuple(Method(f"{label} @ {t:g} s", solver, {**extra, "time_limit": t}
                   | ({"time_per_solve": t / 20} if solver == "reference" else {}))
            for label, solver, extra in _TIMED for t in SCALING_LIMITS)
    + (Method("NSGA-II x10", "nsga2", {"n_gen": 40000},
              note="10x the default generations: the longest run, for the best-known front"),)
)
#: what the scaling artefact leaves out on purpose, and why (printed under its tables)
SCALING_NOT_PLANNED = ("MO-PARCO at its default budget (K = n) on N500A10 and N1000A20: every agent queries the "
                       "nodes at every step, 20 x CAMO's attention at N1000A20; one chunk of 2 preferences x 1,000 "
                       "starts ran 18 min on one core without finishing (session 12): about a day per instance. Its "
                       "rows under the time limits run.")
#: the families whose crossing with NSGA-II the scaling artefact looks for (neural and hybrid)
NEURAL_FAMILIES = ("CAMO", "MO-PARCO", "CAMO-LS")
#: instances per (method, set): 3 per set (5 for the cheap defaults up to n = 200, most already in the cache
#: from Tables I and II); CAMO at its default K = n decodes n rollouts per preference, about 1.7 h per
#: instance at n = 1,000 on one core: 1 instance at n >= 500; MO-PARCO's default moves every agent's query
#: at each step (20 x CAMO's attention at N1000A20): one chunk of 2 preferences x 1,000 starts ran 18 min
#: without finishing (session 12), about a day per instance: not planned at n >= 500
SCALING_COUNTS = {m.label: 3 for m in SCALING_METHODS}
SCALING_COUNTS.update({m.label: {"N20A2": 5, "N50A3": 5, "N100A4": 5, "N200A4": 5, "N500A10": 3, "N1000A20": 3}
                       for m in MOEAS + (Method("CAMO-LS", "camo-ls"),)})
SCALING_COUNTS.update({"CAMO": {"N20A2": 5, "N50A3": 5, "N100A4": 5, "N200A4": 5, "N500A10": 1, "N1000A20": 1},
                       "MO-PARCO": {"N20A2": 5, "N50A3": 5, "N100A4": 5, "N200A4": 5, "N500A10": 0, "N1000A20": 0}})


@dataclass(frozen=True)
class Phase:
    """One ``momtsp train`` run folder of a learning curve; ``after``: its log rows up to that epoch are
    dropped (the weights after it are the curve's start), -1 keeps them all; ``until``: its rows after that
    epoch are dropped, and its checkpoints of later epochs (the next phase started from the weights after
    row ``until``, its snapshot ``e{until + 1}``), None keeps them all."""

    folder: Path
    after: int = -1
    until: int | None = None

    def keeps(self, epoch: int) -> bool:
        """Whether the log row of ``epoch`` (0-based) is on the curve."""
        return self.after < epoch and (self.until is None or epoch <= self.until)


@dataclass(frozen=True)
class LearningRun:
    """A learning curve: ``solver`` (``camo`` or ``mo-parco``) trained in ``phases``, each from the weights
    the one before ended with (a new phase starts a fresh Adam: ``momtsp train --init-from``)."""

    solver: str
    phases: tuple[Phase, ...]

    @classmethod
    def of(cls, spec: LearningRun | Path | str) -> LearningRun:
        """``spec`` itself, or one CAMO run folder."""
        return spec if isinstance(spec, LearningRun) else cls("camo", (Phase(Path(spec)),))


_RUNS = _ROOT / "runs"
#: the learning curves' runs, each from its shipped model, one thread each (runs/README.md has their commands
#: and machines); their ``snapshots/`` (and a phase's final ``weights.pt``) are the checkpoints measured on the test sets
LEARNING_RUNS = {
    "REINFORCE": LearningRun("camo", (Phase(_RUNS / "camo-rl-cont"),)),
    "self-improvement + REINFORCE": LearningRun("camo", (Phase(_RUNS / "camo-si-rl"), Phase(_RUNS / "camo-si-rl-2"))),
    "MO-PARCO, REINFORCE": LearningRun("mo-parco", (Phase(_RUNS / "mo-parco", after=10),)),
    "MO-PARCO, self-improvement + REINFORCE": LearningRun("mo-parco", (Phase(_RUNS / "parco-si-rl"),
                                                                        Phase(_RUNS / "parco-si-rl-2"),
                                                                        Phase(_RUNS / "parco-si-rl-3", until=15),
                                                                        Phase(_RUNS / "parco-si-rl-4"),
                                                                        Phase(_RUNS / "parco-si-rl-5"))),
}
#: the self-improvement ablations drawn beside them (thin lines; runs/README.md says what each changed)
LEARNING_ABLATIONS = {
    "SI, cross-entropy only, the sample's order": _RUNS / "camo-si-sample-order",
    "SI, labels = own best samples (no local search)": _RUNS / "camo-si-nols",
    "SI, 20 local-search moves": _RUNS / "camo-si-ls20",
    "SI, least-travelled turns, start not imitated": _RUNS / "camo-si-turns-nostart",
    "SI, least-travelled turns": _RUNS / "camo-si-fixed-turns",
    "SI, canonical routes and turns": _RUNS / "camo-si-canonical",
    "SI, the model's own turns": _RUNS / "camo-si-model-turns",
    "SI + REINFORCE, learning rate 3e-5": _RUNS / "camo-si-rl-lr",
}
#: where each solver's curves start: (log, row, label, checkpoint key or None for the shipped default) -- the
#: model is the weights after that row of its own run's log
LEARNING_STARTS = {"camo": (_RUNS / "camo-main-n100" / "log.csv", 21, "start (camo.pt)", None),
                   "mo-parco": (_RUNS / "mo-parco" / "log.csv", 10, "start (mo-parco REINFORCE)", "mo-parco-reinforce")}


def phase_snapshots(run: LearningRun) -> list[tuple[int, Path]]:
    """``(epoch counted over all phases, checkpoint)`` of every snapshot of ``run`` found now, and each
    phase's ``weights.pt`` at the epoch its own progress records (a run stopped and resumed logs epochs past
    the ``weights.pt`` exported earlier; weights exported mid-epoch are left out)."""
    out, offset = [], 0
    for phase in run.phases:
        epochs = _logged_epochs(phase)
        skipped = phase.after + 1  # epochs before the curve's start (a snapshot there is the start or older)
        found = {offset + int(snap.stem[1:]) - skipped: snap for snap in (phase.folder / "snapshots").glob("e[0-9]*.pt")
                 if phase.keeps(int(snap.stem[1:]) - 1)}
        done = _weights_epoch(phase.folder / "weights.pt")
        if done is not None and phase.keeps(done - 1):
            found.setdefault(offset + done - skipped, phase.folder / "weights.pt")
        out += sorted(found.items())
        offset += epochs
    return out


def _weights_epoch(path: Path) -> int | None:
    """The epochs a run had finished when ``path`` (its exported weights) was written; None where the file
    is missing or was exported mid-epoch."""
    if not path.is_file():
        return None
    from camo.checkpoint import read_checkpoint

    progress = read_checkpoint(path).get("progress", {})
    return int(progress["epoch"]) if "epoch" in progress and not progress.get("step", 0) else None


def _logged_epochs(phase: Phase) -> int:
    """How many epochs of ``phase``'s log count (the rows it keeps)."""
    log = phase.folder / "log.csv"
    if not log.is_file():
        return 0
    with open(log) as f:
        return sum(1 for line in list(f)[1:] if line.strip() and phase.keeps(int(line.split(",")[0])))


def learning_artefact(runs: dict | None = None) -> Artefact:
    """The learning-curve artefact: each solver's start model and every snapshot of ``runs`` (default
    :data:`LEARNING_RUNS`; a plain folder is a CAMO run) found now, greedy (K = n) each, on 20 instances per
    Table I set."""
    runs = {label: LearningRun.of(spec) for label, spec in (LEARNING_RUNS if runs is None else runs).items()}
    methods = [Method(LEARNING_STARTS[solver][2], solver, needs=(LEARNING_STARTS[solver][3],) if LEARNING_STARTS[solver][3] else ())
               for solver in dict.fromkeys(r.solver for r in runs.values())]
    for label, run in runs.items():
        for epoch, snap in phase_snapshots(run):
            methods.append(Method(f"{label} e{epoch:04d}", run.solver, {"checkpoint": str(snap)}))
    return Artefact("learning", "Learning curves: REINFORCE against self-improvement (beyond the paper)",
                    ("N20A2", "N50A3", "N100A4"), tuple(methods), {m.label: 20 for m in methods}, "")


ARTEFACTS: dict[str, Artefact] = {
    "table1": Artefact("table1", "Baseline comparison (the paper's Table I)", ("N20A2", "N50A3", "N100A4"),
                       TABLE_METHODS, TABLE1_COUNTS, "Table I"),
    "table2": Artefact("table2", "Generalization to larger instances (the paper's Table II)",
                       ("N100A6", "N150A4", "N150A6", "N200A4", "N200A6"), TABLE_METHODS, TABLE2_COUNTS, "Table II"),
    "table3": Artefact("table3", "TSPLIB instances (the paper's Table III)", TABLE_III,
                       (Method("NSGA-II", "nsga2", paper="nsga2"), Method("CAMO", "camo", paper="camo")), {}, "Table III"),
    "table4": Artefact("table4", "Sampled sizes vs fixed N100A4 training (the paper's Table IV)",
                       ("N50A3", "N100A4", "N200A4"), TABLE4_METHODS, TABLE4_COUNTS, "Table IV"),
    "ablation": Artefact("ablation", "Ablation: CAMO vs w/o GA vs w/o CA (the paper's ablation figure)",
                         ("N20A2", "N50A3", "N100A4"), ABLATION_METHODS,
                         {m.label: {"N20A2": 100, "N50A3": 20, "N100A4": 20} for m in ABLATION_METHODS}, "Fig. Ablation"),
    "routes": Artefact("routes", "The paper's robot scenario: 50 targets, 3 agents, lambda = [1, 0] and [0, 1]",
                       ("robot",), (Method("CAMO", "camo"),), {}, "Fig. robot"),
    "learning": learning_artefact(),
    "anytime": Artefact("anytime", "HV against wall-clock time (beyond the paper)", ("N20A2", "N50A3", "N100A4"),
                        ANYTIME_METHODS, {m.label: 10 for m in ANYTIME_METHODS}, ""),
    "replan": Artefact("replan", "Re-planning after events: a robot fails or targets appear (beyond the paper)",
                       SCENARIO_SETS, REPLAN_METHODS, {}, ""),
    "scaling": Artefact("scaling", "Scaling to 1,000 targets: time, memory and HV under equal wall-clock limits (beyond the paper)",
                        SCALING_SETS, SCALING_METHODS, SCALING_COUNTS, ""),
}
#: ``--methods`` extends table3 with these (by label)
TABLE3_EXTRA = {m.label: m for m in TABLE_METHODS}
