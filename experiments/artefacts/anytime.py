"""HV against wall-clock time (beyond the paper): the MOEAs under wall-clock limits, CAMO at several start
counts, NSGA-II warm-started from CAMO-LS, each method's curve per Table I set."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from momtsp_env.plotting import save_figure
from solvers.stop import within_limit

from experiments.artefacts.methods import versus_nsga2_at_its_limit
from experiments.harness.plots import figure, hv_time_axes
from experiments.harness.spec import Artefact, Method

__all__ = ["ARTEFACT", "TIME_LIMITS", "write_anytime", "first_crossing", "ahead"]

#: the wall-clock limits per instance (seconds)
TIME_LIMITS = (0.5, 1.0, 2.0, 4.0, 8.0)
METHODS = (
    tuple(Method(f"NSGA-II @ {t:g} s", "nsga2", {"time_limit": t}) for t in TIME_LIMITS)
    + (Method("NSGA-II", "nsga2"),)
    + tuple(Method(f"MOGLS @ {t:g} s", "mogls", {"time_limit": t}) for t in TIME_LIMITS)
    + (Method("MOGLS", "mogls"),)
    + (
        Method("CAMO K=1", "camo", {"starts": 1}),
        Method("CAMO K=8", "camo", {"starts": 8}),
        Method("CAMO", "camo"),
        Method("CAMO-IA", "camo-ia"),
    )
    + tuple(
        Method(f"NSGA-II from CAMO-LS @ {t:g} s", "nsga2", {"time_limit": t, "init": "camo-ls"}) for t in TIME_LIMITS
    )
    + (
        Method("MOEA/D", "moead"),
        Method("NSGA-III", "nsga3"),
        Method("MO-PARCO", "mo-parco"),
        Method("CAMO-LS", "camo-ls"),
    )
)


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
    if not within_limit(hybrid_seconds, limit):
        return "over its limit"
    if abs(hv_hybrid - hv_nsga) < 5e-5:
        return "tie"
    return "yes" if hv_hybrid > hv_nsga else "no"


def write_anytime(plan, rows, table, out: Path) -> tuple[list[Path], str]:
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
    fig = figure(4.4 * len(sets), 4.5)
    crossings = []
    for k, s in enumerate(sets):
        ax = fig.add_subplot(1, len(sets), k + 1)
        for (set_name, family), pts in sorted(families.items()):
            if set_name != s:
                continue
            pts = sorted(pts)
            color, marker = style[family]
            ax.plot(
                [p[0] for p in pts],
                [p[1] for p in pts],
                marker + ("-" if len(pts) > 1 else ""),
                ms=4,
                color=color,
                label=family,
            )
        hv_time_axes(ax, s, k == 0)
        nsga, ia = families.get((s, "NSGA-II")), families.get((s, "CAMO-IA"))
        if nsga and ia:
            curve = [(p[0], p[1]) for p in nsga]
            t = first_crossing(curve, ia[0][1])
            crossings.append((s, ia[0][1], ia[0][0], t, t is not None and t == min(curve)[0]))
    png = save_figure(fig, out / "anytime.png")
    lines = [
        "",
        "## When NSGA-II passes CAMO-IA",
        "",
        "| set | CAMO-IA HV | CAMO-IA s/inst | NSGA-II first reaches it at (s/inst) |",
        "|---|---|---|---|",
    ]
    for s, hv, secs, t, first in crossings:
        when = (
            "never (within its budget)"
            if t is None
            else f"{t:.2f}" + (" or sooner (its shortest run is past it)" if first else "")
        )
        lines.append(f"| {s} | {hv:.4f} | {secs:.2f} | {when} |")
    lines += [
        "",
        "## Under the same wall-clock limit: NSGA-II from CAMO-LS vs NSGA-II",
        "",
        "The limit counts the warm start (CAMO-LS): where CAMO-LS alone takes longer, the hybrid's own",
        "seconds exceed the limit, as the seconds column shows.",
        "",
        "| set | limit s | NSGA-II HV | s/inst | from CAMO-LS HV | s/inst | ahead (means) | paired test |",
        "|---|---|---|---|---|---|---|---|",
    ]
    tests = {(d["method"], d["set"]): d for d in table}
    at = {(r.set_name, r.label): (float(r.hv.mean()), float(r.seconds.mean())) for r in rows if not r.status and r.n}
    for s in sets:
        for limit in TIME_LIMITS:
            a, b = at.get((s, f"NSGA-II @ {limit:g} s")), at.get((s, f"NSGA-II from CAMO-LS @ {limit:g} s"))
            if a and b:
                test = tests.get((f"NSGA-II from CAMO-LS @ {limit:g} s", s), {}).get(f"vs NSGA-II @ {limit:g} s", "")
                lines.append(
                    f"| {s} | {limit:g} | {a[0]:.4f} | {a[1]:.2f} | {b[0]:.4f} | {b[1]:.2f} | "
                    f"{ahead(a[0], b[0], b[1], limit)} | {test} |"
                )
    return [png], "\n".join(lines) + "\n"


ARTEFACT = Artefact(
    "anytime",
    "HV against wall-clock time (beyond the paper)",
    ("N20A2", "N50A3", "N100A4"),
    METHODS,
    {m.label: 10 for m in METHODS},
    "",
    baseline="NSGA-II",
    section=write_anytime,
    versus=versus_nsga2_at_its_limit,
)
