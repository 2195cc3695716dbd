"""HV against budget for the MOEAs at growing n (issue 43): the curve a budget rule in n is chosen from.

    python -m experiments.scripts.moea_budget [--methods nsga2 mogls] [--sets N100A4 N500A10 N1000A20]
                                              [--instances 3] [--scale 10] [--depth paper|scaled]
                                              [--crossover ox|route] [--out results/moea/budget]

Each (method, set, instance) runs once, seed 0, on one core, at ``--scale`` x its paper budget (NSGA-II,
NSGA-III, MOEA/D: 4,000 generations; MOGLS: 10,000 iterations), and records at log-spaced generations the
normalized HV of its current front (the paper's reference points), its Gap to the best-known front of the
instance (every cached front of the store, ``--store``, and the run's own), and the seconds so far. Each run
is written to ``OUT/METHOD_SET_I.csv`` atomically when it ends, and a run whose file exists is not made again
(an interrupted sweep resumes). ``OUT/curves.md`` and ``curves.png`` (Gap against generations per target and
against seconds, one panel per set) are written from every file present.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import csv
import io
import time
from pathlib import Path

import numpy as np

from momtsp_env import REFERENCE_POINTS, dataset, gap, non_dominated, normalized_hv
from momtsp_env.atomic import atomic_write_text
from momtsp_env.plotting import save_figure
from solvers import get_solver, solver_config
from solvers.stop import DEPTH, ls_depth

from experiments.harness.plots import figure
from experiments.harness.fronts import best_known
from experiments.store import Store

#: the generations (iterations) per target of the summary's second table
PER_TARGET = (2, 5, 10, 20, 40, 80, 200)
FIELDS = ("method", "set", "instance", "n", "generation", "generations_per_target", "seconds", "hv", "gap_best_pct")


def checkpoints(total: int, count: int = 40) -> set[int]:
    """About ``count`` log-spaced generation counts from 1 to ``total``, ``total`` included."""
    return {int(g) for g in np.unique(np.geomspace(1, total, count).round())} | {total}


#: the label suffix of a curve whose local search is as deep as the scaled budget's (``--depth scaled``)
SCALED_DEPTH = " depth-n"
#: the label suffix of a curve with the route exchange instead of OX (``--crossover route``)
ROUTE_CROSSOVER = " route-x"


def solver_of(label: str) -> str:
    """The solver name of a curve's label (its suffixes removed)."""
    return label.split(" ")[0]


def run_curve(
    method: str,
    instance,
    set_name: str,
    total: int,
    best: np.ndarray | None,
    depth: str = "paper",
    crossover: str = "ox",
) -> list[dict]:
    """One run of ``method`` for ``total`` generations, its curve at :func:`checkpoints`; the Gap is to the union
    of ``best`` and the run's own final front. ``depth``: the local search's depth, the paper's 30 moves or
    ("scaled") the default budget's on this n (:func:`solvers.stop.ls_depth`); ``crossover``: the MOEAs'
    ``crossover`` field (MOGLS has none)."""
    cfg = solver_config(method)
    marks = checkpoints(total)
    ref = REFERENCE_POINTS[set_name]
    seen: list[tuple[int, float, np.ndarray]] = []
    steps = ls_depth(cfg, instance.n) if depth == "scaled" else getattr(solver_config(method, budget="paper"), DEPTH)
    extra = {"crossover": crossover} if crossover != "ox" else {}
    solver = get_solver(
        method, **{type(cfg).GENERATIONS: total, DEPTH: steps, "budget": "paper", "progress": False}, **extra
    )
    solver.prepare()  # kernels compiled before the clock starts
    start = time.perf_counter()

    def record(generation: int, points: np.ndarray) -> None:
        if generation in marks:
            seen.append((generation, time.perf_counter() - start, points.copy()))

    solver.solve(instance, seed=0, callback=record)
    union = np.concatenate([p for _, _, p in seen] + ([best] if best is not None else []))
    best_hv = normalized_hv(union[non_dominated(union)], ref)
    label = method + (SCALED_DEPTH if depth == "scaled" else "") + (ROUTE_CROSSOVER if crossover == "route" else "")
    return [
        {
            "method": label,
            "set": set_name,
            "instance": instance.name,
            "n": instance.n,
            "generation": g,
            "generations_per_target": g / instance.n,
            "seconds": s,
            "hv": (hv := normalized_hv(p, ref)),
            "gap_best_pct": gap(hv, best_hv),
        }
        for g, s, p in seen
    ]


def _csv(rows: list[dict]) -> str:
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=FIELDS)
    writer.writeheader()
    writer.writerows(rows)
    return text.getvalue()


def read_curves(out: Path) -> list[dict]:
    """Every run's rows in ``out``."""
    rows = []
    for path in sorted(out.glob("*_*_*.csv")):
        with path.open() as f:
            rows += [
                {k: (v if k in ("method", "set", "instance") else float(v)) for k, v in r.items()}
                for r in csv.DictReader(f)
            ]
    return rows


def summary(rows: list[dict]) -> str:
    """Markdown: per (method, set) the mean Gap over instances at each 1x, 2x, 5x, 10x ... of the paper budget,
    with the mean seconds there."""
    lines = [
        "# The MOEAs' HV against budget (issue 43)",
        "",
        "Written by `python -m experiments.scripts.moea_budget`. Mean Gap % to the best-known front (the store's "
        "union and the run's own) over the instances, and mean seconds so far, at multiples of the paper budget "
        "(NSGA-II, NSGA-III, MOEA/D 4,000 generations; MOGLS 10,000 iterations), one core, seed 0. A method "
        f"marked `{SCALED_DEPTH.strip()}` ran with its local search as deep as the default (scaled) budget's on "
        "that size (30 improving moves per 100 targets), the others with the paper's 30; one marked "
        f'`{ROUTE_CROSSOVER.strip()}` ran with the route exchange (`crossover="route"`) instead of OX.',
        "",
        "| method | set | instances | " + " | ".join(f"{m:g}x" for m in (0.1, 0.25, 0.5, 1, 2, 5, 10)) + " |",
        "|---|---|---|" + "---|" * 7,
    ]
    for key in dict.fromkeys((r["method"], r["set"]) for r in rows):
        mine = [r for r in rows if (r["method"], r["set"]) == key]
        base = solver_config(solver_of(key[0]))
        paper = getattr(base, type(base).GENERATIONS)
        names = sorted({r["instance"] for r in mine})
        cells = []
        for m in (0.1, 0.25, 0.5, 1, 2, 5, 10):
            at = []
            for name in names:
                run = [r for r in mine if r["instance"] == name and r["generation"] <= m * paper]
                if run and max(r["generation"] for r in mine if r["instance"] == name) >= m * paper:
                    at.append(max(run, key=lambda r: r["generation"]))
            cells.append(
                f"{np.mean([r['gap_best_pct'] for r in at]):.2f} % ({np.mean([r['seconds'] for r in at]):.0f} s)"
                if len(at) == len(names)
                else ""
            )
        lines.append(f"| {key[0]} | {key[1]} | {len(names)} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "The same per target: mean Gap % at generations (MOGLS: iterations) per target",
        "",
        "| method | set | instances | " + " | ".join(f"{g:g}" for g in PER_TARGET) + " |",
        "|---|---|---|" + "---|" * len(PER_TARGET),
    ]
    for key in dict.fromkeys((r["method"], r["set"]) for r in rows):
        mine = [r for r in rows if (r["method"], r["set"]) == key]
        names = sorted({r["instance"] for r in mine})
        cells = []
        for g in PER_TARGET:
            at = [
                max(
                    (r for r in mine if r["instance"] == k and r["generations_per_target"] <= g),
                    key=lambda r: r["generation"],
                )
                for k in names
                if max(r["generations_per_target"] for r in mine if r["instance"] == k) >= g
            ]
            cells.append(
                f"{np.mean([r['gap_best_pct'] for r in at]):.2f} % ({np.mean([r['seconds'] for r in at]):.0f} s)"
                if len(at) == len(names)
                else ""
            )
        lines.append(f"| {key[0]} | {key[1]} | {len(names)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n\n![curves](curves.png)\n"


def plot(rows: list[dict], path: Path) -> Path:
    """Gap against generations per target (top) and seconds (bottom), one column per set, one line per run."""
    sets = list(dict.fromkeys(r["set"] for r in rows))
    methods = sorted({r["method"] for r in rows})
    fig = figure(4.2 * len(sets), 7.0)
    for k, s in enumerate(sets):
        for row, x in enumerate(("generations_per_target", "seconds")):
            ax = fig.add_subplot(2, len(sets), row * len(sets) + k + 1)
            for i, m in enumerate(methods):
                for j, name in enumerate(sorted({r["instance"] for r in rows if r["set"] == s and r["method"] == m})):
                    run = sorted(
                        (r for r in rows if r["instance"] == name and r["method"] == m), key=lambda r: r["generation"]
                    )
                    ax.plot(
                        [r[x] for r in run],
                        [max(r["gap_best_pct"], 1e-3) for r in run],
                        color=f"C{i}",
                        lw=1,
                        label=m if j == 0 else None,
                    )
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.grid(alpha=0.3, which="both")
            ax.set_xlabel("generations (iterations) per target" if row == 0 else "seconds (one core)")
            if k == 0:
                ax.set_ylabel("Gap to best-known (%)")
            if row == 0:
                ax.set_title(s, fontsize=9)
                ax.legend(fontsize=7)
    return save_figure(fig, path)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--methods", nargs="+", default=["nsga2", "mogls"])
    parser.add_argument("--sets", nargs="+", default=["N100A4", "N500A10", "N1000A20"])
    parser.add_argument("--instances", type=int, default=3)
    parser.add_argument("--scale", type=float, default=10.0, help="the longest budget, in paper budgets")
    parser.add_argument(
        "--store", type=Path, default=Path("results/paper/cache"), help="the store of best-known fronts"
    )
    parser.add_argument("--out", type=Path, default=Path("results/moea/budget"))
    parser.add_argument(
        "--depth",
        choices=["paper", "scaled"],
        default="paper",
        help="the local search's depth: the paper's 30 moves, or the scaled budget's on each n",
    )
    parser.add_argument(
        "--crossover",
        choices=["ox", "route"],
        default="ox",
        help="the MOEAs' crossover: order crossover (the default) or the route exchange",
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    store = Store(args.store)
    for set_name in args.sets:
        best = best_known(store, set_name)
        for inst in dataset(set_name, num=args.instances):
            for method in args.methods:
                stem = (
                    method
                    + ("-depth" if args.depth == "scaled" else "")
                    + ("-route" if args.crossover == "route" else "")
                )
                path = args.out / f"{stem}_{set_name}_{inst.name.split('#')[1]}.csv"
                if path.exists():
                    continue
                cfg = solver_config(method)
                total = int(args.scale * getattr(cfg, type(cfg).GENERATIONS))
                atomic_write_text(
                    path,
                    _csv(run_curve(method, inst, set_name, total, best.get(inst.name), args.depth, args.crossover)),
                )
                print(f"{path}: done", flush=True)
    rows = read_curves(args.out)
    atomic_write_text(args.out / "curves.md", summary(rows))
    print(f"wrote {plot(rows, args.out / 'curves.png')} and {args.out / 'curves.md'}")


if __name__ == "__main__":
    main()
