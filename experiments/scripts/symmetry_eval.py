"""#56's small measurement: CAMO checkpoints greedy and augmented on N20A2 instances with exact fronts.

    python -m experiments.scripts.symmetry_eval L1-s0=runs/sym-l1-s0/best.pt L8-s1=runs/sym-l8-s1/best.pt \
        [--instances 100] [--out results/camo/symmetry]

For each ``LABEL=CHECKPOINT``: CAMO (greedy, the solver's defaults: 101 preferences, every target a forced first
move) and CAMO-IA (the same under the 8 dihedral views, each preference's best kept) on fresh uniform N20A2
instances (:data:`FRESH_SEED`: no training, validation, test set or earlier choice of this project draws from it;
the standard N20A2 is seed 2026, the validation sets 7001-7003, the calibration set 9100), their exact fronts
from the project's exact solver. Gap = the paper's: ``100 (mean exact HV - mean HV) / mean
exact HV``; augmentation gain = ``100 (mean HV of CAMO-IA - mean HV of CAMO) / mean HV of CAMO``. Beside them:
the training the checkpoint had (its run's ``log.csv``: the epoch whose validation HV was the best, its
instances and CPU seconds). Writes ``OUT.md`` and ``OUT.csv`` (per checkpoint and instance: both HVs and the
exact one); the rows of other labels already in them (on as many instances) are kept.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["main", "training_at_best", "FRESH_SEED"]

#: the seed of the fresh instances (named here: no other code draws from it)
FRESH_SEED = 5602
#: the HV reference point of N20A2 (the paper's)
REF = (7.0, 6.0)


def training_at_best(checkpoint: Path) -> dict:
    """The row of ``checkpoint``'s run log (``log.csv`` beside it) with the best validation HV: what the best
    checkpoint had seen (empty where there is no log)."""
    log = checkpoint.parent / "log.csv"
    if not log.is_file():
        return {}
    with open(log, newline="") as f:
        rows = list(csv.DictReader(f))
    column = next((c for c in rows[0] if c.startswith("val_hv")), None) if rows else None
    if column is None:
        return {}
    best = max(rows, key=lambda r: float(r[column]))
    return {"epoch": int(best["epoch"]), "instances": int(best["instances"]), "cpu_s": float(best["cpu_s"])}


def _earlier(out: Path, labels: set[str], instances: int) -> tuple[list[tuple], list[str]]:
    """The rows of an earlier run into ``out`` of other labels on as many instances (kept: a later run adds a
    checkpoint without decoding the others again)."""
    csv_path, md_path = out.with_suffix(".csv"), out.with_suffix(".md")
    if not (csv_path.is_file() and md_path.is_file()):
        return [], []
    with open(csv_path, newline="") as f:
        old = [r for r in csv.DictReader(f) if r["run"] not in labels]
    counts = {r["run"]: 0 for r in old}
    for r in old:
        counts[r["run"]] += 1
    if any(k != instances for k in counts.values()):
        return [], []
    rows = [
        (r["run"], int(r["instance"]), float(r["hv_camo"]), float(r["hv_camo_ia"]), float(r["hv_exact"])) for r in old
    ]
    table = [
        line
        for line in md_path.read_text().splitlines()
        if line.split("|")[1:2] and line.split("|")[1].strip() in counts
    ]
    return rows, table


def main(argv: list[str] | None = None) -> int:
    from momtsp_env import generate_dataset, normalized_hv
    from momtsp_env.atomic import atomic_write_text
    from solvers import get_solver

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", metavar="LABEL=CHECKPOINT")
    parser.add_argument("--instances", type=int, default=100)
    parser.add_argument("--out", type=Path, default=Path("results/camo/symmetry"))
    args = parser.parse_args(argv)
    pairs = [item.partition("=") for item in args.checkpoints]
    if any(not sep or not label for label, sep, _ in pairs):
        raise SystemExit(f"give LABEL=CHECKPOINT, got {args.checkpoints}")
    kept_rows, kept_table = _earlier(args.out, {label for label, _, _ in pairs}, args.instances)
    instances = generate_dataset(20, 2, args.instances, FRESH_SEED, name="fresh-N20A2")
    ref = REF
    exact_solver = get_solver("exact")
    exact = np.array([normalized_hv(exact_solver.solve(inst, seed=0).points, ref) for inst in instances])
    rows, table = list(kept_rows), list(kept_table)
    for label, _, path in pairs:
        seen = training_at_best(Path(path))
        hv = {}
        seconds = {}
        for method in ("camo", "camo-ia"):
            solver = get_solver(method, checkpoint=path, threads=1)
            solver.prepare()
            start = time.perf_counter()
            hv[method] = np.array([normalized_hv(solver.solve(inst, seed=0).points, ref) for inst in instances])
            seconds[method] = time.perf_counter() - start
        greedy, ia = float(hv["camo"].mean()), float(hv["camo-ia"].mean())
        gap = 100 * (exact.mean() - greedy) / exact.mean()
        gap_ia = 100 * (exact.mean() - ia) / exact.mean()
        trained = (
            f"{seen['epoch']} | {seen['instances']:,} | {seen['cpu_s'] / 3600:.2f}" if seen else " |  | "
        )  # no run log beside a shipped checkpoint
        table.append(
            f"| {label} | `{path}` | {trained} | {greedy:.4f} | {gap:.2f} | {ia:.4f} | {gap_ia:.2f} | "
            f"{100 * (ia - greedy) / greedy:.2f} | {int((hv['camo-ia'] > hv['camo'] + 1e-12).sum())} | "
            f"{seconds['camo']:.0f} / {seconds['camo-ia']:.0f} |"
        )
        rows += [(label, i, hv["camo"][i], hv["camo-ia"][i], exact[i]) for i in range(len(instances))]
        print(table[-1], flush=True)
    md = [
        "# Greedy CAMO and its augmentation, against exact fronts (#56)",
        "",
        f"`python -m experiments.scripts.symmetry_eval LABEL=CHECKPOINT ... --instances {args.instances}` (the rows "
        f"of one call or several; the last added {', '.join(args.checkpoints)}): "
        f"{len(instances)} fresh uniform N20A2 instances (seed {FRESH_SEED}) with exact fronts (the exact solver; "
        f"mean exact HV {exact.mean():.5f}); one torch thread. Gap: the paper's, to the exact fronts; gain: CAMO-IA over CAMO. "
        "Trained: the epoch of the checkpoint (its best validation HV) and what the run had done by then.",
        "",
        "| run | checkpoint | epoch | training instances | CPU h | CAMO HV | Gap % | CAMO-IA HV | Gap % | "
        "augmentation gain % | instances IA ahead | s greedy / IA |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
        *table,
    ]
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["run", "instance", "hv_camo", "hv_camo_ia", "hv_exact"])
    writer.writerows([label, i, f"{a:.10g}", f"{b:.10g}", f"{c:.10g}"] for label, i, a, b, c in rows)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out.with_suffix(".md"), "\n".join(md) + "\n")
    atomic_write_text(args.out.with_suffix(".csv"), text.getvalue())
    print(f"wrote {args.out.with_suffix('.md')}, {args.out.with_suffix('.csv')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
