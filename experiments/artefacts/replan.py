"""Re-planning after events (beyond the paper; ``momtsp reproduce replan``): a robot fails or targets appear
mid-plan, and every method re-plans the rest under wall-clock limits. Written: per size a table of every method's HV,
its gap to the full-budget re-plan and its seconds per re-plan on each scenario, the aim's check, the
neural models on situations against fresh starts, and an animated GIF of one scenario.

The limit of a scenario instance is the best HV over the full-budget MOEAs (MOEA/D, MOGLS, NSGA-II,
NSGA-III at the paper's budgets) on it; a method's gap to it is the mean over instances of
``100 (1 - HV / limit)`` (negative when it beats them).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from momtsp_env import dataset, pick, routes_from_giant_tour
from momtsp_env.atomic import atomic_save
from momtsp_env.events import position_at

from experiments.artefacts.methods import MOEAS
from experiments.harness.scenarios import KINDS, SCENARIO_SETS, SIZES, scenario_events
from experiments.harness.scores import Row
from experiments.harness.spec import Artefact, Method

__all__ = ["ARTEFACT", "REPLAN_LIMITS", "write_replan", "FULL_BUDGET"]

#: the wall-clock limits per re-plan (seconds)
REPLAN_LIMITS = (0.1, 0.5, 2.0)
_EVENT_SETS = tuple(s for s in SCENARIO_SETS if not s.endswith(" start"))
METHODS = (
    (Method("naive repair", "repair", sets=_EVENT_SETS, note="cheapest insertion of the orphaned and new targets"),)
    + tuple(
        Method(f"{m.label} @ {t:g} s", m.solver, {**m.overrides, "time_limit": t}) for m in MOEAS for t in REPLAN_LIMITS
    )
    + tuple(Method(m.label, m.solver, m.overrides, note="full budget: the limit") for m in MOEAS)
    + tuple(
        Method(f"reference (PyVRP) @ {t:g} s", "reference", {"time_limit": t, "time_per_solve": t / 20})
        for t in REPLAN_LIMITS[1:]
    )
    + (
        Method("CAMO K=1", "camo", {"starts": 1}),
        Method("CAMO", "camo"),
        Method("CAMO-LS", "camo-ls"),
        Method("MO-PARCO K=1", "mo-parco", {"starts": 1}),
        Method(
            "MO-PARCO",
            "mo-parco",
            sets=tuple(s for s in SCENARIO_SETS if s.startswith("N50A3")),
            note="K = n at N100A4 takes about a minute per re-plan: N50A3 only",
        ),
    )
)

#: the rows whose best HV per instance is the limit
FULL_BUDGET = tuple(m.label for m in MOEAS)
#: the scenario the GIF shows, the row whose re-plan it drives, and that plan's preference
GIF_SCENARIO, GIF_METHOD, GIF_PREFERENCE = ("N50A3 fail@25%", 0), "NSGA-II", (0.5, 0.5)
NEURAL = ("CAMO K=1", "CAMO", "CAMO-LS", "MO-PARCO K=1", "MO-PARCO")


def _limits(rows: list[Row]) -> dict[tuple[str, str], float]:
    """``{(set, instance): best full-budget HV}``."""
    out: dict[tuple[str, str], float] = {}
    for r in rows:
        if r.label in FULL_BUDGET and r.n and len(r.hv):
            for name, hv in zip(r.names, r.hv):
                out[(r.set_name, name)] = max(out.get((r.set_name, name), -np.inf), float(hv))
    return out


def _summary(rows: list[Row]) -> dict[tuple[str, str], dict]:
    """Per (method, set): mean HV, mean gap to the limit (%), mean seconds, instances."""
    limits = _limits(rows)
    out = {}
    for r in rows:
        if r.status or not r.n or not len(r.hv):
            continue
        gaps = [
            100.0 * (1.0 - hv / limits[(r.set_name, name)])
            for name, hv in zip(r.names, r.hv)
            if limits.get((r.set_name, name), 0) > 0
        ]
        out[(r.label, r.set_name)] = {
            "hv": float(np.mean(r.hv)),
            "std": float(np.std(r.hv, ddof=1)) if r.n > 1 else 0.0,
            "gap": float(np.mean(gaps)) if gaps else None,
            "seconds": float(r.seconds.mean()),
            "n": r.n,
        }
    return out


def _cell(d: dict | None, test: str) -> str:
    """HV ± std, the paired test against the full-budget NSGA-II re-plan, the gap to the limit, the seconds."""
    if d is None:
        return ""
    gap = "" if d["gap"] is None else f" / {d['gap']:+.2f} %"
    return f"{d['hv']:.4f} ± {d['std']:.4f}{' ' + test if test else ''}{gap} / {d['seconds']:.2f} s"


def _section(plan, rows: list[Row], table: list[dict]) -> tuple[str, dict]:
    summary = _summary(rows)
    tests = {(d["method"], d["set"]): d.get("vs NSGA-II", "") for d in table}
    labels = list(dict.fromkeys(c.method.label for c in plan.cells))
    lines = [
        "",
        "## The simulator: HV ± std and its test against NSGA-II's full-budget re-plan / gap to the limit / "
        "seconds per re-plan",
        "",
        "Each robot team executes one plan (greedy for lambda proportional to (1, A) + local search, "
        "`experiments/harness/scenarios.py`) at unit speed; at 25 % or 50 % of its makespan one robot fails or "
        "10 % new targets appear, and each method re-plans the rest. HV of the whole plans (what was travelled "
        "counts), the paper's reference point of the size; gap = 100 (1 - HV / limit), the limit being the best "
        "full-budget MOEA on that instance; seconds on one core (the method's own wall-clock limit where its "
        "label has one; the neural ones run to completion); the test: the paired Wilcoxon test of HV against the "
        "full-budget NSGA-II re-plan of the same situations (the statistics' legend is under the title). `start` "
        "is the fresh plan, for comparison.",
        "",
    ]
    for size in SIZES:
        sets = [f"{size} {kind}" for kind in KINDS]
        if not any(k[1] in sets for k in summary):
            continue
        lines += [f"### {size}", "", "| method | " + " | ".join(k for k in KINDS) + " |", "|---|" + "---|" * len(KINDS)]
        for label in labels:
            cells = [_cell(summary.get((label, s)), tests.get((label, s), "")) for s in sets]
            if any(cells):
                lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines), summary


def _aim(summary: dict) -> str:
    """The aim: at N50A3, a re-plan in <= 0.5 s within 1 % of the full-budget re-plan, beside the repair."""
    events = [f"N50A3 {k}" for k in KINDS if k != "start"]
    lines = [
        "",
        "## The aim: a re-plan in <= 0.5 s within 1 % of the full-budget re-plan (N50A3)",
        "",
        "| method | mean s per re-plan | mean gap to the limit % | worst scenario's gap % | meets the aim |",
        "|---|---|---|---|---|",
    ]
    for label in dict.fromkeys(k[0] for k in summary):
        cells = [summary.get((label, s)) for s in events]
        if any(c is None or c["gap"] is None for c in cells):
            continue
        seconds = float(np.mean([c["seconds"] for c in cells]))
        gaps = [c["gap"] for c in cells]
        if seconds > 2.5 and label not in FULL_BUDGET:
            continue
        meets = "yes" if seconds <= 0.5 and max(gaps) <= 1.0 else "no"
        lines.append(f"| {label} | {seconds:.2f} | {np.mean(gaps):+.2f} | {max(gaps):+.2f} | {meets} |")
    return "\n".join(lines) + "\n"


def _neural(summary: dict) -> str:
    """The shipped neural models' gap to the limit on fresh starts against on situations."""
    lines = [
        "",
        "## The neural models on situations and on fresh starts (gap to the full-budget MOEAs, %)",
        "",
        "| method | size | start | mean over the event scenarios | change |",
        "|---|---|---|---|---|",
    ]
    for label in NEURAL:
        for size in SIZES:
            start = summary.get((label, f"{size} start"))
            events = [summary.get((label, f"{size} {k}")) for k in KINDS if k != "start"]
            events = [e["gap"] for e in events if e is not None and e["gap"] is not None]
            if start is None or start["gap"] is None or not events:
                continue
            mean = float(np.mean(events))
            lines.append(f"| {label} | {size} | {start['gap']:+.2f} | {mean:+.2f} | {mean - start['gap']:+.2f} |")
    return "\n".join(lines) + "\n"


def _along(path: np.ndarray, d: float) -> np.ndarray:
    """The point at distance ``d`` along the polyline ``path: (m, 2)`` (its end past its length)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    ends = np.cumsum(seg)
    if len(seg) == 0 or d >= ends[-1]:
        return path[-1]
    i = int(np.searchsorted(ends, d, side="right"))
    start = ends[i - 1] if i else 0.0
    frac = (d - start) / seg[i] if seg[i] > 0 else 0.0
    return path[i] + frac * (path[i + 1] - path[i])


@dataclass
class _Scene:
    """What the GIF draws: the scenario before the event (``original``, ``old`` plan) and after it
    (``situation``, the re-plan's ``new_paths`` from where each robot stood), and the frames' ``times``."""

    set_name: str
    index: int
    kind: str
    original: object
    old: list
    situation: object
    new_paths: list
    t_event: float
    times: list


_BEFORE_FRAMES, _EVENT_FRAMES = 36, 8  # frames driving the plan, then frames holding the event


def _scene(plan, rows: list[Row]) -> _Scene | None:
    """The GIF's scene: :data:`GIF_SCENARIO` re-planned by :data:`GIF_METHOD` (its pick at
    :data:`GIF_PREFERENCE`); ``None`` when that solve is not cached."""
    set_name, index = GIF_SCENARIO
    row = next((r for r in rows if r.label == GIF_METHOD and r.set_name == set_name and r.n > index), None)
    cell = next((c for c in plan.cells if c.method.label == GIF_METHOD and c.set_name == set_name), None)
    if row is None or cell is None or "routes" not in row.entries[index].info:
        return None
    size, kind = set_name.split(" ")
    situation = cell.situations[index]
    original = dataset(size)[index]
    old, events = scenario_events(original, index, kind)
    t_event = max(e.at for e in events)
    entry = row.entries[index]
    routes = routes_from_giant_tour(
        entry.info["routes"][pick(entry.points, GIF_PREFERENCE)], situation.instance.n_agents
    )
    suffixes = situation.suffixes(routes)
    xy = situation.instance.coords
    new_paths = [np.vstack([situation.point[k][None], xy[[*suffixes[k], 0]]]) for k in range(len(routes))]
    new_end = max(float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for p in new_paths)
    times = (
        list(np.linspace(0, t_event, _BEFORE_FRAMES))
        + [t_event] * _EVENT_FRAMES
        + list(t_event + np.linspace(0, new_end, 40)[1:])
    )
    return _Scene(set_name, index, kind, original, old, situation, new_paths, t_event, times)


def _draw(ax, scene: _Scene, frame: int) -> None:
    """Frame ``frame`` of the GIF on ``ax``: the robots driving the plan, then the executed part dotted and
    the re-plan driven from where each robot stood (a failed robot's cross where it stopped)."""
    t, situation, original = scene.times[frame], scene.situation, scene.original
    xy = situation.instance.coords
    ax.clear()
    after = frame >= _BEFORE_FRAMES
    shown = xy if after else original.coords
    ax.scatter(shown[1:, 0], shown[1:, 1], s=10, c="0.45", zorder=3)
    if after and situation.added:
        ax.scatter(
            xy[list(situation.added), 0],
            xy[list(situation.added), 1],
            s=80,
            marker="*",
            c="gold",
            edgecolors="black",
            lw=0.5,
            zorder=4,
        )
    ax.scatter(xy[0, 0], xy[0, 1], s=80, marker="s", c="black", zorder=4)
    for k in range(len(scene.new_paths)):
        color = f"C{k}"
        if not after:
            path = original.coords[[0, *scene.old[k], 0]]
            ax.plot(path[:, 0], path[:, 1], "-", color=color, lw=1.0, alpha=0.5)
            ax.scatter(*position_at(original, scene.old[k], t)[2], s=60, color=color, zorder=5)
            continue
        done = np.vstack([xy[[0, *situation.executed[k]]], situation.point[k][None]])
        ax.plot(done[:, 0], done[:, 1], ":", color=color, lw=1.0, alpha=0.6)
        if situation.failed[k]:
            ax.scatter(*situation.point[k], s=110, marker="X", c="red", zorder=6)
            continue
        ax.plot(scene.new_paths[k][:, 0], scene.new_paths[k][:, 1], "-", color=color, lw=1.6)
        ax.scatter(*_along(scene.new_paths[k], t - scene.t_event), s=60, color=color, zorder=5)
    what = {
        "fail": f"robot {int(np.flatnonzero(situation.failed)[0]) if situation.failed.any() else '?'} fails",
        "add": f"{len(situation.added)} targets appear",
    }[KINDS[scene.kind][0]]
    stage = (
        "executing the plan"
        if not after
        else (
            f"t = {scene.t_event:.2f}: {what}; re-planned by {GIF_METHOD}"
            if frame < _BEFORE_FRAMES + _EVENT_FRAMES
            else "the re-planned routes"
        )
    )
    ax.set_title(f"{scene.set_name} #{scene.index}, t = {t:.2f}: {stage}", fontsize=8)
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylim(-0.05, 1.05)
    ax.set_aspect("equal")


def _gif(plan, rows: list[Row], out: Path) -> Path | None:
    """Robots driving the plan, the event, and the re-plan driven to the end (:func:`_scene`, :func:`_draw`);
    ``None`` when that solve is not cached."""
    scene = _scene(plan, rows)
    if scene is None:
        return None
    import matplotlib.animation as animation
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.2, 5.2), dpi=80)
    ax = fig.add_subplot(1, 1, 1)
    anim = animation.FuncAnimation(fig, lambda frame: _draw(ax, scene, frame), frames=len(scene.times))
    return atomic_save(out / "replan.gif", lambda tmp: anim.save(tmp, writer=animation.PillowWriter(fps=8)))


def write_replan(plan, rows: list[Row], table, out: Path) -> tuple[list[Path], str]:
    """The simulator's markdown sections and GIF (see the module doc)."""
    section, summary = _section(plan, rows, table)
    text = section + _aim(summary) + _neural(summary)
    gif = _gif(plan, rows, out)
    if gif is not None:
        text += (
            f"\n![one scenario]({gif.name})\n\n`{gif.name}`: {GIF_SCENARIO[0]} #{GIF_SCENARIO[1]}, the robots driving "
            f"the plan, the event, and {GIF_METHOD}'s re-plan (its pick at lambda = {GIF_PREFERENCE}) driven to the end.\n"
        )
    return ([gif] if gif is not None else []), text


ARTEFACT = Artefact(
    "replan",
    "Re-planning after events: a robot fails or targets appear (beyond the paper)",
    SCENARIO_SETS,
    METHODS,
    {},
    "",
    baseline="NSGA-II",
    keep_routes=True,
    section=write_replan,
)
