"""Table III of the paper: NSGA-II and CAMO on ten TSPLIB instances (``--methods`` adds any Table I row),
written as its own table: Obj.Sum (min f1) and Obj.Max (min f2) of each front beside the best known."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from momtsp_env import TABLE_III, normalized_hv
from momtsp_env.atomic import atomic_write_text

from experiments.artefacts.methods import TABLE_METHODS
from experiments.harness.paper_plot import extremes_beside_paper
from experiments.harness.fronts import best_known, fronts_source
from experiments.harness.scores import paper_numbers, tsplib_reference_point
from experiments.harness.spec import Artefact
from experiments.harness.stats import ALPHA, mark_all, paired_test, ranking, spread
from experiments.provenance import cpu_legend, cpu_letters, entry_cpu, environment, portable_config

__all__ = ["ARTEFACT", "write_table3"]


def write_table3(plan, rows, out: Path) -> list[Path]:
    """Obj.Sum (min f1) and Obj.Max (min f2) of each method's front per TSPLIB instance, in the
    unit-square units of ``momtsp_env.tsplib_instance`` (per-axis scaling), beside the best-known front's
    (frozen: :mod:`experiments.harness.fronts`; the ``reference`` solver's included where it ran) and the paper's."""
    methods = list(dict.fromkeys(r.label for r in rows))
    table = _table3_rows(plan, rows, methods)
    across_lines, across = _across(table, methods)
    data = {
        "artefact": "table3",
        "environment": environment(),
        "rows": table,
        "across_instances": across,
        "reference_fronts": {s: fronts_source(plan.cache, s) for s in plan.artefact.sets},
        "configs": {
            c.method.label: {**c.meta, "config": portable_config(c.meta["config"])} for c in plan.cells if c.meta
        },
    }
    picture = extremes_beside_paper(table, methods, out / "table3_paper.png")
    if picture is not None:
        across_lines += f"\n## The paper beside ours\n\n![our extremes over the paper's]({picture.name})\n"
    return [
        *([picture] if picture is not None else []),
        atomic_write_text(out / "table3.md", _table3_markdown(plan, table, methods) + across_lines),
        atomic_write_text(out / "table3.tex", _table3_tex(table, methods)),
        atomic_write_text(out / "table3.csv", _table3_csv(table, methods)),
        atomic_write_text(out / "table3.json", json.dumps(data, indent=1, default=str)),
    ]


def _extremes(pts: np.ndarray, ref) -> dict:
    return {"obj_sum": float(pts[:, 0].min()), "obj_max": float(pts[:, 1].min()), "hv": normalized_hv(pts, ref)}


def _table3_rows(plan, rows, methods: list[str]) -> list[dict]:
    """Per TSPLIB instance: each method's extremes, HV, seconds and CPU (or why it did not run), the
    best-known front's, and the paper's numbers."""
    paper = paper_numbers()
    by = {(r.label, r.set_name): r for r in rows}
    cell_method = {c.method.label: c.method for c in plan.cells}
    table = []
    for set_name in plan.artefact.sets:
        best = best_known(plan.cache, set_name)
        ref = tsplib_reference_point([by[(m, set_name)] for m in methods if (m, set_name) in by])
        d = {"instance": set_name, "ref_point": ref}
        for m in methods:
            r = by.get((m, set_name))
            if r is None or r.status or not r.n:
                d[m] = {"status": r.status if r else "not run"}
                continue
            pts = r.entries[0].points
            d[m] = {
                **_extremes(pts, ref),
                "seconds": r.entries[0].seconds,
                "front_size": int(len(pts)),
                "cpu": entry_cpu(r.entries[0].info),
            }
            key = cell_method[m].paper
            for metric in ("obj_sum", "obj_max") if key else ():
                if (plan.artefact.name, key, set_name, metric) in paper:
                    d[m]["paper_" + metric] = paper[(plan.artefact.name, key, set_name, metric)]
        if set_name in best:
            d["best"] = _extremes(best[set_name], ref)
        table.append(d)
    return table


def _table3_markdown(plan, table: list[dict], methods: list[str]) -> str:
    head = (
        "| instance | "
        + " | ".join(f"{m} Obj.Sum | {m} Obj.Max | {m} HV | {m} s" for m in methods)
        + " | best Obj.Sum | best Obj.Max | best HV | paper NSGA-II Sum / Max | paper CAMO Sum / Max |"
    )
    lines = [
        f"# {plan.artefact.title}",
        "",
        "Obj.Sum = min f1, Obj.Max = min f2 over the front, in the unit square (per-axis min-max scaling of the "
        "TSPLIB coordinates; MDS embedding for explicit matrices). HV with the paper's rule for a reference point "
        "(1.1 x the largest objective over all methods, rounded up). best = the best-known front: the non-dominated "
        "union of every cached front of that instance (all methods and configs run, the `reference` solver's "
        "included), frozen in `results/paper/reference_fronts/` (`momtsp fronts` rebuilds it).",
        "",
        head,
        "|" + "---|" * (1 + 4 * len(methods) + 5),
    ]
    letter = cpu_letters(d[m]["cpu"] for d in table for m in methods if "cpu" in d[m])
    mark = (lambda v: f" {letter[v['cpu']]}") if len(letter) > 1 else (lambda v: "")
    for d in table:
        cells = [d["instance"]]
        for m in methods:
            v = d[m]
            cells += (
                [f"{v['obj_sum']:.2f}", f"{v['obj_max']:.2f}", f"{v['hv']:.4f}", f"{v['seconds']:.1f}{mark(v)}"]
                if "obj_sum" in v
                else [v["status"] or "not run", "", "", ""]
            )
        b = d.get("best", {})
        cells += [f"{b['obj_sum']:.2f}" if b else "", f"{b['obj_max']:.2f}" if b else "", f"{b['hv']:.4f}" if b else ""]
        for m in ("NSGA-II", "CAMO"):
            v = d.get(m, {})
            cells.append(f"{v['paper_obj_sum']:.2f} / {v['paper_obj_max']:.2f}" if "paper_obj_sum" in v else "")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", cpu_legend(letter) + (" The letter after each time names its CPU." if len(letter) > 1 else "")]
    return "\n".join(lines) + "\n"


def _across(table: list[dict], methods: list[str], baseline: str = "NSGA-II") -> tuple[str, dict]:
    """The methods over the instances as paired samples of HV (each instance with its own reference point):
    mean ± std, the Wilcoxon test against ``baseline`` (Holm over the methods), average ranks and Friedman's test
    (markdown, and the raw numbers for the json)."""
    hv = {m: {d["instance"]: d[m]["hv"] for d in table if "hv" in d[m]} for m in methods}
    hv = {m: v for m, v in hv.items() if v}
    if baseline not in hv:
        return "", {}
    tests = dict(
        zip(
            [m for m in hv if m != baseline],
            mark_all([paired_test(m, baseline, "TSPLIB", hv[m], hv[baseline]) for m in hv if m != baseline]),
        )
    )
    rank = ranking(hv, control=baseline)
    lines = [
        "",
        f"## Over the {len(table)} instances (paired by instance)",
        "",
        f"HV mean ± std over the instances each method solved; the paired Wilcoxon test against {baseline} "
        f"(as in the tables' legend: ties by the fronts' rule, Δ the mean paired difference, W/T/L, Holm over the "
        f"methods; + / - / ≈ at α = {ALPHA}); the average rank by HV (1 = best) over the instances all of them solved.",
        "",
        f"| method | HV | vs {baseline} | rank |",
        "|---|---|---|---|",
    ]
    for m, values in hv.items():
        test = "baseline" if m == baseline else tests[m].cell()
        rank_cell = f"{rank.ranks[m]:.2f}" if m in rank.ranks else ""
        lines.append(f"| {m} | {spread(list(values.values())).cell()} | {test} | {rank_cell} |")
    lines += ["", f"Ranks of {len(rank.methods)} methods on {rank.n} instances: {rank.summary()}."]
    raw = {
        "baseline": baseline,
        "hv": {m: vars(spread(list(v.values()))) for m, v in hv.items()},
        "tests": {m: vars(t) for m, t in tests.items()},
        "ranks": rank.ranks,
        "friedman_p": rank.p,
        "iman_davenport_p": rank.iman_davenport_p,
        "holm_vs_control_p": rank.holm_vs_control,
    }
    return "\n".join(lines) + "\n", raw


def _table3_tex(table: list[dict], methods: list[str]) -> str:
    tex = [
        r"\begin{tabular}{l " + "cc " * len(methods) + "cc}",
        r"\toprule",
        r"\multirow{2}{*}{Instance} & \multicolumn{"
        + str(len(methods) + 1)
        + r"}{c}{Obj.Sum $\downarrow$} & \multicolumn{"
        + str(len(methods) + 1)
        + r"}{c}{Obj.Max $\downarrow$} \\",
        " & " + " & ".join(methods + ["best"]) + " & " + " & ".join(methods + ["best"]) + r" \\",
        r"\midrule",
    ]
    for d in table:
        sums = [f"{d[m]['obj_sum']:.2f}" if "obj_sum" in d[m] else "--" for m in methods]
        maxs = [f"{d[m]['obj_max']:.2f}" if "obj_max" in d[m] else "--" for m in methods]
        b = d.get("best")
        tex.append(
            d["instance"]
            + " & "
            + " & ".join(sums + [f"{b['obj_sum']:.2f}" if b else "--"])
            + " & "
            + " & ".join(maxs + [f"{b['obj_max']:.2f}" if b else "--"])
            + r" \\"
        )
    tex += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(tex) + "\n"


def _table3_csv(table: list[dict], methods: list[str]) -> str:
    flat = io.StringIO()
    writer = csv.writer(flat)
    writer.writerow(
        ["instance", "method", "obj_sum", "obj_max", "hv", "seconds", "paper_obj_sum", "paper_obj_max", "status"]
    )
    for d in table:
        for m in methods + ["best"]:
            v = d.get(m, {})
            writer.writerow(
                [
                    d["instance"],
                    m,
                    v.get("obj_sum"),
                    v.get("obj_max"),
                    v.get("hv"),
                    v.get("seconds"),
                    v.get("paper_obj_sum"),
                    v.get("paper_obj_max"),
                    v.get("status"),
                ]
            )
    return flat.getvalue()


ARTEFACT = Artefact(
    "table3",
    "TSPLIB instances (the paper's Table III)",
    TABLE_III,
    tuple(m for m in TABLE_METHODS if m.label in ("NSGA-II", "CAMO", "CAMO (REINFORCE)")),
    {},
    "Table III",
    extra_methods=TABLE_METHODS,
    needs_tsplib=True,
    write=write_table3,
)
