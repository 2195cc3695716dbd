"""The figures and the special tables of ``momtsp reproduce``: Table III (TSPLIB), Table IV's
training cards, the ablation bar chart, the routes figure and animation, the anytime plot (the
learning curves: :mod:`experiments.harness.learning`)."""

from __future__ import annotations

import csv
import io
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from momtsp_env import REFERENCE_POINTS, Site, evaluate, normalized_hv, pick, routes_from_giant_tour
from momtsp_env.atomic import atomic_write
from momtsp_env.plotting import plot_routes, save_figure
from solvers import ParetoSet

from experiments.explorer import explorer_html
from experiments.harness.artefacts import TIME_LIMITS
from experiments.provenance import portable_config

__all__ = ["write_table3", "table4_cards", "ablation_chart", "write_routes", "write_anytime", "first_crossing", "ahead"]


def _write(path: Path, text: str | bytes) -> Path:
    data = text.encode() if isinstance(text, str) else text
    atomic_write(path, lambda f: f.write(data))
    return path


def _figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=110)


# -- Table III ---------------------------------------------------------------------------------
def write_table3(plan, rows, out: Path) -> list[Path]:
    """Obj.Sum (min f1) and Obj.Max (min f2) of each method's front per TSPLIB instance, in the
    unit-square units of ``momtsp_env.tsplib_instance`` (per-axis scaling), beside the best over all
    methods run (the cache's union, the ``reference`` solver's included where it ran) and the paper's."""
    from experiments.provenance import environment

    methods = list(dict.fromkeys(r.label for r in rows))
    table = _table3_rows(plan, rows, methods)
    data = {"artefact": "table3", "environment": environment(), "rows": table,
            "configs": {c.method.label: {**c.meta, "config": portable_config(c.meta["config"])} for c in plan.cells if c.meta}}
    return [_write(out / "table3.md", _table3_markdown(plan, table, methods)),
            _write(out / "table3.tex", _table3_tex(table, methods)), _write(out / "table3.csv", _table3_csv(table, methods)),
            _write(out / "table3.json", json.dumps(data, indent=1, default=str))]


def _extremes(pts: np.ndarray, ref) -> dict:
    return {"obj_sum": float(pts[:, 0].min()), "obj_max": float(pts[:, 1].min()), "hv": normalized_hv(pts, ref)}


def _table3_rows(plan, rows, methods: list[str]) -> list[dict]:
    """Per TSPLIB instance: each method's extremes, HV, seconds and CPU (or why it did not run), the
    best-known front's, and the paper's numbers."""
    from experiments.provenance import entry_cpu
    from experiments.harness.scores import best_known, paper_numbers, tsplib_reference_point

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
            d[m] = {**_extremes(pts, ref), "seconds": r.entries[0].seconds, "front_size": int(len(pts)),
                    "cpu": entry_cpu(r.entries[0].info)}
            key = cell_method[m].paper
            for metric in ("obj_sum", "obj_max") if key else ():
                if (plan.artefact.name, key, set_name, metric) in paper:
                    d[m]["paper_" + metric] = paper[(plan.artefact.name, key, set_name, metric)]
        if set_name in best:
            d["best"] = _extremes(best[set_name], ref)
        table.append(d)
    return table


def _table3_markdown(plan, table: list[dict], methods: list[str]) -> str:
    from experiments.provenance import cpu_legend, cpu_letters

    head = "| instance | " + " | ".join(f"{m} Obj.Sum | {m} Obj.Max | {m} HV | {m} s" for m in methods) + \
        " | best Obj.Sum | best Obj.Max | best HV | paper NSGA-II Sum / Max | paper CAMO Sum / Max |"
    lines = [f"# {plan.artefact.title}", "",
             "Obj.Sum = min f1, Obj.Max = min f2 over the front, in the unit square (per-axis min-max scaling of the "
             "TSPLIB coordinates; MDS embedding for explicit matrices). HV with the paper's rule for a reference point "
             "(1.1 x the largest objective over all methods, rounded up). best = the non-dominated union of every "
             "cached front of that instance (all methods and configs run, the `reference` solver's included).", "",
             head, "|" + "---|" * (1 + 4 * len(methods) + 5)]
    letter = cpu_letters(d[m]["cpu"] for d in table for m in methods if "cpu" in d[m])
    mark = (lambda v: f" {letter[v['cpu']]}") if len(letter) > 1 else (lambda v: "")
    for d in table:
        cells = [d["instance"]]
        for m in methods:
            v = d[m]
            cells += ([f"{v['obj_sum']:.2f}", f"{v['obj_max']:.2f}", f"{v['hv']:.4f}", f"{v['seconds']:.1f}{mark(v)}"]
                      if "obj_sum" in v else [v["status"] or "not run", "", "", ""])
        b = d.get("best", {})
        cells += [f"{b['obj_sum']:.2f}" if b else "", f"{b['obj_max']:.2f}" if b else "", f"{b['hv']:.4f}" if b else ""]
        for m in ("NSGA-II", "CAMO"):
            v = d.get(m, {})
            cells.append(f"{v['paper_obj_sum']:.2f} / {v['paper_obj_max']:.2f}" if "paper_obj_sum" in v else "")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", cpu_legend(letter) + (" The letter after each time names its CPU." if len(letter) > 1 else "")]
    return "\n".join(lines) + "\n"


def _table3_tex(table: list[dict], methods: list[str]) -> str:
    tex = [r"\begin{tabular}{l " + "cc " * len(methods) + "cc}", r"\toprule",
           r"\multirow{2}{*}{Instance} & \multicolumn{" + str(len(methods) + 1) + r"}{c}{Obj.Sum $\downarrow$} & \multicolumn{"
           + str(len(methods) + 1) + r"}{c}{Obj.Max $\downarrow$} \\",
           " & " + " & ".join(methods + ["best"]) + " & " + " & ".join(methods + ["best"]) + r" \\", r"\midrule"]
    for d in table:
        sums = [f"{d[m]['obj_sum']:.2f}" if "obj_sum" in d[m] else "--" for m in methods]
        maxs = [f"{d[m]['obj_max']:.2f}" if "obj_max" in d[m] else "--" for m in methods]
        b = d.get("best")
        tex.append(d["instance"] + " & " + " & ".join(sums + [f"{b['obj_sum']:.2f}" if b else "--"]) + " & "
                   + " & ".join(maxs + [f"{b['obj_max']:.2f}" if b else "--"]) + r" \\")
    tex += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(tex) + "\n"


def _table3_csv(table: list[dict], methods: list[str]) -> str:
    flat = io.StringIO()
    writer = csv.writer(flat)
    writer.writerow(["instance", "method", "obj_sum", "obj_max", "hv", "seconds", "paper_obj_sum", "paper_obj_max", "status"])
    for d in table:
        for m in methods + ["best"]:
            v = d.get(m, {})
            writer.writerow([d["instance"], m, v.get("obj_sum"), v.get("obj_max"), v.get("hv"), v.get("seconds"),
                             v.get("paper_obj_sum"), v.get("paper_obj_max"), v.get("status")])
    return flat.getvalue()


# -- Table IV ----------------------------------------------------------------------------------
def table4_cards(plan) -> str:
    """Training time and instances seen of each Table IV checkpoint, from the checkpoint itself."""
    from camo.checkpoint import read_checkpoint

    from experiments.harness.scores import paper_numbers

    paper = paper_numbers()
    lines = ["", "## Training (from each checkpoint's own record)", "",
             "| method | checkpoint | instances seen | training wall h | hardware | paper training h |", "|---|---|---|---|---|---|"]
    for cell in {c.method.label: c for c in plan.cells}.values():
        path = cell.meta.get("config", {}).get("checkpoint")
        paper_h = paper.get(("table4", cell.method.paper, "", "train_time_s"))
        paper_text = f"{paper_h / 3600:.2f}" if paper_h else ""
        if not path:
            lines.append(f"| {cell.method.label} | {cell.status} | | | | {paper_text} |")
            continue
        data = read_checkpoint(path)
        progress, card = data.get("progress", {}), data.get("card", {})
        lines.append(f"| {cell.method.label} | `{Path(path).name}` | {progress.get('instances', 0):,} | "
                     f"{progress.get('wall_s', 0) / 3600:.2f} | {card.get('hardware', '')} | {paper_text} |")
    return "\n".join(lines) + "\n"


# -- ablation ----------------------------------------------------------------------------------
def ablation_chart(table: list[dict], path: Path) -> Path:
    """Bars of each variant's Gap to CAMO (%) per instance set."""
    sets = list(dict.fromkeys(d["set"] for d in table))
    variants = [m for m in dict.fromkeys(d["method"] for d in table) if m != "CAMO"]
    fig = _figure(6.0, 3.4)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / max(1, len(variants))
    for k, m in enumerate(variants):
        values = [next((d.get("gap_to_camo") for d in table if d["method"] == m and d["set"] == s), None) for s in sets]
        xs = np.arange(len(sets)) + (k - (len(variants) - 1) / 2) * width
        heights = [v if v is not None else 0.0 for v in values]
        bars = ax.bar(xs, heights, width, label=m)
        for bar, v in zip(bars, values):
            ax.annotate("n/a" if v is None else f"{v:.2f}", (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                        ha="center", va="bottom", fontsize=7)
    ax.set_xticks(np.arange(len(sets)), sets)
    ax.set_ylabel("Gap to CAMO (%)")
    ax.axhline(0, color="black", lw=0.8)
    ax.set_title("Ablation: HV gap of each variant to the full CAMO", fontsize=9)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


# -- routes --------------------------------------------------------------------------------------
def _positions(instance, route: list[int], t: float) -> np.ndarray:
    """Where an agent driving ``route`` (depot at both ends) at unit speed is at time ``t``."""
    xy = instance.coords
    path = [0, *route, 0]
    for a, b in zip(path[:-1], path[1:]):
        leg = float(instance.dist[a, b])
        if t <= leg:
            return xy[a] + (xy[b] - xy[a]) * (t / leg if leg > 0 else 1.0)
        t -= leg
    return xy[0]


def write_routes(plan, rows, out: Path) -> list[Path]:
    """The routes of the lambda = [1, 0] and [0, 1] solutions (PNG), an animated GIF of the team
    driving them at unit speed with the clock and each robot's finish, and the routes as JSON."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    row = rows[0]
    if row.status or not row.n:
        raise ValueError(f"routes: no CAMO front for the scenario ({row.status or 'not solved'})")
    cell = plan.cells[0]
    inst = cell.instances[0]
    entry = row.entries[0]
    routes = [routes_from_giant_tour(t, inst.n_agents) for t in entry.info["routes"]]
    picks = {lam: pick(entry.points, lam) for lam in ((1.0, 0.0), (0.0, 1.0))}
    fig = _figure(10, 4.8)
    for k, (lam, i) in enumerate(picks.items()):
        ax = fig.add_subplot(1, 2, k + 1)
        plot_routes(ax, inst, routes[i])
        f1, f2 = evaluate(inst, routes[i])
        ax.set_title(f"lambda = [{lam[0]:g}, {lam[1]:g}]: total {f1:.3f}, makespan {f2:.3f}", fontsize=9)
    png = save_figure(fig, out / "routes.png")
    # the animation: both solutions side by side, one frame per 1/40 of the longer makespan
    lengths = {lam: [float(inst.dist[[0, *r], [*r, 0]].sum()) if r else 0.0 for r in routes[i]] for lam, i in picks.items()}
    horizon = max(max(v) for v in lengths.values())
    frames = 60
    fig = _figure(10, 4.8)
    axes, markers, clocks = [], [], []
    for k, (lam, i) in enumerate(picks.items()):
        ax = fig.add_subplot(1, 2, k + 1)
        plot_routes(ax, inst, routes[i])
        axes.append(ax)
        markers.append(ax.scatter(*np.zeros((2, inst.n_agents)), s=70, c="red", zorder=6, edgecolors="black"))
        clocks.append(ax.text(0.02, 0.02, "", transform=ax.transAxes, fontsize=8, va="bottom"))

    def frame(step: int):
        t = horizon * step / (frames - 1)
        for k, (lam, i) in enumerate(picks.items()):
            pos = np.array([_positions(inst, r, t) for r in routes[i]])
            markers[k].set_offsets(pos)
            done = sum(1 for length in lengths[lam] if length <= t)
            clocks[k].set_text(f"t = {t:.3f} / makespan {max(lengths[lam]):.3f}; robots home: {done}/{inst.n_agents}")
            axes[k].set_title(f"lambda = [{lam[0]:g}, {lam[1]:g}]", fontsize=9)
        return markers + clocks

    anim = FuncAnimation(fig, frame, frames=frames, blit=False)
    gif = out / "routes.gif"
    tmp = gif.with_name(".routes.tmp.gif")
    anim.save(str(tmp), writer=PillowWriter(fps=12))
    tmp.replace(gif)
    data = {"instance": {"name": inst.name, "coords": inst.coords.tolist(), "n_agents": inst.n_agents},
            "config": {**cell.meta, "config": portable_config(cell.meta["config"])}, "front": entry.points.tolist(),
            "picked": {f"{lam[0]:g},{lam[1]:g}": {"routes": routes[i], "objectives": entry.points[i].tolist()}
                       for lam, i in picks.items()}}
    front = ParetoSet(routes=routes, points=entry.points)
    page = _write(out / "routes.html", explorer_html(front, Site.of_instance(inst), REFERENCE_POINTS["N50A3"], (0.5, 0.5)))
    return [png, gif, _write(out / "routes.json", json.dumps(data, indent=1, default=str)), page]



# -- anytime -------------------------------------------------------------------------------------
def first_crossing(curve: list[tuple[float, float]], level: float) -> float | None:
    """The first time at which the piecewise-linear ``(seconds, HV)`` curve (sorted by time) reaches
    ``level`` (linear interpolation between its points), or None if it never does."""
    pts = sorted(curve)
    for (t0, h0), (t1, h1) in zip(pts[:-1], pts[1:]):
        if h0 >= level:
            return t0
        if h1 >= level:
            return t0 + (t1 - t0) * (level - h0) / (h1 - h0)
    return pts[-1][0] if pts and pts[-1][1] >= level else None


def ahead(hv_nsga: float, hv_hybrid: float, hybrid_seconds: float, limit: float) -> str:
    """The anytime table's verdict: "over its limit" where the hybrid ran past ``limit`` by more than 10 %
    (its warm start alone is longer), "tie" within 5e-5 HV, else "yes" / "no" (is the hybrid ahead)."""
    if hybrid_seconds > 1.1 * limit:
        return "over its limit"
    if abs(hv_hybrid - hv_nsga) < 5e-5:
        return "tie"
    return "yes" if hv_hybrid > hv_nsga else "no"


def hv_time_axes(ax, title: str, first: bool, legend: bool = True) -> None:
    """The look of an HV-against-seconds panel (log time axis; the HV label on the ``first`` panel only; its
    own legend unless ``legend`` is False)."""
    ax.set_xscale("log")
    ax.set_xlabel("seconds per instance (one core)")
    if first:
        ax.set_ylabel("mean normalized HV")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=6)


def write_anytime(plan, rows, out: Path) -> tuple[list[Path], str]:
    """HV against mean seconds per instance, per family of methods, on each set of the plan (log time
    axis); returns the PNG and a markdown section: the time at which NSGA-II passes CAMO-IA, and NSGA-II
    from CAMO-LS against NSGA-II under each wall-clock limit (the numbers are in the artefact's CSV)."""
    families: dict[tuple[str, str], list[tuple[float, float, str]]] = defaultdict(list)
    for r in rows:
        if r.status or not r.n:
            continue
        family = r.label.split(" @ ")[0]
        families[(r.set_name, family)].append((float(r.seconds.mean()), float(r.hv.mean()), r.label))
    sets = list(dict.fromkeys(cell.set_name for cell in plan.cells))
    names = sorted({family for _, family in families})
    style = {f: (f"C{i % 10}", "os^Dv"[i // 10 % 5]) for i, f in enumerate(names)}  # one colour + marker per family
    fig = _figure(4.4 * len(sets), 4.5)
    crossings = []
    for k, s in enumerate(sets):
        ax = fig.add_subplot(1, len(sets), k + 1)
        for (set_name, family), pts in sorted(families.items()):
            if set_name != s:
                continue
            pts = sorted(pts)
            color, marker = style[family]
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker + ("-" if len(pts) > 1 else ""), ms=4,
                    color=color, label=family)
        hv_time_axes(ax, s, k == 0)
        nsga, ia = families.get((s, "NSGA-II")), families.get((s, "CAMO-IA"))
        if nsga and ia:
            curve = [(p[0], p[1]) for p in nsga]
            t = first_crossing(curve, ia[0][1])
            crossings.append((s, ia[0][1], ia[0][0], t, t is not None and t == min(curve)[0]))
    png = save_figure(fig, out / "anytime.png")
    lines = ["", "## When NSGA-II passes CAMO-IA", "", "| set | CAMO-IA HV | CAMO-IA s/inst | NSGA-II first reaches it at (s/inst) |",
             "|---|---|---|---|"]
    for s, hv, secs, t, first in crossings:
        when = "never (within its budget)" if t is None else f"{t:.2f}" + (" or sooner (its shortest run is past it)" if first else "")
        lines.append(f"| {s} | {hv:.4f} | {secs:.2f} | {when} |")
    lines += ["", "## Under the same wall-clock limit: NSGA-II from CAMO-LS vs NSGA-II", "",
              "The limit counts the warm start (CAMO-LS): where CAMO-LS alone takes longer, the hybrid's own",
              "seconds exceed the limit, as the seconds column shows.", "",
              "| set | limit s | NSGA-II HV | s/inst | from CAMO-LS HV | s/inst | ahead |", "|---|---|---|---|---|---|---|"]
    at = {(r.set_name, r.label): (float(r.hv.mean()), float(r.seconds.mean())) for r in rows if not r.status and r.n}
    for s in sets:
        for limit in TIME_LIMITS:
            a, b = at.get((s, f"NSGA-II @ {limit:g} s")), at.get((s, f"NSGA-II from CAMO-LS @ {limit:g} s"))
            if a and b:
                lines.append(f"| {s} | {limit:g} | {a[0]:.4f} | {a[1]:.2f} | {b[0]:.4f} | {b[1]:.2f} | {ahead(a[0], b[0], b[1], limit)} |")
    return [png], "\n".join(lines) + "\n"
