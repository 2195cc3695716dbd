"""``momtsp compare``: any methods of a solve store or of run files, on the instances they share, against a
baseline: mean ± std, bootstrap intervals, IGD+ and ε+, paired Wilcoxon tests with Holm's correction, ranks and
Friedman's test (:mod:`experiments.harness.stats`), printed and written as md / csv / tex, with a
critical-difference diagram per set and, with ``--eaf A B``, EAF difference plots.

    momtsp compare --store results/paper/cache --list
    momtsp compare --store results/paper/cache --sets N100A4 --methods nsga2 nsga3 camo --baseline nsga2
    momtsp compare --runs momtsp_runs/mine_N20A2.npz momtsp_runs/nsga2_N20A2_*.npz --baseline nsga2 --eaf mine nsga2

A store's method is a shard: its solver's name in the tables (``NSGA-II``), with the config fields that tell it
from the other shards of that solver where two of one set share the name (``NSGA-II (time_limit=1.0)``; ``--list``
prints them); a run file's method is its solver, or its file name where two run files share one (folder and file
name where those repeat too), ``(run file)`` after it where a store's method of its set has that name. Instances
pair by name within a set (the part of the name before ``#``), and a name whose contents differ between run
files, or from the standard instance of that name, is refused. The HV reference point: the paper's for a
standard set, else the paper's rule over every compared front of the set; the best-known front of an instance:
the store's frozen one (:mod:`experiments.harness.fronts`; its union where there is none) joined with every
compared front. Ranks: on the instances every compared method solved.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

__all__ = ["add_arguments", "run", "rows_from_store", "rows_from_runs", "check_contents", "compare_rows"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--store", type=Path, default=None, help="a solve store (momtsp solve's or reproduce's cache)")
    parser.add_argument("--runs", type=Path, nargs="+", default=[], help="run files written by momtsp solve")
    parser.add_argument("--methods", nargs="+", default=None, help="method labels to compare (default: all found)")
    parser.add_argument("--sets", nargs="+", default=None, help="instance sets (default: every set found)")
    parser.add_argument(
        "--baseline",
        default=None,
        help="the method every other is tested against (default: NSGA-II where it is there; needed otherwise)",
    )
    parser.add_argument(
        "--eaf", nargs=2, default=None, metavar=("A", "B"), help="also draw the EAF difference of methods A and B"
    )
    parser.add_argument("--out", type=Path, default=Path("momtsp_runs/compare"), help="folder for the files")
    parser.add_argument("--list", action="store_true", help="print the methods and sets found, compare nothing")


def display_name(solver: str) -> str:
    """The tables' name of ``solver`` (``nsga2`` -> ``NSGA-II``: its first row in the tables), else the registry name."""
    from experiments.artefacts.methods import TABLE_METHODS

    return next((m.label for m in TABLE_METHODS if m.solver == solver), solver)


def _labels(metas: dict[str, dict]) -> dict[str, str]:
    """Shard -> label: its solver's name in the tables (:func:`display_name`); where two shards of one set share
    it, with the config fields (alphabetical) that differ from the solver's defaults and the checkpoint's sha256
    where it is not the default one; the shard's config id where that still repeats."""
    from solvers import solver_config

    from experiments.store import asdict_config, checkpoint_sha256

    defaults: dict[str, tuple[dict, str | None]] = {}
    out = {}
    for shard, meta in metas.items():
        solver = meta["solver"]
        if solver not in defaults:
            try:
                config = asdict_config(solver_config(solver))
                defaults[solver] = (
                    config,
                    checkpoint_sha256(config) if Path(config.get("checkpoint") or "").is_file() else None,
                )
            except ValueError:  # a solver this installation does not register: every field shown
                defaults[solver] = ({}, None)
        default, sha = defaults[solver]
        fields = [
            f"{k}={v}" for k, v in sorted(meta["config"].items()) if k != "checkpoint" and default.get(k, object()) != v
        ]
        if meta.get("checkpoint_sha256") and meta["checkpoint_sha256"] != sha:
            fields.append(f"checkpoint={meta['checkpoint_sha256'][:8]}")
        out[shard] = (display_name(solver), fields)
    names = [(shard.split("__")[1], name) for shard, (name, _) in out.items()]  # (set, name): names repeat across sets
    shared = {key for key in names if names.count(key) > 1}
    labels = {
        shard: f"{name} ({', '.join(fields)})" if (shard.split("__")[1], name) in shared and fields else name
        for shard, (name, fields) in out.items()
    }
    within = [(shard.split("__")[1], label) for shard, label in labels.items()]
    repeated = {key for key in within if within.count(key) > 1}
    return {
        shard: f"{label} [{shard.split('__')[-1]}]" if (shard.split("__")[1], label) in repeated else label
        for shard, label in labels.items()
    }


def rows_from_store(root: Path, set_names: list[str] | None):
    """``(rows, best)``: one :class:`~experiments.harness.scores.Row` per shard of the store (HV not yet
    scored; per instance the solve of its lowest seed, where independent runs added more) and per set the
    best-known fronts (:func:`~experiments.harness.fronts.best_known`)."""
    from experiments.harness.fronts import best_known
    from experiments.harness.scores import Row
    from experiments.store import Store

    store = Store(root)
    shards = [s for s in store.shards() if set_names is None or s.set_name in set_names]
    if not shards:
        raise ValueError(f"--store {root}: no shard" + (f" of the sets {set_names}" if set_names else "") + " found")
    metas = {str(s): store.meta(str(s)) for s in shards}
    labels = _labels(metas)
    rows = []
    for s in shards:
        first: dict[str, object] = {}  # per instance its solve of the lowest seed (independent runs add others)
        for e in sorted(store.load(str(s)).values(), key=lambda e: (e.instance, e.seed)):
            first.setdefault(e.instance, e)
        entries = list(first.values())
        rows.append(
            Row(labels[str(s)], s.set_name, None, entries, names=[e.instance for e in entries], planned=len(entries))
        )
    return rows, {name: best_known(store, name) for name in dict.fromkeys(s.set_name for s in shards)}


def rows_from_runs(paths: list[Path]):
    """One :class:`~experiments.harness.scores.Row` per (run file, set) (HV not yet scored); each entry's
    ``info["content"]`` is its instance's fingerprint where the file records it.

    Raises:
        ValueError: a front with a negative or non-finite objective (lengths are never negative)."""
    from experiments.harness.scores import Row
    from experiments.run_files import load_run
    from experiments.store import Entry

    runs = [(p, load_run(p)) for p in paths]
    labels = _run_labels([p for p, _ in runs], [display_name(r.meta.get("method", p.stem)) for p, r in runs])
    rows = []
    for (path, run), label in zip(runs, labels):
        by_set: dict[str, list] = defaultdict(list)
        for i, name in enumerate(run.names):
            points = np.asarray(run.fronts[i], dtype=float)
            if not np.all(np.isfinite(points)) or np.any(points < 0):
                raise ValueError(
                    f"--runs {path}: the front of {name!r} holds a negative or non-finite objective "
                    f"({points.min():.6g}): total length and makespan are never negative"
                )
            info = {"content": run.contents[i]} if run.contents else {}
            by_set[name.split("#")[0]].append(
                Entry(run.keys[i] if run.keys else name, name, i, float(run.seconds[i]), points, info)
            )
        rows += [
            Row(label, s, None, entries, names=[e.instance for e in entries], planned=len(entries))
            for s, entries in by_set.items()
        ]
    return rows


def _run_labels(paths: list[Path], solvers: list[str]) -> list[str]:
    """A label per run file, unique: its solver; its file name where two files share a solver; its folder
    and file name where two share a file name too; the whole path where even that repeats."""
    labels = []
    for path, solver in zip(paths, solvers):
        if solvers.count(solver) == 1:
            labels.append(solver)
        elif [p.stem for p in paths].count(path.stem) == 1:
            labels.append(path.stem)
        elif [(p.parent.name, p.stem) for p in paths].count((path.parent.name, path.stem)) == 1:
            labels.append(f"{path.parent.name}/{path.stem}")
        else:
            labels.append(str(path))
    if len(set(labels)) < len(labels):
        raise ValueError(f"--runs: a run file is given twice ({sorted(str(p) for p in paths)})")
    return labels


def check_contents(rows) -> None:
    """Refuse instances that share a name but not their contents: the fingerprints run files record, and
    for a standard set's name (``N20A2#3``) the standard instance's, so that a user's own instances named
    like the standard ones are never tested against them.

    Raises:
        ValueError: naming the instance and the run files whose contents differ."""
    from momtsp_env import STANDARD_DATASETS, dataset

    from experiments.store import instance_fingerprint

    seen: dict[tuple[str, str], dict[str, list[str]]] = defaultdict(lambda: defaultdict(list))
    standard: dict[str, list[str]] = {}
    for r in rows:
        for e in r.entries:
            content = e.info.get("content")
            if content is not None:
                seen[(r.set_name, e.instance)][content].append(r.label)
    for (set_name, name), contents in seen.items():
        index = name.partition("#")[2]
        if set_name in STANDARD_DATASETS and index.isdigit():
            if set_name not in standard:
                standard[set_name] = [instance_fingerprint(inst) for inst in dataset(set_name)]
            if int(index) < len(standard[set_name]):
                contents[standard[set_name][int(index)]].append(f"the standard {set_name}")
        if len(contents) > 1:
            groups = "; ".join(", ".join(labels) for labels in contents.values())
            raise ValueError(
                f"instance {name!r} has other coordinates or agents in one source than in another ({groups}): "
                f"instances pair by content; rename your own instances (not {set_name}#k) to compare them"
            )


def _with_compared(best: dict, rows) -> dict[str, dict[str, np.ndarray]]:
    """Per set and instance the best-known front: the non-dominated union of the store's (``best``: its frozen
    fronts, or its union) and of every compared front (a run file's among them), so that no compared front lies
    beyond it."""
    from momtsp_env import non_dominated

    union: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for s, fronts in best.items():
        for k, points in fronts.items():
            union[s][k].append(points)
    for r in rows:
        for e in r.entries:
            union[r.set_name][e.instance].append(e.points)
    return {s: {k: (p := np.concatenate(v))[non_dominated(p)] for k, v in names.items()} for s, names in union.items()}


def _chosen(rows, methods: list[str]):
    """The rows ``--methods`` names: a label; a solver's name (``nsga2`` or ``NSGA-II``): its row of that name (its
    default config) where there is one, else every row of the solver."""
    labels = {r.label for r in rows}
    base = {r.label: display_name(r.label.split(" (")[0].split(" [")[0]) for r in rows}
    picked: set[str] = set()
    for m in methods:
        name = _named(m, labels)
        if name in labels:
            picked.add(name)
        elif display_name(m) in base.values():
            picked |= {label for label, b in base.items() if b == display_name(m)}
        else:
            raise ValueError(f"--methods {m!r} not found; --list prints the methods found")
    return [r for r in rows if r.label in picked]


def _named(name: str, labels: set[str]) -> str:
    """The method ``name`` means: a label, or a solver's registry name whose tables' name is a label (``nsga2``)."""
    return name if name in labels or display_name(name) not in labels else display_name(name)


def _default_baseline(rows) -> str:
    """NSGA-II where exactly one row set is named so, else the one method compared; else ``--baseline`` is needed."""
    labels = list(dict.fromkeys(r.label for r in rows))
    if len(labels) == 1:
        return labels[0]
    if labels.count("NSGA-II") == 1:
        return "NSGA-II"
    raise ValueError(f"give --baseline: the method every other is tested against, one of {labels}")


def compare_rows(rows, best: dict, baseline: str):
    """Score ``rows`` (HV with each set's reference point), refuse the methods sharing fewer than 2 instances
    with ``baseline``, and return ``(rows, table dicts, TableStats)``."""
    from momtsp_env import normalized_hv, reference_point, standard_reference_point

    from experiments.harness.comparison import table_stats

    labels = list(dict.fromkeys(r.label for r in rows))
    if baseline not in labels:
        raise ValueError(f"--baseline {baseline!r} is not among the methods compared: {labels}")
    for r in rows:
        ref = standard_reference_point(r.set_name) or reference_point(
            np.concatenate([e.points for o in rows if o.set_name == r.set_name for e in o.entries])
        )
        r.hv = np.array([normalized_hv(e.points, ref) for e in r.entries])
    base_names = {r.set_name: set(r.names) for r in rows if r.label == baseline}
    few = sorted(
        {
            f"{r.label} on {r.set_name} ({len(base_names.get(r.set_name, set()) & set(r.names))})"
            for r in rows
            if r.label != baseline and len(base_names.get(r.set_name, set()) & set(r.names)) < 2
        }
    )
    if few:
        raise ValueError(
            f"these methods share fewer than 2 instances with the baseline {baseline!r} (shared in brackets): "
            + "; ".join(few)
        )
    stats = table_stats(rows, best, lambda label: (baseline,), None, control=baseline)  # ranks on the common instances
    table = []
    for r in rows:
        d = {
            "method": r.label,
            "set": r.set_name,
            "status": None,
            "instances": r.n,
            "hv": float(np.mean(r.hv)),
            "time_per_instance_s": float(r.seconds.mean()),
        }
        row_stats = stats.rows.get((r.label, r.set_name))
        if row_stats is not None:
            d["gap_to_best"] = row_stats.gap_best.mean if row_stats.gap_best is not None else None
            d.update(row_stats.fields())
        table.append(d)
    return rows, table, stats


def _markdown(table: list[dict], stats, baseline: str) -> str:
    from experiments.harness.report import STATS_LEGEND, common_lines, pm_cell, stats_section

    lines = [f"# Comparison against {baseline}", "", f"Statistics: {STATS_LEGEND}", ""]
    for s in dict.fromkeys(d["set"] for d in table):
        rows = [d for d in table if d["set"] == s]
        lines += [f"## {s}", "", "| method | n | HV mean ± std | Gap best % | s/inst |", "|---|---|---|---|---|"]
        for d in rows:
            lines.append(
                f"| {d['method']} | {d['instances']} | {pm_cell(d, 'hv', '.4f')} | {pm_cell(d, 'gap_to_best', '.3f')} | "
                f"{d['time_per_instance_s']:.2f} |"
            )
        lines += (
            [""] + common_lines(rows, stats, s, None) + stats_section(rows, stats, s, None, lambda label: (baseline,))
        )
    return "\n".join(lines) + "\n"


#: the shades of a set's best and second-best HV in the tex (xcolor's ``table`` option)
SHADES = (r"\cellcolor{gray!35}", r"\cellcolor{gray!15}")


def _tex(table: list[dict], baseline: str) -> str:
    """booktabs, grouped by set: method, n, HV mean ± std (the set's best and second best shaded, :data:`SHADES`),
    the marker against ``baseline`` with its p-value, rank."""

    def esc(text: str) -> str:
        return str(text).replace("%", r"\%").replace("_", r"\_").replace("&", r"\&")

    lines = [
        "% needs \\usepackage{booktabs} and \\usepackage[table]{xcolor}; shaded: the set's best and second-best HV",
        r"\begin{tabular}{lcccc}",
        r"\toprule",
        r"Method & $n$ & HV$\uparrow$ & vs " + esc(baseline) + r" & Rank \\",
    ]
    for s in dict.fromkeys(d["set"] for d in table):
        rows = [d for d in table if d["set"] == s]
        order = sorted((d["hv"] for d in rows if d.get("on_common_instances", True)), reverse=True)
        shade = {value: SHADES[k] for k, value in enumerate(dict.fromkeys(order)) if k < len(SHADES)}
        lines += [r"\midrule", rf"\multicolumn{{5}}{{l}}{{\textit{{{esc(s)}}}}} \\"]
        for d in rows:
            marker, p = d.get(f"vs {baseline}: marker", ""), d.get(f"vs {baseline}: p holm")
            test = (
                "--"
                if d["method"] == baseline
                else (f"{marker} ($p$={p:.2g})" if p is not None else f"$n$={d.get(f'vs {baseline}: n', 0)}")
            )
            std = d.get("hv_std")
            hv = f"{d['hv']:.4f}" + (rf" $\pm$ {std:.4f}" if std is not None and np.isfinite(std) else "")
            cell = (shade.get(d["hv"], "") if d.get("on_common_instances", True) else "") + hv
            rank = d.get("rank")
            test = test.replace("≈", r"$\approx$")
            lines.append(
                f"{esc(d['method'])} & {d['instances']} & {cell} & {test} & {'--' if rank is None else f'{rank:.2f}'} \\\\"
            )
    return "\n".join(lines + [r"\bottomrule", r"\end{tabular}"]) + "\n"


def _pictures(rows, stats, eaf: tuple[str, str] | None, baseline: str, out: Path) -> list[Path]:
    from momtsp_env import standard_reference_point

    from experiments.harness.comparison import samples
    from experiments.harness.stat_plots import cd_diagram, delta_boxes, eaf_difference
    from experiments.options import file_part

    files = []
    for s, rank in stats.rankings.items():
        if rank.nemenyi is not None:
            files.append(cd_diagram(rank, out / f"cd_{file_part(s)}.png", s))
        hv = samples([r for r in rows if r.set_name == s])
        if baseline in hv and len(hv) > 1:
            files.append(delta_boxes(hv, baseline, out / f"delta_{file_part(s)}.png", s))
    if eaf is not None:
        for s in dict.fromkeys(r.set_name for r in rows):
            by = {r.label: {e.instance: e.points for e in r.entries} for r in rows if r.set_name == s}
            if eaf[0] in by and eaf[1] in by:
                names = [k for k in by[eaf[0]] if k in by[eaf[1]]]
                ref = standard_reference_point(s) or np.concatenate([by[m][k] for m in eaf for k in names]).max(axis=0)
                files.append(
                    eaf_difference(
                        [by[eaf[0]][k] for k in names],
                        [by[eaf[1]][k] for k in names],
                        ref,
                        eaf,
                        out / f"eaf_{file_part(s)}.png",
                        f"{eaf[0]} vs {eaf[1]}, {s}",
                    )
                )
    return files


def run(args: argparse.Namespace) -> int:
    from momtsp_env.atomic import atomic_write_text

    from experiments.harness.report import csv_text
    from experiments.options import check_folder

    if args.store is None and not args.runs:
        raise ValueError("give --store DIR or --runs FILE ... (or both)")
    rows, best = rows_from_store(args.store, args.sets) if args.store is not None else ([], {})
    run_rows = [r for r in rows_from_runs(args.runs) if args.sets is None or r.set_name in args.sets]
    taken = {(r.set_name, r.label) for r in rows}
    for r in run_rows:  # a run file's label never merges with a store's method of the same name on its set
        if (r.set_name, r.label) in taken:
            r.label = f"{r.label} (run file)"
    rows += run_rows
    check_contents(rows)
    if args.methods is not None:
        rows = _chosen(rows, args.methods)
    if args.list:
        for r in sorted(rows, key=lambda r: (r.set_name, r.label)):
            print(f"{r.set_name:<12} {r.n:>5} instances  {r.label}")
        return 0
    best = _with_compared(best, rows)
    labels = {r.label for r in rows}
    eaf = tuple(_named(m, labels) for m in args.eaf) if args.eaf else None
    if eaf is not None and any(m not in labels for m in eaf):
        raise ValueError(f"--eaf {list(args.eaf)}: give two of the compared methods, {sorted(labels)}")
    if not rows:
        raise ValueError("nothing to compare: no method found" + (f" on the sets {args.sets}" if args.sets else ""))
    baseline = _named(args.baseline, labels) if args.baseline else _default_baseline(rows)
    rows, table, stats = compare_rows(rows, best, baseline)
    check_folder(args.out, "--out")
    markdown = _markdown(table, stats, baseline)
    print(markdown)
    files = [
        atomic_write_text(args.out / "compare.md", markdown),
        atomic_write_text(args.out / "compare.csv", csv_text(table)),
        atomic_write_text(args.out / "compare.tex", _tex(table, baseline)),
        *_pictures(rows, stats, eaf, baseline, args.out),
    ]
    print("wrote " + ", ".join(str(f) for f in files))
    return 0
