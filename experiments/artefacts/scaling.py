"""Scaling to 1,000 targets (beyond the paper; ``momtsp reproduce scaling``). Written: each method's seconds
and peak memory at its default budget against n with fitted exponents, HV under equal wall-clock
limits, and the smallest (n, limit) at which a neural or hybrid method is ahead of NSGA-II.

Seconds: where every solve of a method's default-budget row (on every size) was timed with a speed
index, the seconds on the reference machine of :mod:`experiments.speed` (solves made in different
sessions then compare); otherwise the raw seconds, and the table says so.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import matplotlib.ticker
import numpy as np

from momtsp_env import STANDARD_DATASETS

from momtsp_env.plotting import save_figure
from solvers.stop import within_limit

from experiments.artefacts.methods import DEFAULT_MOEAS, EXACT, PAPER_BUDGET, REFERENCE, versus_nsga2_at_its_limit
from experiments.harness.plots import figure, hv_time_axes
from experiments.harness.scores import Row
from experiments.harness.spec import Artefact, Method
from experiments.speed import normalised_seconds

__all__ = [
    "ARTEFACT",
    "EXPECTED_EXPONENTS",
    "fit_exponent",
    "write_scaling",
    "crossing",
    "within_expected",
    "best_within",
]

#: sizes from the paper's to 1,000 targets (issue 27), and the wall-clock limits per instance
SCALING_SETS = ("N20A2", "N50A3", "N100A4", "N200A4", "N500A10", "N1000A20")
SCALING_LIMITS = (1.0, 10.0, 60.0)
_SCALING_DEFAULTS = DEFAULT_MOEAS + (
    Method("CAMO", "camo"),
    Method("MO-PARCO", "mo-parco"),
    Method("CAMO-LS", "camo-ls"),
    REFERENCE,
    EXACT,
)
#: the methods under each limit; the MOEAs at their default budget, which gives a time limit alone the say
#: (they run until it), the others stop early where everything they would do fits (CAMO: all preferences at
#: K = n; CAMO-LS: all at K = 1)
_TIMED = (
    ("NSGA-II", "nsga2", {}),
    ("MOGLS", "mogls", {}),
    ("CAMO", "camo", {}),
    ("MO-PARCO", "mo-parco", {}),
    ("CAMO-LS", "camo-ls", {}),
    ("reference (PyVRP)", "reference", {}),
)
SCALING_METHODS = (
    _SCALING_DEFAULTS
    + tuple(
        Method(
            f"{label} @ {t:g} s",
            solver,
            {**extra, "time_limit": t} | ({"time_per_solve": t / 20} if solver == "reference" else {}),
        )
        for label, solver, extra in _TIMED
        for t in SCALING_LIMITS
    )
    + (
        Method(
            "NSGA-II x10",
            "nsga2",
            {**PAPER_BUDGET, "n_gen": 40000},
            note="10x the paper's generations at every size: the longest run, for the best-known front",
        ),
    )
)
#: what the scaling artefact leaves out on purpose, and why (printed under its tables)
SCALING_NOT_PLANNED = (
    "MO-PARCO at its default budget (K = n) on N500A10 and N1000A20: every agent queries the "
    "nodes at every step, 20 x CAMO's attention at N1000A20; one chunk of 2 preferences x 1,000 "
    "starts ran 18 min on one core without finishing (2026-12-18): about a day per instance. Its "
    "rows under the time limits run."
)
#: the families whose crossing with NSGA-II the scaling artefact looks for (neural and hybrid)
NEURAL_FAMILIES = ("CAMO", "MO-PARCO", "CAMO-LS")
#: instances per (method, set): 3 per set (5 for the cheap defaults up to n = 200, most already in the cache
#: from Tables I and II); CAMO at its default K = n decodes n rollouts per preference, about 1.7 h per
#: instance at n = 1,000 on one core: 1 instance at n >= 500; MO-PARCO's default moves every agent's query
#: at each step (20 x CAMO's attention at N1000A20): one chunk of 2 preferences x 1,000 starts ran 18 min
#: without finishing (2026-12-18), about a day per instance: not planned at n >= 500
SCALING_COUNTS = {m.label: 3 for m in SCALING_METHODS}
SCALING_COUNTS.update(
    {
        m.label: {"N20A2": 5, "N50A3": 5, "N100A4": 5, "N200A4": 5, "N500A10": 3, "N1000A20": 3}
        for m in DEFAULT_MOEAS + (Method("CAMO-LS", "camo-ls"),)
    }
)
SCALING_COUNTS.update(
    {
        "CAMO": {"N20A2": 5, "N50A3": 5, "N100A4": 5, "N200A4": 5, "N500A10": 1, "N1000A20": 1},
        "MO-PARCO": {"N20A2": 5, "N50A3": 5, "N100A4": 5, "N200A4": 5, "N500A10": 0, "N1000A20": 0},
    }
)
#: the equal-time verdicts the README states (NSGA-II against CAMO and CAMO-LS) need more than 3 instances: a
#: two-sided Wilcoxon test cannot reach p < 0.05 below 6 pairs, nor after Holm's correction over the scaling
#: table below about 11; 12 instances for those three under 1 s on every size, under 10 s from N100A4 on and
#: under 60 s at N1000A20 (issue 42)
DECIDED = {1.0: SCALING_SETS, 10.0: ("N100A4", "N200A4", "N500A10", "N1000A20"), 60.0: ("N1000A20",)}
SCALING_COUNTS.update(
    {
        f"{family} @ {t:g} s": {s: 12 if s in sets else 3 for s in SCALING_SETS}
        for family in ("NSGA-II", "CAMO", "CAMO-LS")
        for t, sets in DECIDED.items()
    }
)

#: what each solver's seconds at its default budget must grow as with n (agents grow with n too: 2 .. 20)
EXPECTED_EXPONENTS = {
    "nsga2": (
        "1-2",
        "fixed generations of O(pop n) variation and a local search whose depth grows with n beyond "
        "100 targets (the scaled budget); sorting independent of n",
    ),
    "nsga3": ("1-2", "as NSGA-II"),
    "moead": ("1-2", "as NSGA-II"),
    "mogls": ("1-2", "fixed iterations of O(n) crossover and a local search as deep as NSGA-II's"),
    "camo": ("3", "K = n starts x (n + A) steps x attention over n nodes"),
    "mo-parco": ("3", "as CAMO (parallel moves: fewer steps where agents share the work)"),
    "camo-ls": ("2", "one rollout per preference: (n + A) steps x n nodes; the local search to a local optimum"),
    "reference": ("0-2", "fixed PyVRP seconds per bound; the tour split is O(n^2) per bound"),
    "exact": ("exp", "Held-Karp subsets: refused above 20 targets"),
}


def within_expected(slopes: list[float | None], expected: str, slack: float = 0.1) -> str:
    """'yes' where every fitted slope is at most the expected exponent's upper end plus ``slack`` (noise of
    a few sizes), 'no' where one is above, '' where nothing is fitted or nothing numeric is expected."""
    fitted = [x for x in slopes if x is not None]
    try:
        upper = float(expected.split("-")[-1])
    except ValueError:
        return ""
    if not fitted:
        return ""
    return "yes" if max(fitted) <= upper + slack else f"no ({max(fitted):.2f} > {upper:g})"


def best_within(measured: list[Row], set_name: str, limit: float) -> Row | None:
    """The measured row of ``set_name`` with the highest mean HV among those whose mean seconds per instance
    are within 1.1 x ``limit`` (limit rows and default budgets alike)."""
    fits = [r for r in measured if r.set_name == set_name and within_limit(float(r.seconds.mean()), limit)]
    return max(fits, key=lambda r: float(r.hv.mean()), default=None)


def _family(label: str) -> str:
    return label.split(" @ ")[0]


def _limit(label: str) -> float | None:
    return float(label.split(" @ ")[1].split()[0]) if " @ " in label else None


def _size(set_name: str) -> int:
    return STANDARD_DATASETS[set_name].n


def fit_exponent(sizes: list[int], seconds: list[float]) -> float | None:
    """The slope of log(seconds) against log(n) (least squares), None with fewer than 3 sizes."""
    if len(sizes) < 3:
        return None
    return float(np.polyfit(np.log(sizes), np.log(np.maximum(seconds, 1e-9)), 1)[0])


def _row_seconds(row: Row, normalised: bool) -> float:
    if normalised:
        return float(np.mean([normalised_seconds(e.seconds, e.info) for e in row.entries]))
    return float(row.seconds.mean())


def _peak(entries: list) -> str:
    """The largest process peak (MiB) over ``entries`` (cached solves) and, where recorded, the most a solve
    added to what was resident when it began (``+``)."""
    peaks = [e.info["peak_rss_mib"] for e in entries if "peak_rss_mib" in e.info]
    if not peaks:
        return ""
    own = [e.info["peak_rss_mib"] - e.info["start_rss_mib"] for e in entries if "start_rss_mib" in e.info]
    return f"{max(peaks):.0f}" + (f" (+{max(own):.0f})" if own else "")


def _exact_refusal() -> str:
    """What the exact solver says to the largest instance (it refuses before any work)."""
    from momtsp_env import dataset
    from solvers import get_solver

    try:
        get_solver("exact").solve(dataset("N1000A20", num=1)[0])
    except ValueError as exc:
        return f"refused (`{exc}`)"
    return "solved (not refused)"


def crossing(
    at: dict[tuple[str, str, float], tuple[float, float]], sets: list[str]
) -> list[tuple[str, float, str, float, float]]:
    """Every (set, limit, family, its HV, NSGA-II's HV) where a neural or hybrid family's HV under a limit
    is above NSGA-II's under the same limit, with its own seconds within 1.1 x the limit or within NSGA-II's
    own seconds there (where one generation overruns the limit, taking no longer than NSGA-II is equal
    time); sorted by n, then limit. ``at``: (set, family, limit) -> (mean HV, mean seconds)."""
    out = []
    for s in sorted(sets, key=_size):
        for limit in SCALING_LIMITS:
            base = at.get((s, "NSGA-II", limit))
            if base is None:
                continue
            for family in NEURAL_FAMILIES:
                own = at.get((s, family, limit))
                if own and (within_limit(own[1], limit) or own[1] <= base[1]) and own[0] > base[0]:
                    out.append((s, limit, family, own[0], base[0]))
    return out


def write_scaling(plan, rows: list[Row], table, out: Path) -> tuple[list[Path], str]:
    """The scaling sections (markdown) and ``scaling_time.png`` (seconds against n, log-log) and
    ``scaling_hv.png`` (HV against seconds, one panel per n; the default budgets' markers are the means
    over the instances the limits measured, so that every point of a panel averages the same ones)."""
    sets = [s for s in plan.artefact.sets if any(r.set_name == s and r.n for r in rows)]
    solver_of = {c.method.label: c.method.solver for c in plan.cells}
    measured = [r for r in rows if not r.status and r.n]
    by_label: dict[str, dict[str, Row]] = defaultdict(dict)  # the default budgets' rows
    for r in measured:
        if _limit(r.label) is None:
            by_label[r.label][r.set_name] = r
    at: dict[tuple[str, str, float], tuple[float, float]] = {}  # (set, family, limit) -> (mean HV, mean seconds)
    for r in measured:
        limit = _limit(r.label)
        if limit is not None:
            at[(r.set_name, _family(r.label), limit)] = (float(r.hv.mean()), float(r.seconds.mean()))
    seconds, curves = _seconds_section(sets, by_label, solver_of)
    tests = {(d["method"], d["set"]): d for d in table}
    text = (
        seconds
        + _memory_section(sets, by_label, measured)
        + _hv_section(sets, measured, tests)
        + _best_section(sets, measured, tests)
        + _ahead_section(sets, at, tests)
    )
    files = [_time_figure(curves, out / "scaling_time.png"), _hv_figure(measured, sets, out / "scaling_hv.png")]
    return files, "\n".join(text) + "\n"


def _seconds_section(
    sets: list[str], by_label: dict[str, dict[str, Row]], solver_of: dict[str, str]
) -> tuple[list[str], dict[str, list[tuple[int, float]]]]:
    """The default budgets' seconds against n with fitted exponents (markdown lines), and each row's curve."""
    lines = [
        "",
        "## Default budgets: seconds per instance against n",
        "",
        "Mean seconds per instance, one core; `ref`: every solve of the row timed with a speed index, so the "
        "seconds are the reference machine's (comparable across sessions); `raw`: some were not, so the raw seconds "
        "(the CPU column of the tables above says where). Exponent: the least-squares slope of log seconds against "
        "log n over the sizes measured (and over n >= 200 where three of them were).",
        "",
        "| method | "
        + " | ".join(f"n={_size(s)}" for s in sets)
        + " | seconds | exponent | n >= 200 | expected | within | why |",
        "|---|" + "---|" * len(sets) + "---|---|---|---|---|---|",
    ]
    curves = {}
    for label, cells in by_label.items():
        normalised = all(normalised_seconds(e.seconds, e.info) is not None for r in cells.values() for e in r.entries)
        pts = sorted((_size(s), _row_seconds(r, normalised)) for s, r in cells.items())
        curves[label] = pts
        slope = fit_exponent([p[0] for p in pts], [p[1] for p in pts])
        large = [p for p in pts if p[0] >= 200]
        slope_large = fit_exponent([p[0] for p in large], [p[1] for p in large])
        expected, why = EXPECTED_EXPONENTS.get(solver_of[label], ("", ""))
        cellv = {_size(s): f"{_row_seconds(r, normalised):.3g} ({r.n})" for s, r in cells.items()}
        lines.append(
            f"| {label} | "
            + " | ".join(cellv.get(_size(s), "") for s in sets)
            + f" | {'ref' if normalised else 'raw'} | {'' if slope is None else f'{slope:.2f}'} | "
            f"{'' if slope_large is None else f'{slope_large:.2f}'} | {expected} | "
            f"{within_expected([slope, slope_large], expected)} | {why} |"
        )
    lines += [
        "",
        "(instances measured in brackets; within: every fitted exponent at most the expected one + 0.1)",
        "",
        f"exact beyond N20A2: {_exact_refusal()}",
        "",
        f"Not planned: {SCALING_NOT_PLANNED}",
        "",
    ]
    return lines, curves


def _memory_section(sets: list[str], by_label: dict[str, dict[str, Row]], measured: list[Row]) -> list[str]:
    """Peak memory per solve at the default budgets and under the limits (markdown lines)."""
    lines = [
        "## Peak memory per solve (MiB)",
        "",
        "The largest resident memory of the process over the row's solves (the process's whole footprint: "
        "interpreter, libraries, loaded models, pages earlier solves in the same worker freed but kept, and the "
        "solve's own arrays; `experiments/memory.py`), and in brackets the most one solve added to what was "
        "resident when it began (its own need). Blank: solved before peaks were recorded.",
        "",
        "| method | " + " | ".join(f"n={_size(s)}" for s in sets) + " |",
        "|---|" + "---|" * len(sets),
    ]
    for label, cells in by_label.items():
        peaks = {s: _peak(r.entries) for s, r in cells.items()}
        lines.append(f"| {label} | " + " | ".join(peaks.get(s, "") for s in sets) + " |")
    limited: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))  # family -> set -> its limit solves
    for r in measured:
        if _limit(r.label) is not None and _peak(r.entries):
            limited[_family(r.label)][r.set_name] += r.entries
    lines += [
        "",
        "Under the wall-clock limits (the largest over the 1 / 10 / 60 s rows; MO-PARCO has no default-budget "
        "row at n >= 500):",
        "",
        "| method | " + " | ".join(f"n={_size(s)}" for s in sets) + " |",
        "|---|" + "---|" * len(sets),
    ]
    for family, cells in limited.items():
        lines.append(f"| {family} | " + " | ".join(_peak(cells[s]) if s in cells else "" for s in sets) + " |")
    return lines


def _test_cell(tests: dict, label: str, set_name: str) -> str:
    """The row's paired test against NSGA-II under its limit (``experiments.harness.stats``), as the tables print it."""
    return tests.get((label, set_name), {}).get(f"vs {versus_nsga2_at_its_limit(label)[0]}", "")


def _gap_cell(tests: dict, label: str, set_name: str) -> str:
    """The row's Gap % to the best-known fronts from the table's dicts (blank where it has none)."""
    g = tests.get((label, set_name), {}).get("gap_to_best")
    return "" if g is None else f"{g:.2f}"


def _hv_section(sets: list[str], measured: list[Row], tests: dict) -> list[str]:
    """HV under each wall-clock limit, per size (markdown lines); ``tests``: the table's dicts by (label, set)."""
    families = list(dict.fromkeys(_family(r.label) for r in measured if _limit(r.label) is not None))
    lines = [
        "",
        "## HV under equal wall-clock limits per instance",
        "",
        "Mean normalized HV (reference points: `momtsp_env.REFERENCE_POINTS`), mean seconds per instance in "
        "brackets (a method whose whole work fits sooner stops sooner; a first chunk longer than the limit "
        "overruns it), Gap % to the best-known front (the union of every cached front of the instance, "
        "NSGA-II x10 among them, frozen: `momtsp fronts`), and the row's paired test against NSGA-II under the same limit (`n=3` alone: too "
        "few instances for a test, so no verdict; the statistics' legend is under the title).",
        "",
    ]
    for s in sets:
        lines += [
            f"### {s}",
            "",
            "| method | " + " | ".join(f"{t:g} s" for t in SCALING_LIMITS) + " |",
            "|---|" + "---|" * len(SCALING_LIMITS),
        ]
        for family in families:
            parts = []
            for t in SCALING_LIMITS:
                row = next((r for r in measured if r.set_name == s and r.label == f"{family} @ {t:g} s"), None)
                if row is None:
                    parts.append("")
                    continue
                g = _gap_cell(tests, row.label, s)
                std = f" ± {row.hv.std(ddof=1):.4f}" if row.n > 1 else ""
                test = "" if family == "NSGA-II" else f", vs NSGA-II: {_test_cell(tests, row.label, s)}"
                parts.append(
                    f"{row.hv.mean():.4f}{std} ({row.seconds.mean():.1f} s, {g + ' %' if g else ''}, n={row.n}{test})"
                )
            lines.append(f"| {family} | " + " | ".join(parts) + " |")
        lines.append("")
    return lines


def _best_section(sets: list[str], measured: list[Row], tests: dict) -> list[str]:
    """The best row within 60 s per instance, per size (markdown lines)."""
    tenfold = {s: next((r.n for r in measured if r.set_name == s and r.label == "NSGA-II x10"), 0) for s in sets}
    lines = [
        "## The best method within 60 s per instance",
        "",
        "Per size, the row with the highest mean HV among those taking at most 66 s per instance (limit rows and "
        "default budgets), its Gap to the best-known front and how many instances of the set the 10x-budget "
        "NSGA-II run (40,000 generations) adds to that front. Aim (#27): within 1 % at N1000A20.",
        "",
        "| set | method | HV | s/inst | Gap best % | NSGA-II x10 instances |",
        "|---|---|---|---|---|---|",
    ]
    for s in sets:
        row = best_within(measured, s, 60.0)
        if row is not None:
            lines.append(
                f"| {s} | {row.label} | {row.hv.mean():.4f} | {row.seconds.mean():.1f} | "
                f"{_gap_cell(tests, row.label, s)} | {tenfold[s]} |"
            )
    lines.append("")
    return lines


def _ahead_section(sets: list[str], at: dict[tuple[str, str, float], tuple[float, float]], tests: dict) -> list[str]:
    """Where a neural or hybrid method's mean HV is ahead of NSGA-II's at equal time, with the paired test that
    says whether the instances decide it (markdown lines)."""
    ahead = crossing(at, sets)
    lines = ["## Where a neural or hybrid method is ahead of NSGA-II at equal time", ""]
    if ahead:
        s, t, family, hv, base = ahead[0]
        first = _test_cell(tests, f"{family} @ {t:g} s", s)
        decided = [a for a in ahead if _test_cell(tests, f"{a[2]} @ {a[1]:g} s", a[0]).startswith("+")]
        lines += [
            f"The smallest n (then limit) measured where the mean HV is ahead: {s} at {t:g} s: {family} {hv:.4f} "
            f"against NSGA-II {base:.4f} (paired test: {first}; a `+` decides it, `≈` does not, `n=k` alone means "
            f"too few instances to test)."
        ]
        if decided:
            s, t, family, hv, base = decided[0]
            lines += [
                "",
                f"The smallest where the paired test decides it: **{s} at {t:g} s: {family} {hv:.4f} against "
                f"NSGA-II {base:.4f} ({_test_cell(tests, f'{family} @ {t:g} s', s)})**.",
            ]
        else:
            lines += ["", "At no (n, limit) does the paired test decide it."]
        lines += [
            "",
            "Every (set, limit) where one is ahead in the mean:",
            "",
            "| set | limit | method | HV | NSGA-II HV | paired test |",
            "|---|---|---|---|---|---|",
        ]
        lines += [
            f"| {a} | {b:g} s | {c} | {d:.4f} | {e:.4f} | {_test_cell(tests, f'{c} @ {b:g} s', a)} |"
            for a, b, c, d, e in ahead
        ]
    else:
        biggest = max(sets, key=_size) if sets else "none"
        lines.append(
            f"None: at no size measured (up to {biggest}) and no limit is a neural or hybrid method's HV above "
            f"NSGA-II's under the same limit (within 1.1 x the limit or NSGA-II's own seconds)."
        )
    return lines


def _time_figure(curves: dict[str, list[tuple[int, float]]], path: Path) -> Path:
    fig = figure(7.6, 4.5)
    ax = fig.add_axes((0.1, 0.12, 0.62, 0.84))
    for i, (label, pts) in enumerate(sorted(curves.items())):
        ax.plot(
            [p[0] for p in pts], [p[1] for p in pts], "os^Dv<>p"[i % 8] + "-", ms=4, label=label, color=f"C{i % 10}"
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    sizes = sorted({p[0] for pts in curves.values() for p in pts})
    ax.set_xticks(sizes, [str(n) for n in sizes])
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.set_xlabel("targets n")
    ax.set_ylabel("seconds per instance at the default budget (one core)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)  # beside, never on the data
    return save_figure(fig, path)


def _hv_figure(measured: list[Row], sets: list[str], path: Path) -> Path:
    fig = figure(4.0 * max(1, len(sets)), 4.2)
    names = sorted({_family(r.label) for r in measured})
    style = {f: (f"C{i % 10}", "os^Dv<>p"[i % 8]) for i, f in enumerate(names)}
    for k, s in enumerate(sets):
        ax = fig.add_subplot(1, len(sets), k + 1)
        for family in names:
            rows = sorted(
                (r for r in measured if r.set_name == s and _family(r.label) == family), key=lambda r: r.seconds.mean()
            )
            timed = [r for r in rows if _limit(r.label) is not None]
            color, marker = style[family]
            common = {name for r in measured if r.set_name == s and _limit(r.label) is not None for name in r.names}
            if timed:
                ax.plot(
                    [r.seconds.mean() for r in timed],
                    [r.hv.mean() for r in timed],
                    marker + "-",
                    ms=4,
                    color=color,
                    label=family,
                )
            for r in rows:
                if _limit(r.label) is None:  # the default budget (and x10): an open marker, on the limits' instances
                    keep = [i for i, name in enumerate(r.names) if not common or name in common]
                    if keep:
                        ax.plot(
                            [r.seconds[keep].mean()],
                            [r.hv[keep].mean()],
                            marker,
                            ms=7,
                            mfc="none",
                            color=color,
                            label=None if timed else family,
                        )
        for t in SCALING_LIMITS:
            ax.axvline(t, color="0.8", lw=0.6, zorder=0)
        hv_time_axes(ax, s, k == 0, legend=False)
    handles = {}
    for ax in fig.axes:  # one legend for all panels, beside the last, never on the data
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    if handles:
        fig.axes[-1].legend(
            handles.values(), handles.keys(), fontsize=7, loc="upper left", bbox_to_anchor=(1.03, 1.0), borderaxespad=0
        )
    return save_figure(fig, path)


ARTEFACT = Artefact(
    "scaling",
    "Scaling to 1,000 targets: time, memory and HV under equal wall-clock limits (beyond the paper)",
    SCALING_SETS,
    SCALING_METHODS,
    SCALING_COUNTS,
    "",
    baseline="NSGA-II",
    section=write_scaling,
    versus=versus_nsga2_at_its_limit,
)
