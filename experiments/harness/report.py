"""Turn a ``momtsp reproduce`` plan and its cache into the artefact's files: ``ARTEFACT.md``,
``.csv``, ``.tex`` (booktabs, laid out like the paper's table), ``.json`` (per instance, with the
full solver config, checkpoint sha256, git commit, package versions and CPU/GPU) and PNGs.

Columns: HV (mean normalized HV, the paper's reference points); Gap as the paper defines it (to
CAMO-IA, over the instances both rows measured); Gap to the best-known front (per instance the
non-dominated union of every front of that instance in the cache, any method or config: the exact
front at N20A2 once the exact solver ran, or ``--fronts``'s); total and per-instance seconds;
instances measured. The paper's own numbers (``paper_numbers.csv``) stand beside ours.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from momtsp_env import gap
from momtsp_env.atomic import atomic_write_text

from experiments.provenance import cpu_legend, cpu_letters, entry_cpu, environment, portable_config
from experiments.speed import normalised_seconds
from experiments.harness.scores import Printed, Row, best_gap, best_known, collect, common_gap, paper_numbers

__all__ = ["write_artefact", "table_rows"]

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


def table_rows(plan, rows: list[Row], reference: dict | None) -> list[dict]:
    """Aggregated dicts (one per row) with ours and the paper's numbers."""
    paper = paper_numbers()
    art = plan.artefact.name
    base_label = plan.artefact.baseline
    by_set: dict[str, dict[str, Row]] = defaultdict(dict)
    for row in rows:
        by_set[row.set_name][row.label] = row
    bests = {set_name: best_known(plan.cache, set_name) for set_name in by_set}
    out = []
    method_of = {c.method.label: c.method for c in plan.cells}
    for row in rows:
        method = method_of[row.label]
        d = {"method": row.label, "set": row.set_name, "status": row.status, "instances": row.n, "planned": row.planned}
        if row.n:
            d["hv"] = float(np.mean(row.hv)) if len(row.hv) else None
            d["gap_to_" + base_label.lower()] = common_gap(row, by_set[row.set_name].get(base_label))
            d["gap_to_best"] = best_gap(row, bests[row.set_name])
            if reference and row.set_name in reference and len(row.hv):
                exact = reference[row.set_name]
                idx = [int(name.split("#")[1]) for name in row.names]
                if max(idx) < len(exact):
                    d["gap_to_exact"] = gap(float(np.mean(row.hv)), float(np.mean(exact[idx])))
            d["time_total_s"] = float(row.seconds.sum())
            d["time_per_instance_s"] = float(row.seconds.mean())
            ref = [r for s, e in zip(row.seconds, row.entries) if (r := normalised_seconds(float(s), e.info)) is not None]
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


def _markdown_tables(plan, table: list[dict], wall_s: float) -> str:
    art = plan.artefact
    base = art.baseline.lower()
    lines = [f"# {art.title}", "",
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
             f"fewer for the others).", ""]
    letter = cpu_letters(m for d in table for m in d.get("cpu", {}))

    def cpu_cell(counts: dict[str, int]) -> str:
        if len(counts) == 1:
            return letter[next(iter(counts))]
        return " + ".join(f"{letter[m]} {k}" for m, k in counts.items())

    for set_name in art.sets:
        rows = [d for d in table if d["set"] == set_name]
        if not rows:
            continue
        lines += [f"## {set_name}", "",
                  "| method | HV | Gap % | Gap best % | time total | s/inst | s/inst ref | n | cpu | paper HV | paper Gap % | paper time |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for d in rows:
            if d["status"]:
                lines.append(f"| {d['method']} | {d['status']} | | | | | | 0 | | {_fmt(d.get('paper_hv'), '.3f')} | "
                             f"{_fmt(d.get('paper_gap_pct'), '.2f')} | {_time(d.get('paper_time_s'))} |")
                continue
            g = d.get(f"gap_to_{base}")
            lines.append(
                f"| {d['method']} | {_fmt(d.get('hv'), '.4f', 'not run')} | {_fmt(g, '.2f')} | {_fmt(d.get('gap_to_best'), '.3f')} | "
                f"{_time(d.get('time_total_s'))} | {_fmt(d.get('time_per_instance_s'), '.2f')} | {_ref_cell(d)} | "
                f"{d['instances']}/{d['planned']} | "
                f"{cpu_cell(d.get('cpu', {}))} | {_fmt(d.get('paper_hv'), '.3f')} | {_fmt(d.get('paper_gap_pct'), '.2f')} | {_time(d.get('paper_time_s'))} |")
        lines.append("")
    if letter:
        lines += [cpu_legend(letter), ""]
    mixed = [d for d in table if "time_per_instance_s_by_cpu" in d]
    if mixed:
        lines += ["## Rows timed on more than one CPU", "",
                  "Their s/inst above averages over the CPUs; here per CPU (the instances differ between CPUs).", "",
                  "| method | set | s/inst per CPU |", "|---|---|---|"]
        lines += [f"| {d['method']} | {d['set']} | "
                  + ", ".join(f"{letter[m]} {sec:.2f} ({d['cpu'][m]})" for m, sec in d["time_per_instance_s_by_cpu"].items())
                  + " |" for d in mixed]
        lines.append("")
    lines.append(f"Wall time of the run that wrote this file: {wall_s:.0f} s (0 when everything came from the cache).")
    return "\n".join(lines) + "\n"


def _tex(plan, table: list[dict]) -> str:
    """booktabs table in the paper's layout: methods x (HV, Gap, Time) per set; the paper's rows below."""
    art = plan.artefact
    sets = [s for s in art.sets if any(d["set"] == s for d in table)]
    base = art.baseline.lower()
    labels = list(dict.fromkeys(d["method"] for d in table))
    cell = {(d["method"], d["set"]): d for d in table}
    cols = "l " + " ".join("ccc" for _ in sets)
    lines = [r"\begin{tabular}{" + cols + "}", r"\toprule",
             r"\multirow{2}{*}{Method} & " + " & ".join(rf"\multicolumn{{3}}{{c}}{{{s}}}" for s in sets) + r" \\",
             " ".join(rf"\cmidrule(lr){{{2 + 3 * i}-{4 + 3 * i}}}" for i in range(len(sets))),
             " & " + " & ".join(r"HV$\uparrow$ & Gap & Time" for _ in sets) + r" \\", r"\midrule"]

    def esc(text: str) -> str:
        return text.replace("%", r"\%").replace("_", r"\_").replace("&", r"\&")

    for label in labels:
        parts = []
        for s in sets:
            d = cell.get((label, s))
            if d is None or d["status"] or not d["instances"]:
                parts += ["--", "--", "--"]
            else:
                parts += [_fmt(d.get("hv"), ".3f", "--"), _fmt(d.get(f"gap_to_{base}"), ".2f", "--") + r"\%", _time(d.get("time_total_s"))]
        lines.append(esc(label) + " & " + " & ".join(parts) + r" \\")
    paper_rows = [label for label in labels if any("paper_hv" in cell.get((label, s), {}) for s in sets)]
    if paper_rows:
        lines += [r"\midrule", rf"\multicolumn{{{1 + 3 * len(sets)}}}{{l}}{{\emph{{The paper (its instances, A100 GPU)}}}} \\"]
        for label in paper_rows:
            parts = []
            for s in sets:
                d = cell.get((label, s), {})
                parts += [_fmt(d.get("paper_hv"), ".3f", "--"), _fmt(d.get("paper_gap_pct"), ".2f", "--") + r"\%",
                          _time(d.get("paper_time_s")) or "--"]
            lines.append(esc(label) + " & " + " & ".join(parts) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def _csv(table: list[dict]) -> str:
    keys = list(dict.fromkeys(k for d in table for k in d))
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=keys)
    writer.writeheader()
    writer.writerows({k: "; ".join(f"{m}: {v}" for m, v in value.items()) if isinstance(value, dict) else value
                      for k, value in d.items()} for d in table)
    return text.getvalue()


def _json(plan, rows: list[Row], table: list[dict], wall_s: float) -> str:
    cells = {(c.method.label, c.set_name): c for c in plan.cells}
    per_instance = []
    for row in rows:
        c = cells[(row.label, row.set_name)]
        for i, e in enumerate(row.entries):
            item = {"method": row.label, "set": row.set_name, "instance": e.instance, "seed": e.seed, "seconds": e.seconds,
                    "front_size": int(len(e.points)), "hv": float(row.hv[i]) if len(row.hv) else None,
                    "solver": c.meta["solver"], "config": portable_config(c.meta["config"]), "checkpoint_sha256": c.meta["checkpoint_sha256"]}
            item.update({k: e.info[k] for k in ("git_commit", "host", "cpu", "gpu") if k in e.info})
            per_instance.append(item)
    data = {"artefact": plan.artefact.name, "title": plan.artefact.title, "environment": environment(),
            "wall_s": wall_s, "rows": table, "instances": per_instance}
    return json.dumps(data, indent=1, default=str)


def write_artefact(plan, *, reference: dict | None = None, wall_s: float = 0.0) -> list[Path]:
    """Write the artefact's files into the plan's output folder (its own ``write``, else the standard
    md/csv/tex/json tables and what its ``section`` adds); returns their paths."""
    art = plan.artefact
    out = plan.out
    rows = collect(plan)
    if art.write is not None:
        return art.write(plan, rows, out)
    table = table_rows(plan, rows, reference)
    markdown = _markdown_tables(plan, table, wall_s)
    extra: list[Path] = []
    if art.section is not None:
        extra, section = art.section(plan, rows, table, out)
        markdown += section
    return [
        atomic_write_text(out / f"{art.name}.md", markdown),
        atomic_write_text(out / f"{art.name}.csv", _csv(table)),
        atomic_write_text(out / f"{art.name}.tex", _tex(plan, table)),
        atomic_write_text(out / f"{art.name}.json", _json(plan, rows, table, wall_s)),
        *extra,
    ]
