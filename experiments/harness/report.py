"""Turn a ``momtsp reproduce`` plan and its cache into the artefact's files: ``ARTEFACT.md``,
``.csv``, ``.tex`` (booktabs, laid out like the paper's table), ``.json`` (per instance, with the
full solver config, checkpoint sha256, git commit, package versions and CPU/GPU) and PNGs.

Columns: HV (mean normalized HV, the paper's reference points); Gap as the paper defines it (to
CAMO-IA, over the instances both rows measured); Gap to the best-known front (per instance the
non-dominated union of every front of that instance in the cache, any method or config, frozen:
:mod:`experiments.harness.fronts`; the exact front at N20A2 once the exact solver ran, or ``--fronts``'s); total and per-instance seconds;
instances measured. The paper's own numbers (``paper_numbers.csv``) stand beside ours.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np

from momtsp_env import TIE_RTOL, gap
from momtsp_env.atomic import atomic_write_text

from experiments.provenance import cpu_legend, cpu_letters, entry_cpu, environment, portable_config
from experiments.speed import normalised_seconds
from experiments.harness.comparison import TableStats, table_stats
from experiments.harness.paper_plot import paper_beside_ours
from experiments.harness.fronts import best_known, fronts_source, frozen_dir
from experiments.harness.scores import Printed, Row, collect, common_gap, paper_numbers
from experiments.harness.stats import ALPHA, MIN_BOOTSTRAP, MIN_PAIRED, RESAMPLES

__all__ = ["write_artefact", "table_rows", "plan_stats", "stats_section", "csv_text", "pm_cell"]


def _seconds_by_cpu(row: Row) -> dict[str, list[float]]:
    """``row``'s seconds per CPU model they were measured on."""
    out: dict[str, list[float]] = defaultdict(list)
    for e in row.entries:
        out[entry_cpu(e.info)].append(e.seconds)
    return dict(out)


def _fmt(value, spec: str, none: str = "") -> str:
    """``value`` in ``spec``; a number of the paper (:class:`~experiments.harness.scores.Printed`) as the paper prints it."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return none
    return str(value) if isinstance(value, Printed) else format(value, spec)


def _ref_cell(d: dict) -> str:
    """Seconds per instance on the reference machine, with the count timed with a speed index when not all were."""
    if "time_per_instance_ref_s" not in d:
        return ""
    partial = f" ({d['timed_with_index']})" if d["timed_with_index"] < d["instances"] else ""
    return f"{d['time_per_instance_ref_s']:.2f}{partial}"


def _time(seconds: float | None) -> str:
    """Seconds in the paper's units (s, m, h)."""
    if seconds is None or not math.isfinite(seconds):
        return ""
    if seconds < 60:
        return f"{seconds:.2f}s"
    if seconds < 3600:
        return f"{seconds / 60:.2f}m"
    return f"{seconds / 3600:.2f}h"


def plan_stats(plan, rows: list[Row]) -> TableStats:
    """The statistics of ``plan``'s rows (:mod:`experiments.harness.comparison`): each row tested against what
    its artefact names, ranked over the rows that solved every instance of the artefact's baseline."""
    art = plan.artefact
    bests = {set_name: best_known(plan.cache, set_name) for set_name in dict.fromkeys(r.set_name for r in rows)}
    return table_stats(rows, bests, art.baselines_of, art.baseline)


def table_rows(plan, rows: list[Row], reference: dict | None, stats: TableStats | None = None) -> list[dict]:
    """Aggregated dicts (one per row) with ours and the paper's numbers, and the statistics of each row
    (``stats``, computed here when not given)."""
    paper = paper_numbers()
    art = plan.artefact.name
    base_label = plan.artefact.baseline
    by_set: dict[str, dict[str, Row]] = defaultdict(dict)
    for row in rows:
        by_set[row.set_name][row.label] = row
    stats = plan_stats(plan, rows) if stats is None else stats
    out = []
    method_of = {c.method.label: c.method for c in plan.cells}
    for row in rows:
        method = method_of[row.label]
        d = {"method": row.label, "set": row.set_name, "status": row.status, "instances": row.n, "planned": row.planned}
        if row.n:
            d["hv"] = float(np.mean(row.hv)) if len(row.hv) else None
            d["gap_to_" + base_label.lower()] = common_gap(row, by_set[row.set_name].get(base_label))
            row_stats = stats.rows.get((row.label, row.set_name))
            if row_stats is not None:
                d["gap_to_best"] = row_stats.gap_best.mean if row_stats.gap_best is not None else None
                d.update(row_stats.fields())
            if reference and row.set_name in reference and len(row.hv):
                exact = reference[row.set_name]
                idx = [int(name.split("#")[1]) for name in row.names]
                if max(idx) < len(exact):
                    d["gap_to_exact"] = gap(float(np.mean(row.hv)), float(np.mean(exact[idx])))
            d["time_total_s"] = float(row.seconds.sum())
            d["time_per_instance_s"] = float(row.seconds.mean())
            ref = [
                r for s, e in zip(row.seconds, row.entries) if (r := normalised_seconds(float(s), e.info)) is not None
            ]
            if ref:  # seconds on the reference machine (experiments.speed), over the entries timed with an index
                d["time_per_instance_ref_s"] = float(np.mean(ref))
                d["timed_with_index"] = len(ref)
            by_cpu = _seconds_by_cpu(row)
            d["cpu"] = {model: len(sec) for model, sec in by_cpu.items()}
            if len(by_cpu) > 1:
                d["time_per_instance_s_by_cpu"] = {model: float(np.mean(sec)) for model, sec in by_cpu.items()}
        if method.paper:
            for metric in ("hv", "gap_pct", "time_s"):
                value = paper.get((art, method.paper, row.set_name, metric))
                if value is not None:
                    d[f"paper_{metric}"] = value
        out.append(d)
    return out


def pm_cell(d: dict, key: str, spec: str) -> str:
    """``mean ± std`` of ``d[key]`` (the mean alone where there is no spread)."""
    mean, std = d.get(key), d.get(f"{key}_std")
    if mean is None or not math.isfinite(mean):
        return ""
    if std is None or not math.isfinite(std):
        return format(mean, spec)
    return f"{format(mean, spec)} ± {format(std, spec)}"


def _ci(d: dict, key: str, spec: str) -> str:
    low, high = d.get(f"{key}_ci_low"), d.get(f"{key}_ci_high")
    if low is None or not math.isfinite(low):
        return ""
    return f"[{format(low, spec)}, {format(high, spec)}]"


#: what the statistics tables say under their header
STATS_LEGEND = (
    f"Paired on the instances both rows solved; two HVs within a relative {TIE_RTOL:g} of each other are equal "
    f"(the fronts' tie rule): a tie. Δ = the mean paired difference of HV (row - baseline) and its 95 % interval; "
    f"W/T/L = the instances the row wins / ties / loses; p = the two-sided Wilcoxon signed-rank test's (ties "
    f"dropped), Holm-corrected within its family: the tests against one baseline on one set (the same family in "
    f"`momtsp compare`); + / - / ≈: the row's HV higher / lower / no difference shown at α = {ALPHA}; fewer than "
    f"{MIN_PAIRED} pairs: too few for a test (no marker, no rank). CI: 95 % interval of the mean (HV: a bootstrap "
    f"of {RESAMPLES:,} resamples from {MIN_BOOTSTRAP} instances on, Student's t below) or of the Gap (Gap best: "
    f"a bootstrap, none below {MIN_BOOTSTRAP} instances). "
    f"IGD+ and ε+: to the best-known front, objectives divided by the reference point (mean ± std). Rank: the "
    f"average rank by HV (1 = best) over the ranked rows' common instances."
)


def stats_section(
    table: list[dict],
    stats: TableStats,
    set_name: str,
    rank_base: str | None,
    baselines_of: Callable[[str], tuple[str, ...]],
) -> list[str]:
    """The statistics table of one set's rows ``table`` (markdown lines): a column per position in
    ``baselines_of(label)``, headed by the baseline where every row has the same one there (else each cell
    names its own)."""
    measured = [d for d in table if not d["status"] and d["instances"]]
    per_row = {d["method"]: baselines_of(d["method"]) for d in measured}
    width = max((len(b) for b in per_row.values()), default=0)
    heads = []
    for k in range(width):
        names = {b[k] for b in per_row.values() if len(b) > k}
        heads.append(f"vs {next(iter(names))}" if len(names) == 1 else "vs its baseline")
    lines = [
        f"Statistics of {set_name} (how they are made: under the title)",
        "",
        "| method | HV 95 % CI | Gap best 95 % CI | IGD+ | ε+ | " + " | ".join(heads) + " | rank |",
        "|---|---|---|---|---|" + "---|" * width + "---|",
    ]
    for d in measured:
        row = stats.rows.get((d["method"], set_name))
        cells = []
        for k in range(width):
            bases = per_row[d["method"]]
            base = bases[k] if len(bases) > k else None
            text = (
                "baseline"
                if base == d["method"]
                else row.tests[base].cell()
                if row is not None and base in row.tests
                else ""
            )
            cells.append(f"{base}: {text}" if text and heads[k] == "vs its baseline" and text != "baseline" else text)
        lines.append(
            f"| {_label(d)} | {_ci(d, 'hv', '.4f')} | {_ci(d, 'gap_to_best', '.3f')} | {pm_cell(d, 'igd_plus', '.4f')} | "
            f"{pm_cell(d, 'eps_additive', '.4f')} | " + " | ".join(cells) + f" | {_fmt(d.get('rank'), '.2f')} |"
        )
    rank = stats.rankings.get(set_name)
    if rank is not None and rank.methods:
        friedman = rank.summary()
        left = stats.unranked.get(set_name) or []
        lines += [
            "",
            f"Ranks over {len(rank.methods)} rows on the {rank.n} instances all of them solved"
            + (f" (those of {rank_base})" if rank_base else "")
            + f": {friedman}."
            + (f" Not ranked (they lack some of those instances): {', '.join(left)}." if left else ""),
        ]
    return lines + [""]


def fronts_line(store, sets: list[str]) -> str:
    """Which best-known fronts the statistics of ``sets`` were measured against (markdown)."""
    sources = {s: fronts_source(store, s) for s in sets}
    frozen = [f"{s} (sha256 {v['sha256'][:12]}, {v['date']})" for s, v in sources.items() if v["frozen"]]
    loose = [s for s, v in sources.items() if not v["frozen"]]
    text = (
        "Best-known fronts (Gap best, IGD+, ε+): per instance the non-dominated union of every front of it in the "
        "store (values within a relative 1e-9 equal, kept once)"
    )
    if frozen:
        text += f", frozen in `{frozen_dir(store)}/`: " + ", ".join(frozen) + " (`momtsp fronts` rebuilds them)"
    if loose:
        text += f"; not frozen, the store's union as it is now: {', '.join(loose)}"
    return text + "."


def _label(d: dict) -> str:
    """A row's name, marked † where it is shown on its own instances (it lacks some of the common ones)."""
    return d["method"] + (" †" if d.get("on_common_instances") is False else "")


def common_lines(table: list[dict], stats: TableStats, set_name: str, base: str | None) -> list[str]:
    """What the rows of one set are compared on (markdown lines): the common instances (those of ``base``'s row;
    None: those every row solved), the † rows, and the own numbers of the rows measured on more instances than
    the common ones."""
    rank = stats.rankings.get(set_name)
    n = next((len(r.names) for (label, s), r in stats.rows.items() if s == set_name and r.common), 0)
    whose = (
        "every row solved"
        if base is None or rank is None or base not in rank.methods
        else f"{base}'s row solved, and every ranked row"
    )
    lines = [f"HV, Gap best, IGD+, ε+ and ranks compare the rows on the {n} instances {whose}."]
    apart = [d for d in table if d.get("on_common_instances") is False]
    if apart:
        lines[0] += (
            " † lacks some of them: its numbers are on its own instances (n column), not compared with the others "
            "and not ranked."
        )
    more = [d for d in table if "own n" in d]
    if more:
        lines += [
            "",
            "Rows measured on more instances than the common ones, on all of theirs (not compared):",
            "",
            "| method | n | HV | Gap best % |",
            "|---|---|---|---|",
        ]
        lines += [
            f"| {d['method']} | {d['own n']} | {pm_cell(d, 'own hv', '.4f')} | {pm_cell(d, 'own gap_to_best', '.3f')} |"
            for d in more
        ]
    return lines + [""]


def _unmeasured_lines(unmeasured: dict[str, list[str]], why: str) -> list[str]:
    """One paragraph naming the planned rows that have no solve (per set), and why (the artefact's word)."""
    by_rows: dict[tuple[str, ...], list[str]] = {}  # the sets that lack the same rows, together
    for set_name, labels in unmeasured.items():
        if labels:
            by_rows.setdefault(tuple(labels), []).append(set_name)
    if not by_rows:
        return []
    groups = "; ".join(
        f"on {', '.join(sets)}: {', '.join(f'`{label}`' for label in labels)}" for labels, sets in by_rows.items()
    )
    return [
        f"Planned, not measured yet (no solve in the cache; `momtsp reproduce` solves them), so not in the tables, "
        f"{groups}." + (f" {why}" if why else ""),
        "",
    ]


def _markdown_tables(plan, table: list[dict], wall_s: float, stats: TableStats) -> str:
    art = plan.artefact
    base = art.baseline.lower()
    lines = [
        f"# {art.title}",
        "",
        f"Produced by `momtsp reproduce {art.name}`; cache in `{plan.cache.root}`. Our numbers: this project's "
        f"solvers on this project's instance sets; the paper's: its own instances on an A100 GPU + EPYC 7742 CPU. "
        f"Gap = the paper's (to {base.upper()}, over the instances both measured); Gap best = to the best-known "
        f"front (every cached front of that instance; the exact front at N20A2 once `exact` ran). Time total "
        f"= the sum over the instances measured (the paper's unit, over 100 instances), one core per solve, on the "
        f"CPU of the cpu column (its letters are named below the tables; each instance's CPU is in "
        f"`{art.name}.json`); s/inst ref = the same seconds on the reference machine of `experiments/speed.py` (each "
        f"solve's seconds times the speed index its worker measured; blank for solves made before the index, "
        f"the count in brackets where only some have one); n = instances measured / planned (the planned counts, each artefact's module in `experiments/artefacts/`, keep "
        f"each method's row within about an hour of one core of this machine: 100 per set for the cheap methods, "
        f"fewer for the others). HV and Gap best: mean ± standard deviation over the instances measured.",
        "",
        f"Statistics: {STATS_LEGEND}",
        "",
        fronts_line(plan.cache, [s for s in art.sets if any(d["set"] == s and d["instances"] for d in table)]),
        "",
    ]
    letter = cpu_letters(m for d in table for m in d.get("cpu", {}))

    def cpu_cell(counts: dict[str, int]) -> str:
        if len(counts) == 1:
            return letter[next(iter(counts))]
        return " + ".join(f"{letter[m]} {k}" for m, k in counts.items())

    unmeasured: dict[str, list[str]] = {}  # per set: the planned rows with no solve (listed once, not as rows)
    for set_name in art.sets:
        rows = [d for d in table if d["set"] == set_name]
        unmeasured[set_name] = [d["method"] for d in rows if not d["status"] and not d["instances"]]
        rows = [d for d in rows if d["status"] or d["instances"]]
        if not rows:
            continue
        lines += [
            f"## {set_name}",
            "",
            "| method | HV | Gap % | Gap best % | time total | s/inst | s/inst ref | n | cpu | paper HV | paper Gap % | paper time |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for d in rows:
            if d["status"]:
                lines.append(
                    f"| {d['method']} | {d['status']} | | | | | | 0 | | {_fmt(d.get('paper_hv'), '.3f')} | "
                    f"{_fmt(d.get('paper_gap_pct'), '.2f')} | {_time(d.get('paper_time_s'))} |"
                )
                continue
            g = d.get(f"gap_to_{base}")
            lines.append(
                f"| {_label(d)} | {pm_cell(d, 'hv', '.4f')} | {_fmt(g, '.2f')} | {pm_cell(d, 'gap_to_best', '.3f')} | "
                f"{_time(d.get('time_total_s'))} | {_fmt(d.get('time_per_instance_s'), '.2f')} | {_ref_cell(d)} | "
                f"{d['instances']}/{d['planned']} | "
                f"{cpu_cell(d.get('cpu', {}))} | {_fmt(d.get('paper_hv'), '.3f')} | {_fmt(d.get('paper_gap_pct'), '.2f')} | {_time(d.get('paper_time_s'))} |"
            )
        lines.append("")
        lines += common_lines(rows, stats, set_name, art.baseline)
        lines += stats_section(rows, stats, set_name, art.baseline, art.baselines_of)
    lines += _unmeasured_lines(unmeasured, art.unmeasured)
    if letter:
        lines += [cpu_legend(letter), ""]
    mixed = [d for d in table if "time_per_instance_s_by_cpu" in d]
    if mixed:
        lines += [
            "## Rows timed on more than one CPU",
            "",
            "Their s/inst above averages over the CPUs; here per CPU (the instances differ between CPUs).",
            "",
            "| method | set | s/inst per CPU |",
            "|---|---|---|",
        ]
        lines += [
            f"| {d['method']} | {d['set']} | "
            + ", ".join(f"{letter[m]} {sec:.2f} ({d['cpu'][m]})" for m, sec in d["time_per_instance_s_by_cpu"].items())
            + " |"
            for d in mixed
        ]
        lines.append("")
    lines.append(f"Wall time of the run that wrote this file: {wall_s:.0f} s (0 when everything came from the cache).")
    return "\n".join(lines) + "\n"


def _tex_marker(d: dict, bases: tuple[str, ...]) -> str:
    """The row's test markers against its baselines as a superscript (``$^{+\\approx}$``), "" where none was made."""
    marks = ["=" if b == d["method"] else d.get(f"vs {b}: marker") or "" for b in bases]
    if not any(m in "+-≈" and m for m in marks):
        return ""
    return "$^{" + "".join({"+": "+", "-": "-", "≈": r"\approx", "=": r"\cdot"}.get(m, r"\circ") for m in marks) + "}$"


def _tex(plan, table: list[dict]) -> str:
    """booktabs table in the paper's layout: methods x (HV, Gap, Time) per set; the paper's rows below."""
    art = plan.artefact
    sets = [s for s in art.sets if any(d["set"] == s for d in table)]
    base = art.baseline.lower()
    labels = list(dict.fromkeys(d["method"] for d in table))
    cell = {(d["method"], d["set"]): d for d in table}
    cols = "l " + " ".join("ccc" for _ in sets)
    lines = [
        r"\begin{tabular}{" + cols + "}",
        r"\toprule",
        r"\multirow{2}{*}{Method} & " + " & ".join(rf"\multicolumn{{3}}{{c}}{{{s}}}" for s in sets) + r" \\",
        " ".join(rf"\cmidrule(lr){{{2 + 3 * i}-{4 + 3 * i}}}" for i in range(len(sets))),
        " & " + " & ".join(r"HV$\uparrow$ & Gap & Time" for _ in sets) + r" \\",
        r"\midrule",
    ]

    def esc(text: str) -> str:
        return text.replace("%", r"\%").replace("_", r"\_").replace("&", r"\&")

    for label in labels:
        parts = []
        for s in sets:
            d = cell.get((label, s))
            if d is None or d["status"] or not d["instances"]:
                parts += ["--", "--", "--"]
            else:
                parts += [
                    _fmt(d.get("hv"), ".3f", "--") + _tex_marker(d, art.baselines_of(label)),
                    _fmt(d.get(f"gap_to_{base}"), ".2f", "--") + r"\%",
                    _time(d.get("time_total_s")),
                ]
        lines.append(esc(label) + " & " + " & ".join(parts) + r" \\")
    paper_rows = [label for label in labels if any("paper_hv" in cell.get((label, s), {}) for s in sets)]
    if paper_rows:
        lines += [
            r"\midrule",
            rf"\multicolumn{{{1 + 3 * len(sets)}}}{{l}}{{\emph{{The paper (its instances, A100 GPU)}}}} \\",
        ]
        for label in paper_rows:
            parts = []
            for s in sets:
                d = cell.get((label, s), {})
                parts += [
                    _fmt(d.get("paper_hv"), ".3f", "--"),
                    _fmt(d.get("paper_gap_pct"), ".2f", "--") + r"\%",
                    _time(d.get("paper_time_s")) or "--",
                ]
            lines.append(esc(label) + " & " + " & ".join(parts) + r" \\")
    lines += [
        r"\bottomrule",
        r"\end{tabular}",
        "% superscripts: the paired Wilcoxon test of HV against "
        + " and ".join(dict.fromkeys(b for label in labels for b in art.baselines_of(label)))
        + f" (Holm within each set and baseline, alpha = {ALPHA}): "
        f"+ higher, - lower, \\approx no difference shown, \\cdot the baseline itself, \\circ fewer than {MIN_PAIRED} pairs (no test)",
    ]
    return "\n".join(lines) + "\n"


def csv_text(table: list[dict]) -> str:
    """``table`` (dicts) as csv text; a dict value as ``key: value; ...``."""
    keys = list(dict.fromkeys(k for d in table for k in d))
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=keys)
    writer.writeheader()
    writer.writerows(
        {
            k: "; ".join(f"{m}: {v}" for m, v in value.items()) if isinstance(value, dict) else value
            for k, value in d.items()
        }
        for d in table
    )
    return text.getvalue()


def rankings_json(stats: TableStats) -> dict:
    """Per set: the ranked rows, their common instances, average ranks, Friedman's and Iman-Davenport's statistics
    and p-values, Holm's post-hoc p-values against the control, the Nemenyi p-values (rows x rows) and the rows
    left out."""
    return {
        s: {
            "methods": r.methods,
            "instances": r.n,
            "ranks": r.ranks,
            "friedman_statistic": r.statistic,
            "friedman_p": r.p,
            "iman_davenport_f": r.iman_davenport,
            "iman_davenport_p": r.iman_davenport_p,
            "control": r.control,
            "holm_vs_control_p": r.holm_vs_control,
            "nemenyi_p": None if r.nemenyi is None else r.nemenyi.tolist(),
            "not_ranked": stats.unranked.get(s, []),
        }
        for s, r in stats.rankings.items()
    }


def _json(plan, rows: list[Row], table: list[dict], wall_s: float, stats: TableStats) -> str:
    cells = {(c.method.label, c.set_name): c for c in plan.cells}
    per_instance = []
    for row in rows:
        c = cells[(row.label, row.set_name)]
        for i, e in enumerate(row.entries):
            item = {
                "method": row.label,
                "set": row.set_name,
                "instance": e.instance,
                "seed": e.seed,
                "seconds": e.seconds,
                "front_size": int(len(e.points)),
                "hv": float(row.hv[i]) if len(row.hv) else None,
                "solver": c.meta["solver"],
                "config": portable_config(c.meta["config"]),
                "checkpoint_sha256": c.meta["checkpoint_sha256"],
            }
            item.update({k: e.info[k] for k in ("git_commit", "host", "cpu", "gpu") if k in e.info})
            per_instance.append(item)
    data = {
        "artefact": plan.artefact.name,
        "title": plan.artefact.title,
        "environment": environment(),
        "wall_s": wall_s,
        "rows": table,
        "rankings": rankings_json(stats),
        "reference_fronts": {s: fronts_source(plan.cache, s) for s in dict.fromkeys(r.set_name for r in rows)},
        "instances": per_instance,
    }
    return json.dumps(data, indent=1, default=str)


def _delta_pictures(plan, rows: list[Row]) -> tuple[list[Path], str]:
    """Per set with the baseline's row: the paired HV differences of every row against it (boxes), and their
    markdown section."""
    from experiments.harness.comparison import samples
    from experiments.harness.stat_plots import delta_boxes
    from experiments.options import file_part

    art = plan.artefact
    files, lines = [], ["", f"## Paired HV differences against {art.baseline}", ""]
    for set_name in art.sets:
        hv = samples([r for r in rows if r.set_name == set_name])
        if art.baseline in hv and len(hv) > 1:
            path = plan.out / f"{art.name}_delta_{file_part(set_name)}.png"
            files.append(delta_boxes(hv, art.baseline, path, f"{art.origin or art.title}, {set_name}"))
            lines.append(f"![{set_name}]({path.name})")
    return files, "\n".join(lines) + "\n" if files else ""


def write_artefact(plan, *, reference: dict | None = None, wall_s: float = 0.0) -> list[Path]:
    """Write the artefact's files into the plan's output folder (its own ``write``, else the standard
    md/csv/tex/json tables and what its ``section`` adds); returns their paths."""
    art = plan.artefact
    out = plan.out
    rows = collect(plan)
    if art.write is not None:
        return art.write(plan, rows, out)
    stats = plan_stats(plan, rows)
    table = table_rows(plan, rows, reference, stats)
    markdown = _markdown_tables(plan, table, wall_s, stats)
    extra: list[Path] = []
    if art.section is not None:
        extra, section = art.section(plan, rows, table, out)
        markdown += section
    picture = paper_beside_ours(
        table,
        out / f"{art.name}_paper.png",
        f"{art.origin or art.title}: the paper's HV (its own instances) beside ours",
    )
    if picture is not None:
        extra.append(picture)
        markdown += f"\n## The paper beside ours\n\n![the paper's HV beside ours]({picture.name})\n"
    if art.deltas:
        boxes, text = _delta_pictures(plan, rows)
        extra += boxes
        markdown += text
    return [
        atomic_write_text(out / f"{art.name}.md", markdown),
        atomic_write_text(out / f"{art.name}.csv", csv_text(table)),
        atomic_write_text(out / f"{art.name}.tex", _tex(plan, table)),
        atomic_write_text(out / f"{art.name}.json", _json(plan, rows, table, wall_s, stats)),
        *extra,
    ]
