"""The pictures of the comparison (``momtsp reproduce stats``; beyond the paper): per Table I set a
critical-difference diagram and performance profiles of every row, critical-difference diagrams under each of
scaling's equal wall-clock limits, and EAF difference plots of the pairs a reader asks about. Every number
comes from the cache the tables were written from (no solve is repeated where they are cached); the tables'
own statistics are in their files.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from momtsp_env import REFERENCE_POINTS, normalized_hv

from momtsp_env.atomic import atomic_write_text

from experiments.artefacts.methods import TABLE1_COUNTS, TABLE_METHODS, table_versus
from experiments.artefacts.scaling import SCALING_COUNTS, SCALING_LIMITS, SCALING_METHODS, SCALING_SETS
from experiments.harness.comparison import ranked_rows, samples
from experiments.harness.fronts import best_known
from experiments.harness.scores import Row
from experiments.harness.spec import Artefact
from experiments.harness.stat_plots import cd_diagram, eaf_difference, performance_profile
from experiments.options import file_part
from experiments.harness.stats import MIN_PAIRED, common_names, ranking

__all__ = ["ARTEFACT", "EAF_PAIRS", "write_stats"]

TABLE1_SETS = ("N20A2", "N50A3", "N100A4")
#: the rows of scaling's equal-time limits, ranked per limit over every (set, instance) they share
_LIMIT_ROWS = tuple(m for m in SCALING_METHODS if " @ " in m.label)
#: (row A, row B, the sets to draw): where in objective space one attains more often than the other
EAF_PAIRS = (
    ("CAMO", "NSGA-II", TABLE1_SETS),
    ("MO-PARCO", "CAMO", TABLE1_SETS),
    ("CAMO-LS @ 1 s", "NSGA-II @ 1 s", SCALING_SETS),
)
METHODS = (
    tuple(m if m.sets is not None else dataclasses.replace(m, sets=TABLE1_SETS) for m in TABLE_METHODS) + _LIMIT_ROWS
)
COUNTS = {
    **{m.label: TABLE1_COUNTS.get(m.label, 100) for m in TABLE_METHODS},
    **{m.label: SCALING_COUNTS[m.label] for m in _LIMIT_ROWS},
}


def _limit_rankings(rows: list[Row], limit: float) -> list:
    """The rankings of scaling's rows under ``limit`` over the (set, instance) pairs they share: every row's,
    and, where some rows measured more instances, those rows' alone on their larger common set."""
    pooled: dict[str, dict[str, float]] = {}
    for r in rows:
        if r.label.endswith(f" @ {limit:g} s") and not r.status and r.n:
            family = r.label.split(" @ ")[0]
            pooled.setdefault(family, {}).update(
                {f"{r.set_name}#{name}": hv for name, hv in zip(r.names, r.hv.tolist())}
            )
    if not pooled:
        return []
    out = [ranking(pooled)]
    most = max(len(v) for v in pooled.values())
    larger = {m: v for m, v in pooled.items() if len(v) == most}
    if len(larger) < len(pooled) and len(larger) >= 2:
        out.append(ranking(larger))
    return out


def _eaf_pair(plan, rows: list[Row], a: str, b: str, set_name: str, out: Path) -> tuple[Path | None, int]:
    """The EAF difference plot of rows ``a`` and ``b`` on the instances of ``set_name`` both solved."""
    by = {r.label: r for r in rows if r.set_name == set_name and not r.status and r.n}
    if a not in by or b not in by:
        return None, 0
    fa = {e.instance: e.points for e in by[a].entries}
    fb = {e.instance: e.points for e in by[b].entries}
    names = [k for k in fa if k in fb]
    if len(names) < 2:
        return None, len(names)
    path = out / f"stats_eaf_{file_part(a).lower()}_vs_{file_part(b).lower()}_{set_name.lower()}.png"
    return eaf_difference(
        [fa[k] for k in names],
        [fb[k] for k in names],
        REFERENCE_POINTS[set_name],
        (a, b),
        path,
        f"{a} vs {b}, {set_name}",
    ), len(names)


def write_stats(plan, rows: list[Row], out: Path) -> list[Path]:
    """``stats.md`` and its pictures (see the module's docstring)."""
    files: list[Path] = []
    lines = [
        f"# {plan.artefact.title}",
        "",
        f"Produced by `momtsp reproduce stats` from the cache in `{plan.cache.root}`. Ranks: by per-instance HV (1 = "
        f"best, ties averaged) over the rows that solved every instance of CAMO-IA's row (Table I) or over the (set, "
        f"instance) pairs the rows of a limit share (scaling: every row's, then the rows with the most instances "
        f"alone, on theirs); Friedman's test over them, Nemenyi's post-hoc test for the bars of the "
        f"CD diagrams (α = 0.05, none drawn below {MIN_PAIRED} instances). Performance profiles: per instance a "
        f"row's cost is the best-known HV over its HV, its ratio that cost over the best row's; the curve is the "
        f"share of instances within τ. EAF differences: the instances of a set as runs, objectives divided by the "
        f"set's reference point (the space of the HV).",
        "",
    ]
    for s in TABLE1_SETS:
        set_rows = [r for r in rows if r.set_name == s and r.label in {m.label for m in TABLE_METHODS}]
        ranked, _ = ranked_rows(set_rows, "CAMO-IA")
        keep = samples(ranked)
        rank = ranking(keep)
        lines += [f"## {s}", ""]
        if rank.nemenyi is not None:
            files.append(cd_diagram(rank, out / f"stats_cd_{s.lower()}.png", f"Table I, {s}"))
            lines += [
                f"Friedman over {len(rank.methods)} rows on {rank.n} instances: p = {rank.p:.2g}. "
                f"Best average ranks: "
                + ", ".join(f"{m} {r:.2f}" for m, r in sorted(rank.ranks.items(), key=lambda t: t[1])[:4])
                + ".",
                "",
                f"![CD {s}]({files[-1].name})",
                "",
            ]
        best = best_known(plan.cache, s)
        names = [k for k in common_names(list(keep.values())) if k in best]
        if keep and names:
            best_hv = {k: normalized_hv(best[k], REFERENCE_POINTS[s]) for k in names}
            files.append(performance_profile(keep, best_hv, out / f"stats_profile_{s.lower()}.png", f"Table I, {s}"))
            lines += [f"![profiles {s}]({files[-1].name})", ""]
    lines += [
        "## Equal wall-clock limits (scaling)",
        "",
        "| limit | rows | (set, instance) pairs | Friedman p | average ranks |",
        "|---|---|---|---|---|",
    ]
    for limit in SCALING_LIMITS:
        for k, rank in enumerate(_limit_rankings(rows, limit)):
            order = ", ".join(f"{m} {r:.2f}" for m, r in sorted(rank.ranks.items(), key=lambda t: t[1]))
            lines.append(
                f"| {limit:g} s | {len(rank.methods)} | {rank.n} | {'' if rank.p is None else f'{rank.p:.2g}'} | "
                f"{order} |"
            )
            if rank.nemenyi is not None:
                name = f"stats_cd_limit_{limit:g}s" + ("" if k == 0 else "_most")
                files.append(cd_diagram(rank, out / f"{name}.png", f"Scaling at {limit:g} s per instance"))
    lines += [""] + [f"![CD {p.stem}]({p.name})" for p in files if p.stem.startswith("stats_cd_limit")] + [""]
    lines += ["## EAF differences", "", "| pair | set | instances | plot |", "|---|---|---|---|"]
    for a, b, sets in EAF_PAIRS:
        for s in sets:
            path, n = _eaf_pair(plan, rows, a, b, s, out)
            if path is not None:
                files.append(path)
                lines.append(f"| {a} vs {b} | {s} | {n} | ![eaf]({path.name}) |")
    lines.append("")
    return [atomic_write_text(out / "stats.md", "\n".join(lines)), *files]


ARTEFACT = Artefact(
    "stats",
    "The comparison's pictures: critical differences, performance profiles, EAF differences",
    SCALING_SETS,
    METHODS,
    COUNTS,
    "",
    versus=table_versus,
    write=write_stats,
)
