"""Learning curves (beyond the paper; ``momtsp reproduce learning``): the training runs behind the shipped
models (:data:`LEARNING_RUNS`, each a chain of run folders), every snapshot of them measured on the test
sets (:func:`learning_artefact`), and the writer: validation HV against training instances and CPU hours,
read from the runs' logs (phases joined end to end), and the Gap to best-known of the snapshots."""

from __future__ import annotations

import csv
import io
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from momtsp_env import REFERENCE_POINTS, normalized_hv
from momtsp_env.atomic import atomic_write
from momtsp_env.plotting import save_figure

from experiments.artefacts.methods import TABLE1_COUNTS
from experiments.harness.fronts import best_known
from experiments.harness.scores import paper_numbers
from experiments.harness.spec import Artefact, Method

__all__ = [
    "ARTEFACT",
    "LEARNING_RUNS",
    "LEARNING_ABLATIONS",
    "LEARNING_STARTS",
    "LearningRun",
    "Phase",
    "phase_snapshots",
    "learning_artefact",
    "learning_curves",
    "write_learning",
    "PAPER_BUDGET",
]

#: the paper's training budget (sec. V-A): 400 epochs x 100,000 instances in about 70 h on an A100
PAPER_BUDGET = {"instances": 40_000_000, "hours": 70.0}
_VAL = ("N20A2", "N50A3", "N100A4")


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


_RUNS = Path(__file__).resolve().parents[2] / "runs"
#: the learning curves' runs, each from its shipped model, one thread each (runs/README.md has their commands
#: and machines); their ``snapshots/`` (and a phase's final ``weights.pt``) are the checkpoints measured on the test sets
LEARNING_RUNS = {
    "REINFORCE": LearningRun("camo", (Phase(_RUNS / "camo-rl-cont"),)),
    "self-improvement + REINFORCE": LearningRun("camo", (Phase(_RUNS / "camo-si-rl"), Phase(_RUNS / "camo-si-rl-2"))),
    "MO-PARCO, REINFORCE": LearningRun("mo-parco", (Phase(_RUNS / "mo-parco", after=10),)),
    "MO-PARCO, self-improvement + REINFORCE": LearningRun(
        "mo-parco",
        (
            Phase(_RUNS / "parco-si-rl"),
            Phase(_RUNS / "parco-si-rl-2"),
            Phase(_RUNS / "parco-si-rl-3", until=15),
            Phase(_RUNS / "parco-si-rl-4"),
            Phase(_RUNS / "parco-si-rl-5"),
        ),
    ),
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
LEARNING_STARTS = {
    "camo": (_RUNS / "camo-main-n100" / "log.csv", 21, "start (CAMO REINFORCE)", "camo-reinforce"),
    "mo-parco": (_RUNS / "mo-parco" / "log.csv", 10, "start (mo-parco REINFORCE)", "mo-parco-reinforce"),
}


def phase_snapshots(run: LearningRun) -> list[tuple[int, Path]]:
    """``(epoch counted over all phases, checkpoint)`` of every snapshot of ``run`` found now, and each
    phase's ``weights.pt`` at the epoch its own progress records (a run stopped and resumed logs epochs past
    the ``weights.pt`` exported earlier; weights exported mid-epoch are left out)."""
    out, offset = [], 0
    for phase in run.phases:
        epochs = _logged_epochs(phase)
        skipped = phase.after + 1  # epochs before the curve's start (a snapshot there is the start or older)
        found = {
            offset + int(snap.stem[1:]) - skipped: snap
            for snap in (phase.folder / "snapshots").glob("e[0-9]*.pt")
            if phase.keeps(int(snap.stem[1:]) - 1)
        }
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
    methods = [
        Method(
            LEARNING_STARTS[solver][2],
            solver,
            needs=(LEARNING_STARTS[solver][3],) if LEARNING_STARTS[solver][3] else (),
        )
        for solver in dict.fromkeys(r.solver for r in runs.values())
    ]
    for label, run in runs.items():
        for epoch, snap in phase_snapshots(run):
            methods.append(Method(f"{label} e{epoch:04d}", run.solver, {"checkpoint": str(snap)}))
    return Artefact(
        "learning",
        "Learning curves: REINFORCE against self-improvement (beyond the paper)",
        ("N20A2", "N50A3", "N100A4"),
        tuple(methods),
        {m.label: 20 for m in methods},
        "",
        section=_section,
        unmeasured="A snapshot's test-set evaluation takes up to about 25 min of one core (MO-PARCO greedy at K = n "
        "on the three sets), so a selection of each run's snapshots along its curve was solved, not every one.",
    )


def _read_log(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items() if v != ""} for row in csv.DictReader(f)]


def _counters(row: dict) -> dict:
    return {
        "instances": row["instances"],
        "labelled": row.get("labelled", 0.0),
        "cpu_h": row.get("cpu_s", row["wall_s"]) / 3600,
        "wall_h": row["wall_s"] / 3600,
    }


def _start(solver: str) -> dict:
    """The start point of ``solver``'s curves: the shipped model's row of its own run's log."""
    log, row, _, _ = LEARNING_STARTS[solver]
    base = next(r for r in _read_log(log) if int(r["epoch"]) == row)
    return {
        "epoch": 0,
        "instances": 0,
        "labelled": 0,
        "cpu_h": 0.0,
        "wall_h": 0.0,
        **{f"val_hv_{s}": base[f"val_hv_{s}"] for s in _VAL},
    }


def _curve(run: LearningRun) -> list[dict]:
    """The start and every logged epoch of ``run``'s phases, counters running on over the phases."""
    points = [_start(run.solver)]
    for phase in run.phases:
        log = phase.folder / "log.csv"
        rows = _read_log(log) if log.is_file() else []
        before = next((_counters(r) for r in rows if int(r["epoch"]) == phase.after), None)
        offset = dict(points[-1])
        for r in rows:
            if not phase.keeps(int(r["epoch"])):
                continue
            now = _counters(r)
            point = {
                "epoch": offset["epoch"] + int(r["epoch"]) - phase.after,
                **{k: offset[k] + v - (before[k] if before else 0.0) for k, v in now.items()},
                **{f"val_hv_{s}": r[f"val_hv_{s}"] for s in _VAL if f"val_hv_{s}" in r},
            }
            points.append(point)
    for p in points:
        p["val_hv"] = float(np.mean([p[f"val_hv_{s}"] for s in _VAL]))
    return points


def learning_curves(runs: dict | None = None) -> dict[str, list[dict]]:
    """Per run label of ``runs`` (default :data:`LEARNING_RUNS`; a plain
    folder is a CAMO run): its start point and every logged epoch, each with ``instances``, ``labelled``,
    ``cpu_h``, ``wall_h`` and ``val_hv`` (mean over the validation sets)."""
    return {label: _curve(LearningRun.of(spec)) for label, spec in (LEARNING_RUNS if runs is None else runs).items()}


def _snapshot_gaps(table: list[dict], curves: dict[str, list[dict]], solvers: dict[str, str]) -> dict[str, list[dict]]:
    """Per run label: the Gap to best-known of each measured snapshot, with its CPU hours and instances."""
    starts = {LEARNING_STARTS[solver][2]: solver for solver in LEARNING_STARTS}
    gaps: dict[str, dict[int, dict]] = defaultdict(dict)
    for d in table:
        if d.get("gap_to_best") is None:
            continue
        if d["method"] in starts:
            targets = [(label, 0) for label in curves if solvers[label] == starts[d["method"]]]
        else:
            label, snap = d["method"].rsplit(" ", 1)
            targets = [(label, int(snap[1:]))]
        for label, epoch in targets:
            point = next((p for p in curves.get(label, []) if p["epoch"] == epoch), None)
            if point is not None:
                entry = gaps[label].setdefault(
                    epoch, {"epoch": epoch, "cpu_h": point["cpu_h"], "instances": point["instances"]}
                )
                entry[d["set"]] = d["gap_to_best"]  # in %
    return {label: [v for _, v in sorted(by.items())] for label, by in gaps.items()}


def _paper_gaps(plan, solver: str) -> dict[str, float]:
    """The paper's HV of ``solver`` (Table I) as a Gap to the mean HV of our best-known fronts, on the
    instances of Table I where the MOEAs with local search ran too (100 / 20 / 20: there the best-known
    fronts are strong)."""
    paper = paper_numbers()
    out = {}
    for s in _VAL:
        theirs = paper.get(("table1", solver, s, "hv"))  # the paper rows are named by solver
        best = best_known(plan.cache, s)
        count = TABLE1_COUNTS["NSGA-II"][s]
        fronts = [best[f"{s}#{i}"] for i in range(count) if f"{s}#{i}" in best]
        if theirs is not None and len(fronts) == count:
            best_hv = float(np.mean([normalized_hv(f, REFERENCE_POINTS[s]) for f in fronts]))
            out[s] = 100 * (best_hv - theirs) / best_hv
    return out


def _plot(curves, extra, gaps, solvers, paper_gap, out: Path) -> Path:
    from matplotlib.figure import Figure

    gap_solvers = list(dict.fromkeys(solvers[label] for label in curves))
    fig = Figure(figsize=(4.5 * (2 + len(gap_solvers)), 4.2), dpi=110)
    axes = [fig.add_subplot(1, 2 + len(gap_solvers), k + 1) for k in range(2 + len(gap_solvers))]
    colors = {label: f"C{i}" for i, label in enumerate(curves)}
    for label, points in curves.items():
        axes[0].plot(
            [p["instances"] for p in points],
            [p["val_hv"] for p in points],
            "-",
            color=colors[label],
            label=label,
            lw=1.2,
        )
        axes[1].plot(
            [p["cpu_h"] for p in points], [p["val_hv"] for p in points], "-", color=colors[label], label=label, lw=1.2
        )
        ax = axes[2 + gap_solvers.index(solvers[label])]
        for s, style in zip(_VAL, ("o-", "s--", "^:")):
            pts = [g for g in gaps.get(label, []) if s in g]
            if pts:
                ax.plot(
                    [g["cpu_h"] for g in pts],
                    [g[s] for g in pts],
                    style,
                    color=colors[label],
                    ms=4,
                    label=f"{label} {s}",
                )
    for i, (label, points) in enumerate(extra.items()):
        for ax, x in ((axes[0], [p["instances"] for p in points]), (axes[1], [p["cpu_h"] for p in points])):
            ax.plot(x, [p["val_hv"] for p in points], "-", color=f"C{i + len(curves)}", lw=0.7, alpha=0.8, label=label)
    axes[0].set_xscale("symlog", linthresh=3200)  # the start (0 instances) stays on the axis
    axes[0].axvline(PAPER_BUDGET["instances"], color="k", ls="--", lw=0.8)
    axes[0].text(PAPER_BUDGET["instances"], axes[0].get_ylim()[0], " paper: 40 M", fontsize=7, rotation=90, va="bottom")
    axes[0].set_xlabel("training instances (gradient steps x batch)")
    axes[1].set_xlabel("CPU hours (one thread; labels included)")
    axes[0].set_ylabel("validation HV (mean of N20A2, N50A3, N100A4)")
    axes[1].set_title(
        f"paper: {PAPER_BUDGET['hours']:g} h on an A100, {PAPER_BUDGET['instances'] / 1e6:g} M instances", fontsize=8
    )
    for solver, ax in zip(gap_solvers, axes[2:]):
        for s, style in zip(_VAL, ("-", "--", ":")):
            if s in paper_gap[solver]:
                ax.axhline(paper_gap[solver][s], color="k", ls=style, lw=0.7, label=f"paper's {solver} {s}")
        ax.set_xlabel("CPU hours")
        ax.set_ylabel(f"{solver}: Gap to best-known on the test sets (%)")
    fig.subplots_adjust(wspace=0.3)
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6)
    return save_figure(fig, out / "learning.png")


def _csv(curves, gaps) -> str:
    rows = []
    for label, points in curves.items():
        by_epoch = {g["epoch"]: g for g in gaps.get(label, [])}
        for p in points:
            g = by_epoch.get(p["epoch"], {})
            rows.append(
                {
                    "run": label,
                    "epoch": p["epoch"],
                    "instances": int(p["instances"]),
                    "labelled": int(p["labelled"]),
                    "cpu_h": round(p["cpu_h"], 3),
                    "wall_h": round(p["wall_h"], 3),
                    **{f"val_hv_{s}": round(p[f"val_hv_{s}"], 5) for s in _VAL},
                    "val_hv": round(p["val_hv"], 5),
                    **{f"gap_best_{s}": round(g[s], 3) for s in _VAL if s in g},
                }
            )
    fields = list(dict.fromkeys(k for r in rows for k in r))
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=fields)
    writer.writeheader()
    writer.writerows(rows)
    return text.getvalue()


def _markdown(curves, gaps, paper_gap) -> str:
    lines = [
        "",
        "## Learning curves",
        "",
        "Validation HV: greedy decoding, 101 preferences, 8 starts, on the 10 validation instances per set (seeds",
        "7001-7003, no test set), as each run logged it; each curve starts at its shipped model (camo.pt or",
        "mo-parco's REINFORCE model: the row of its own training log). Gap: greedy decoding (K = n) on the test sets above at",
        "each snapshot. CPU hours: the training process's CPU time on one thread (label workers' CPU time added;",
        "a log without it, its wall time). A run in phases continues from the weights of the phase before with",
        "a fresh Adam; runs/README.md says on which machine each phase ran.",
        "",
        "| run | epochs | training instances | labelled | CPU h | val HV start -> last | best val HV (epoch) |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, points in curves.items():
        last = points[-1]
        best = max(points, key=lambda p: p["val_hv"])
        lines.append(
            f"| {label} | {last['epoch']} | {int(last['instances']):,} | {int(last['labelled']):,} | "
            f"{last['cpu_h']:.2f} | {points[0]['val_hv']:.4f} -> {last['val_hv']:.4f} | "
            f"{best['val_hv']:.4f} ({best['epoch']}) |"
        )
    lines += [
        "",
        "Gap to best-known (%) at the snapshots:",
        "",
        "| run | epoch | CPU h | " + " | ".join(_VAL) + " |",
        "|---|---|---|" + "---|" * len(_VAL),
    ]
    for label, items in gaps.items():
        for g in items:
            lines.append(
                f"| {label} | {g['epoch']} | {g['cpu_h']:.2f} | "
                + " | ".join(f"{g[s]:.2f}" if s in g else "" for s in _VAL)
                + " |"
            )
    for solver, numbers in paper_gap.items():
        if numbers:
            lines.append(
                f"| the paper's {solver} (its Table I HV against our best-known, 100 / 20 / 20 instances) | | | "
                + " | ".join(f"{numbers[s]:.2f}" if s in numbers else "" for s in _VAL)
                + " |"
            )
    return "\n".join(lines) + "\n"


def write_learning(
    plan, table: list[dict], out: Path, runs: dict | None = None, ablations: dict | None = None
) -> tuple[list[Path], str]:
    """The learning-curve PNG (validation HV against training instances and CPU hours, the ablations'
    thin; per solver the Gap to best-known of the snapshots against CPU hours), its CSV, and a markdown section."""
    runs = {label: LearningRun.of(spec) for label, spec in (LEARNING_RUNS if runs is None else runs).items()}
    ablations = {
        label: LearningRun.of(spec) for label, spec in (LEARNING_ABLATIONS if ablations is None else ablations).items()
    }
    curves = learning_curves(runs)
    extra = {k: v for k, v in learning_curves(ablations).items() if len(v) > 1}
    solvers = {label: run.solver for label, run in {**runs, **ablations}.items()}
    gaps = _snapshot_gaps(table, curves, solvers)
    paper_gap = {solver: _paper_gaps(plan, solver) for solver in dict.fromkeys(solvers[label] for label in curves)}
    png = _plot(curves, extra, gaps, solvers, paper_gap, out)
    curves_csv = out / "learning_curves.csv"
    text = _csv({**curves, **extra}, gaps)
    atomic_write(curves_csv, lambda f: f.write(text.encode()))
    return [png, curves_csv], _markdown({**curves, **extra}, gaps, paper_gap)


def _section(plan, rows, table, out: Path) -> tuple[list[Path], str]:
    return write_learning(plan, table, out)


ARTEFACT = learning_artefact()
