"""Independent runs (beyond the paper): the stochastic methods solved :data:`RUNS` times with independent seeds
on the first :data:`INSTANCES` instances of each Table I set, judged per instance across the runs, as PlatEMO
and jMetal report them.

Per instance, each method's runs are held against NSGA-II's by the two-sided Wilcoxon rank-sum test
(``scipy.stats.mannwhitneyu``; HVs equal by :func:`momtsp_env.tied` are equal) at :data:`ALPHA`, no
correction (PlatEMO's convention): ``+`` higher HV, ``-`` lower, ``≈`` no difference shown; per set the counts
``+ / - / ≈`` over its instances (PlatEMO's last row). Beside the mean HV: the seed-to-seed standard deviation
(per instance over the runs, averaged over the instances) and the instance-to-instance one (of the per-instance
means over the runs), which says how much of a table's spread is the method's own randomness.

Run ``r`` solves instance ``i`` with seed ``r * RUN_SEED + i``: run 0 is the tables' solve (Table I's config,
seed ``i``: the cache already holds it). The MOEAs run at Table I's budget, CAMO-LS at its default (its local
search is seeded). CAMO, CAMO-IA and MO-PARCO decode greedily: their fronts do not depend on the seed (one run
is every run), so they are not here.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
import scipy.stats

from momtsp_env.atomic import atomic_write_text

from experiments.artefacts.methods import MOEAS
from experiments.harness.spec import Artefact, Method
from experiments.harness.stats import ALPHA, snap_ties
from experiments.provenance import environment

__all__ = ["ARTEFACT", "RUNS", "INSTANCES", "RUN_SEED", "BASELINE", "per_instance", "write_runs"]

#: independent runs per (method, instance), instances per set, and the seed stride between runs
RUNS = 10
INSTANCES = 10
RUN_SEED = 1000
#: the method every other is held against, per instance
BASELINE = "NSGA-II"
#: the fewest runs of each side a rank-sum test is made on (4 against 4: the smallest two-sided p is 0.029)
MIN_RUNS = 4

_STOCHASTIC = (*MOEAS, Method("CAMO-LS", "camo-ls"))
_SETS = ("N20A2", "N50A3", "N100A4")


def _run_label(label: str, run: int) -> str:
    return f"{label} run {run}"


def _base_label(row_label: str) -> tuple[str, int]:
    label, _, run = row_label.rpartition(" run ")
    return label, int(run)


def per_instance(rows) -> dict[str, dict[str, dict[str, list[float]]]]:
    """``{set: {method: {instance: [HV of each run done]}}}`` of the artefact's rows (runs in order)."""
    out: dict[str, dict[str, dict[str, list[float]]]] = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for row in sorted(rows, key=lambda r: _base_label(r.label)[1]):
        label, _ = _base_label(row.label)
        for name, hv in zip(row.names, row.hv.tolist()):
            out[row.set_name][label][name].append(hv)
    return out


def _rank_sum(a: list[float], b: list[float]) -> tuple[str, float | None]:
    """The marker and p-value of runs ``a`` against ``b`` (HVs equal by the tie rule made equal first)."""
    if min(len(a), len(b)) < MIN_RUNS:
        return "", None
    pooled = snap_ties(np.array([a + b]))[0]
    x, y = pooled[: len(a)], pooled[len(a) :]
    if np.all(pooled == pooled[0]):
        return "≈", 1.0
    p = float(scipy.stats.mannwhitneyu(x, y, alternative="two-sided").pvalue)
    if p >= ALPHA:
        return "≈", p
    return ("+" if np.median(x) > np.median(y) or (np.median(x) == np.median(y) and x.mean() > y.mean()) else "-"), p


def _summary(hv: dict[str, dict[str, list[float]]], base: dict[str, list[float]] | None) -> dict:
    """One method's numbers on one set from its runs ``hv`` (instance -> runs) against ``base``'s."""
    names = sorted(hv)
    means = np.array([np.mean(hv[k]) for k in names])
    within = [np.std(hv[k], ddof=1) for k in names if len(hv[k]) > 1]
    markers = {k: _rank_sum(hv[k], base[k]) for k in names if base is not None and k in base}
    counts = {m: sum(1 for v, _ in markers.values() if v == m) for m in ("+", "-", "≈")}
    return {
        "instances": len(names),
        "runs": min(len(hv[k]) for k in names),
        "hv": float(means.mean()),
        "seed_sd": float(np.mean(within)) if within else math.nan,
        "instance_sd": float(means.std(ddof=1)) if len(means) > 1 else math.nan,
        "counts": counts,
        "untested": sum(1 for v, _ in markers.values() if v == ""),
        "per_instance": {
            k: {"runs": hv[k], **({"marker": markers[k][0], "p": markers[k][1]} if k in markers else {})} for k in names
        },
    }


def _sd(value: float) -> str:
    """A standard deviation's cell ("" where there is none: one run or one instance)."""
    return "" if not math.isfinite(value) else f"{value:.2g}"


def write_runs(plan, rows, out: Path) -> list[Path]:
    """``runs.md`` (per set: each method's mean HV, both standard deviations, its +/-/≈ counts against NSGA-II),
    ``runs.csv`` (per method, set and instance: every run's HV, the marker and p) and ``runs.json``."""
    data = per_instance([r for r in rows if r.n and len(r.hv)])
    seconds = sum(float(e.seconds) for r in rows for e in r.entries)
    solves = sum(r.n for r in rows)
    planned = sum(len(c.keys) for c in plan.cells if c.status is None)
    summary = {
        s: {m: _summary(data[s][m], data[s].get(BASELINE) if m != BASELINE else None) for m in data[s]}
        for s in _SETS
        if s in data
    }
    lines = [
        f"# {plan.artefact.title}",
        "",
        f"Produced by `momtsp reproduce runs`; cache in `{plan.cache.root}`. {RUNS} runs with independent seeds (run "
        f"r solves instance i with seed {RUN_SEED} r + i; run 0 is the tables' solve) on the first {INSTANCES} "
        f"instances of each set. HV: the mean over instances of the mean over runs; seed sd: the standard deviation "
        f"over the runs of one instance, averaged over the instances; instance sd: the standard deviation over the "
        f"instances of their mean over the runs. +/-/≈ against {BASELINE}: per instance the two-sided Wilcoxon "
        f"rank-sum test of the runs' HVs (HVs within a relative 1e-9 equal) at α = {ALPHA}, no correction "
        f"(PlatEMO's convention); counted over the instances (none below {MIN_RUNS} runs of each). The MOEAs at "
        "Table I's budget, CAMO-LS at its default; CAMO, CAMO-IA and MO-PARCO decode greedily and do not depend on "
        "the seed, so they are not here.",
        "",
        f"Solves: {solves} of {planned} planned; {seconds / 3600:.2f} CPU hours in all (one core per solve; the "
        "cpu of each solve in runs.json).",
        "",
    ]
    for s, methods in summary.items():
        lines += [
            f"## {s}",
            "",
            f"| method | instances | runs (fewest) | HV | seed sd | instance sd | vs {BASELINE} + / - / ≈ |",
            "|---|---|---|---|---|---|---|",
        ]
        for m, d in methods.items():
            c = d["counts"]
            verdict = (
                "baseline"
                if m == BASELINE
                else f"{c['+']} / {c['-']} / {c['≈']}" + (f" ({d['untested']} too few runs)" if d["untested"] else "")
            )
            lines.append(
                f"| {m} | {d['instances']} | {d['runs']} | {d['hv']:.4f} | {_sd(d['seed_sd'])} | {_sd(d['instance_sd'])} "
                f"| {verdict} |"
            )
        lines.append("")
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(["set", "method", "instance", "runs", "hv_mean", "hv_sd", "marker", "p", "hv_runs"])
    for s, methods in summary.items():
        for m, d in methods.items():
            for k, v in d["per_instance"].items():
                runs = v["runs"]
                sd = float(np.std(runs, ddof=1)) if len(runs) > 1 else math.nan
                writer.writerow(
                    [s, m, k, len(runs), f"{np.mean(runs):.10g}", f"{sd:.3g}", v.get("marker", ""), v.get("p", "")]
                    + [" ".join(f"{x:.10g}" for x in runs)]
                )
    record = {
        "artefact": "runs",
        "environment": environment(),
        "cpu_hours": seconds / 3600,
        "solves": solves,
        "planned": planned,
        "sets": summary,
        "solve_cpu": {f"{r.label} {r.set_name} {e.instance}": e.info.get("cpu") for r in rows for e in r.entries},
    }
    return [
        atomic_write_text(out / "runs.md", "\n".join(lines)),
        atomic_write_text(out / "runs.csv", text.getvalue()),
        atomic_write_text(out / "runs.json", json.dumps(record, indent=1, default=str)),
    ]


ARTEFACT = Artefact(
    "runs",
    f"Independent runs: {RUNS} seeds per instance, judged per instance (beyond the paper)",
    _SETS,
    tuple(  # run-major: an interrupted artefact has every method's first runs
        Method(_run_label(m.label, r), m.solver, m.overrides, first_seed=r * RUN_SEED)
        for r in range(RUNS)
        for m in _STOCHASTIC
    ),
    {_run_label(m.label, r): INSTANCES for m in _STOCHASTIC for r in range(RUNS)},
    write=write_runs,
)
