"""A fleet's plan files, each format's writer beside its reader: ``routes.json`` (every solution of a front)
and ``pick.json`` (the one a dispatcher runs), written by ``momtsp solve --export`` and read back by
``momtsp replan``, and the events file ``momtsp replan`` reads (what happened since).

The plan is ``routes.json`` (with the solution's index) or ``pick.json`` of the same site. The events
file is JSON, times in the site file's units of distance (robots drive at unit speed), or as a
fraction of the plan's makespan::

    {"events": [
        {"time": 120.0, "fail": 1},
        {"fraction": 0.5, "add": [{"id": "T51", "x": 40.0, "y": 12.5}]}
    ]}

``fail`` names a robot by its index (``agent`` in ``routes.json``); ``add`` gives new targets with ids
that the site does not use yet. The robots in service drive the plan up to the last event, a failed
robot stops where it was when it failed (:func:`momtsp_env.situation_after`), and the chosen method
re-plans the rest. Every entry is checked before any solving; an error names the file, the entry and
the rule.
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path

import numpy as np

from momtsp_env import Failure, NewTargets, Site, Situation, check_routes, route_lengths, situation_after
from momtsp_env.events import check_events, plan_end, situation_end
from momtsp_env.sites import read_id, read_json, read_number
from solvers import ParetoSet

__all__ = [
    "routes_document",
    "pick_document",
    "read_plan",
    "read_events",
    "situation_of",
    "MANIFEST",
    "EXPORT_FILES",
    "UNFINISHED",
    "manifest_document",
    "exported_names",
    "check_exported",
]

#: the export's manifest, written last: every file it wrote with its sha256
MANIFEST = "export.json"
#: the marker an export writes first and removes last: a folder holding it is a half-written export
UNFINISHED = ".export-unfinished"


def manifest_document(files: dict[str, bytes]) -> dict:
    """The manifest of an export of ``files`` (name -> contents)."""
    return {
        "format": "momtsp export",
        "files": {name: hashlib.sha256(data).hexdigest() for name, data in files.items()},
    }


#: every file name an export writes; an export removes or overwrites no other name
EXPORT_FILES = ("front.csv", "routes.json", "front.png", "front.html", "pick.json")


def _listed(path: Path, what: str) -> list[str]:
    """The file names the manifest or marker ``path`` lists (none where it is absent, unreadable or not of
    the form ``{"files": {...}}``); a listed name that is not a plain file name (a path such as
    ``../notes.txt``, an absolute one, a dot name) is refused: such a file was edited by hand."""
    try:
        doc = read_json(path, what) if path.is_file() else {}
    except ValueError:  # empty or not JSON: it lists nothing, and the next export writes it anew
        doc = {}
    files = doc.get("files") if isinstance(doc, dict) else None
    names = [str(name) for name in files] if isinstance(files, (dict, list)) else []
    for name in names:
        if (
            not name
            or name in (MANIFEST, UNFINISHED)
            or name != Path(name).name
            or name.startswith(".")
            or "\\" in name
        ):
            raise ValueError(
                f"{path}: lists {name!r}, which is not a file an export writes (a plain name, not a path or a "
                f"dot name; an export writes {', '.join(EXPORT_FILES)}): was it edited? remove {path.name} and "
                f"export again"
            )
    return names


def exported_names(folder: Path) -> set[str]:
    """The export's own file names (:data:`EXPORT_FILES`) that exports wrote into ``folder``: those its
    manifest lists, and those an unfinished export (its marker lists them) was writing; empty for a folder
    no export wrote. A name outside :data:`EXPORT_FILES` is never returned, so never removed.

    Raises:
        ValueError: the manifest or marker lists a name that is not a plain file name."""
    names: set[str] = set()
    for path, what in ((folder / MANIFEST, "manifest"), (folder / UNFINISHED, "unfinished export's marker")):
        names |= set(_listed(path, what))
    return names & set(EXPORT_FILES)


def check_exported(path: Path) -> None:
    """Refuse a plan file of an export that was not finished (killed while writing), or one that differs from
    what its folder's export wrote (a file of another export beside it); a plan file outside an export folder
    (no manifest there) passes."""
    folder = path.parent
    if (folder / UNFINISHED).exists():
        raise ValueError(
            f"{path}: the export into {folder} did not finish (it holds {UNFINISHED}: killed while "
            f"writing?); export the plan again"
        )
    if not (folder / MANIFEST).is_file():
        return
    doc = read_json(folder / MANIFEST, "manifest")
    listed = doc.get("files") if isinstance(doc, dict) else None
    digest = listed.get(path.name) if isinstance(listed, dict) else None
    if digest != hashlib.sha256(path.read_bytes()).hexdigest():
        raise ValueError(
            f"{path}: is not the file the export in {folder} wrote (its {MANIFEST} lists another, or is not "
            f'{{"files": {{name: sha256}}}}); a file of another export? export the plan again'
        )


def routes_document(front: ParetoSet, site: Site, situation: Situation | None = None) -> dict:
    """``routes.json``: every solution of ``front`` (solved on ``site.instance``) with its f1, f2 and per agent
    the ordered stops (``site``'s names, depot at both ends) and the length, in the file's units. From a
    ``situation`` (a re-plan) each agent also says how many of its stops were already ``executed`` and
    whether it ``failed`` (a failed robot's stops end where it stopped: at the depot when it failed there),
    lengths count what was travelled,
    and ``"situation"`` says when it was re-planned, where each robot stood and which targets were added:
    what :func:`read_situation` needs to re-plan it again."""
    instance, names, scale = site.instance, list(site.names), site.scale
    if len(names) != instance.n + 1:
        raise ValueError(f"names must give the depot and every node ({instance.n + 1}), got {len(names)}")
    if situation is None:
        lengths = [route_lengths(instance.dist, routes) for routes in front.routes]
    else:
        lengths = [situation.lengths(situation.suffixes(routes)) for routes in front.routes]

    def agent(a: int, route, length: float) -> dict:
        failed = situation is not None and bool(situation.failed[a])
        home = not failed or situation.node[a] == 0  # a failed robot already at the dock ends there
        stops = [names[0], *(names[v] for v in route)] + ([names[0]] if home and route else [])
        entry = {"agent": a, "stops": stops, "length": float(length * scale)}
        if situation is not None:
            entry.update(executed=len(situation.executed[a]), failed=failed)
        return entry

    solutions = [
        {
            "solution": i,
            "f1": float(front.points[i][0] * scale),
            "f2": float(front.points[i][1] * scale),
            "agents": [agent(a, route, lengths[i][a]) for a, route in enumerate(routes)],
        }
        for i, routes in enumerate(front.routes)
    ]
    doc = {"instance": instance.name, "n_agents": instance.n_agents, "solutions": solutions}
    if situation is not None:
        doc["situation"] = _situation_block(site, situation)
    return doc


def _situation_block(site: Site, situation: Situation) -> dict:
    """When a re-plan was made, where each robot stood and what it had driven, and the added targets, in
    the file's units."""
    file_xy = situation.point * site.scale + site.origin
    robots = [
        {
            "agent": k,
            "at": site.names[int(node)] if node >= 0 else file_xy[k].tolist(),
            "travelled": float(situation.travelled[k] * site.scale),
        }
        for k, node in enumerate(situation.node)
    ]
    return {
        "time": None if situation.time is None else float(situation.time * site.scale),
        "robots": robots,
        "added": [
            {"id": site.names[v], "x": float(site.coords[v][0]), "y": float(site.coords[v][1])} for v in situation.added
        ],
    }


def pick_document(routes: dict, index: int, preference) -> dict:
    """``pick.json``: solution ``index`` of the ``routes.json`` document ``routes`` and the preference that
    picked it (and a re-plan's situation)."""
    extra = {"situation": routes["situation"]} if "situation" in routes else {}
    return {"preference": list(map(float, preference)), **routes["solutions"][index], **extra}


def read_plan(
    path: str | os.PathLike, site: Site, solution: int | None = None
) -> tuple[Site, list[list[int]], Situation | None]:
    """The plan in ``path`` (a ``pick.json``, or a ``routes.json`` and the index of its ``solution``, needed
    when it holds several): ``(site, routes, situation)``. ``routes`` are node ids of the returned site. A
    plan ``momtsp solve --export`` wrote: ``site`` itself, the routes from the depot, no situation. A
    re-plan ``momtsp replan --export`` wrote (its ``"situation"``): the site with the targets it added, the
    whole routes (executed stops first; a failed robot's end where it stopped), and the situation it was
    re-planned in (its time, where each robot stood): the next events are driven on from there.

    Raises:
        ValueError: naming the file and entry when the plan does not match the site (another agent
            count, an unknown stop, a route that does not start and end at the depot, a target missed
            or visited twice, lengths that are not the site's).
    """
    path = Path(path)
    doc = read_json(path, "plan")
    check_exported(path)
    doc = _solution(path, doc, solution)
    agents = doc.get("agents") if isinstance(doc, dict) else None
    if not isinstance(agents, list):
        raise ValueError(f'{path}: a plan has "agents": [{{"agent": k, "stops": [...]}}, ...] (momtsp solve --export)')
    a = site.instance.n_agents
    if len(agents) != a:
        raise ValueError(f"{path}: the plan has {len(agents)} agents but the site is solved with {a} (--agents)")
    block = doc.get("situation")
    if block is not None:
        site = _with_added(path, site, block)
    routes = [_route(path, site, k, entry, block is not None) for k, entry in enumerate(agents)]
    try:
        check_routes(routes, site.instance.n, a)  # a re-plan's whole routes too: every target once
    except ValueError as exc:
        raise ValueError(f"{path}: the plan does not match the site {site.source}: {exc}") from None
    if block is None:
        _check_lengths(path, site, agents, site.user_lengths(routes))
        return site, routes, None
    situation = _situation(path, site, agents, routes, block)
    _check_lengths(path, site, agents, site.to_user(situation.lengths(situation.suffixes(routes))))
    return site, routes, situation


def _solution(path: Path, doc: object, solution: int | None) -> dict:
    """The one plan of a ``pick.json``, or solution ``solution`` of a ``routes.json`` (with its situation)."""
    if isinstance(doc, dict) and "solutions" in doc:
        solutions = doc["solutions"]
        if not isinstance(solutions, list) or not solutions:
            raise ValueError(f'{path}: "solutions" must be a non-empty list')
        if solution is None:
            if len(solutions) > 1:
                raise ValueError(f"{path} holds {len(solutions)} solutions: say which one was executed (--solution I)")
            solution = 0
        if not 0 <= solution < len(solutions):
            raise ValueError(f"--solution {solution}: {path} holds solutions 0..{len(solutions) - 1}")
        chosen = solutions[solution]
        return {**chosen, "situation": doc["situation"]} if isinstance(chosen, dict) and "situation" in doc else chosen
    if solution is not None:
        raise ValueError(f"--solution goes with a routes.json; {path} holds one plan")
    return doc


def _route(path: Path, site: Site, k: int, entry: object, replanned: bool) -> list[int]:
    """Agent ``k``'s stops as node ids: from the depot back to it (a re-plan's failed robot: to where it stopped)."""
    index = {name: i for i, name in enumerate(site.names)}
    depot = site.names[0]
    stops = entry.get("stops") if isinstance(entry, dict) else None
    failed = replanned and entry.get("failed") is True
    closed = (
        isinstance(stops, list) and len(stops) > 0 and stops[0] == depot and (len(stops) == 1 or stops[-1] == depot)
    )
    if not isinstance(stops, list) or not stops or stops[0] != depot or not (closed or failed):
        raise ValueError(f'{path}, agent {k}: "stops" must start and end at the depot {depot!r}, got {stops!r:.80}')
    inner = stops[1:-1] if len(stops) > 1 and stops[-1] == depot else stops[1:]  # a failed robot's may end out
    route = []
    for name in inner:
        if str(name) not in index or index[str(name)] == 0:
            raise ValueError(f"{path}, agent {k}: stop {name!r} is not a target of the site {site.source}")
        route.append(index[str(name)])
    return route


def _with_added(path: Path, site: Site, block: object) -> Site:
    """``site`` with the targets a re-plan's ``"situation"`` added (ids and file coordinates)."""
    added = block.get("added", []) if isinstance(block, dict) else None
    if not isinstance(added, list):
        raise ValueError(f'{path}: "situation" must be an object with "time", "robots" and "added"')
    names = [
        read_id(path, f"situation, added target {j}", t.get("id") if isinstance(t, dict) else None)
        for j, t in enumerate(added)
    ]
    xy = [
        [read_number(path, f"situation, added target {names[j]!r}", t.get(axis), f'"{axis}"') for axis in ("x", "y")]
        for j, t in enumerate(added)
    ]
    try:
        return site.with_targets(names, np.asarray(xy).reshape(-1, 2)) if names else site
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def _situation(path: Path, site: Site, agents: list, routes: list[list[int]], block: dict) -> Situation:
    """The situation a re-plan file was made in (its ``"situation"``, each agent's ``executed`` and ``failed``)."""
    robots = block.get("robots")
    a = site.instance.n_agents
    if not isinstance(robots, list) or len(robots) != a:
        raise ValueError(f'{path}: "situation" needs "robots", one per agent ({a})')
    index = {name: i for i, name in enumerate(site.names)}
    executed, at, travelled, failed = [], [], [], []
    for k, (entry, robot) in enumerate(zip(agents, robots)):
        done = entry.get("executed")
        if isinstance(done, bool) or not isinstance(done, int) or not 0 <= done <= len(routes[k]):
            raise ValueError(f'{path}, agent {k}: "executed" must count its stops already visited, got {done!r}')
        executed.append(routes[k][:done])
        where = robot.get("at") if isinstance(robot, dict) else None
        if isinstance(where, str) and where in index:
            at.append(index[where])
        elif isinstance(where, list) and len(where) == 2:
            at.append(
                site.to_solver(np.array([[read_number(path, f"situation, robot {k}", v, "at") for v in where]]))[0]
            )
        else:
            raise ValueError(f'{path}, situation, robot {k}: "at" must be a stop\'s id or [x, y], got {where!r:.60}')
        travelled.append(read_number(path, f"situation, robot {k}", robot.get("travelled"), '"travelled"') / site.scale)
        if entry.get("failed") is True:
            failed.append(k)
    time = read_number(path, "situation", block.get("time"), '"time"') / site.scale
    for k, done in enumerate(travelled):  # in the file's units, before the situation's own check
        if done > time * (1 + 1e-9) + 1e-12:
            raise ValueError(
                f"{path}, situation, robot {k}: robot {k} has travelled {done * site.scale:.6g} by time "
                f"{time * site.scale:.6g} (the file's units), but robots drive at unit speed from the plan's "
                "start: it cannot have driven further than the clock"
            )
    n_before = site.instance.n - len(block.get("added", []))
    try:
        return Situation.of(
            site.instance,
            executed,
            at=at,
            travelled=travelled,
            failed=failed,
            added=list(range(n_before + 1, site.instance.n + 1)),
            time=time,
        )
    except ValueError as exc:
        raise ValueError(f"{path}: the re-plan does not match the site {site.source}: {exc}") from None


def _check_lengths(path: Path, site: Site, agents: list, lengths) -> None:
    """Refuse a plan whose agents' recorded lengths are not ``lengths`` (file units, one per agent): their
    routes' lengths on ``site``, or for a re-plan what each travelled plus its route's rest from where it
    stood; either way a plan of another site with the same ids (points moved) is refused."""
    for k, entry in enumerate(agents):
        given = entry.get("length")
        if isinstance(given, bool) or not isinstance(given, (int, float)):
            continue
        if not math.isclose(given, lengths[k], rel_tol=1e-6, abs_tol=1e-9 * max(1.0, site.scale)):
            raise ValueError(
                f"{path}, agent {k}: its length {given:.6g} is not its stops' length on the site "
                f"{site.source} ({lengths[k]:.6g}): a plan of another site?"
            )


def read_events(
    path: str | os.PathLike, site: Site, routes: list[list[int]], start: Situation | None = None
) -> tuple[list, Site]:
    """The events of ``path`` in the solvers' units (:class:`momtsp_env.Failure`,
    :class:`momtsp_env.NewTargets`) and the site with the added targets (after the others, in order);
    ``start``: the situation a re-plan ``routes`` was made in (:func:`read_plan`), its time the events' earliest.

    Raises:
        ValueError: naming the file and event: no time, a time that is not a finite number >= 0,
            neither ``fail`` nor ``add``, a new target without an id or with an id in use, a
            coordinate that is not a finite number; and what :func:`momtsp_env.events.check_events`
            refuses (an event after the plan has ended, an unknown robot, a robot that fails twice),
            its times in the file's units.
    """
    path = Path(path)
    doc = read_json(path, "events")
    events = doc.get("events") if isinstance(doc, dict) else None
    if not isinstance(events, list) or not events:
        raise ValueError(
            f'{path}: an events file is {{"events": [{{"time": T, "fail": k}}, ...]}} with at least one event'
        )
    end = plan_end(site.instance, routes) if start is None else situation_end(start, start.suffixes(routes))
    out, names, points = [], [], []
    for i, event in enumerate(events):
        where = f"{path}, event {i}"
        if not isinstance(event, dict):
            raise ValueError(f'{where}: must be an object with "time" or "fraction" and "fail" or "add"')
        if ("time" in event) == ("fraction" in event):
            raise ValueError(f'{where}: give exactly one of "time" (file units) and "fraction" (of the makespan)')
        key = "time" if "time" in event else "fraction"
        value = read_number(path, f"event {i}", event[key], f'"{key}"')
        if value < 0:
            raise ValueError(f'{where}: "{key}" must be a finite number >= 0, got {event[key]!r}')
        at = value / site.scale if key == "time" else value * end
        if ("fail" in event) == ("add" in event):
            raise ValueError(f'{where}: give exactly one of "fail" (a robot index) and "add" (new targets)')
        if "fail" in event:
            out.append(Failure(at, event["fail"]))
            continue
        added = _targets(where, event["add"])
        names += [
            read_id(path, f"event {i}, target {j}", target.get("id") if isinstance(target, dict) else None)
            for j, target in enumerate(added)
        ]
        xy = [_target(path, i, j, target) for j, target in enumerate(added)]
        points += xy
        out.append(NewTargets(at, site.to_solver(np.asarray(xy))))
    try:
        check_events(site.instance, routes, out, site.scale, " in file units", start=start)
        extended = site.with_targets(names, np.asarray(points).reshape(-1, 2)) if names else site
    except ValueError as exc:
        raise ValueError(f"{path}, {exc}" if str(exc).startswith("event ") else f"{path}: {exc}") from None
    return out, extended


def _targets(where: str, added: object) -> list:
    if not isinstance(added, list) or not added:
        raise ValueError(f'{where}: "add" must be a non-empty list of {{"id": ..., "x": ..., "y": ...}}')
    return added


def _target(path: Path, i: int, j: int, target: dict) -> list[float]:
    """The ``[x, y]`` (file units) of new target ``j`` of event ``i`` (its id already read)."""
    where = f"event {i}, target {read_id(path, f'event {i}, target {j}', target['id'])!r}"
    return [read_number(path, where, target.get(axis), f'"{axis}"') for axis in ("x", "y")]


def situation_of(
    site: Site,
    routes: list[list[int]],
    events: list,
    path: str | os.PathLike = "events",
    start: Situation | None = None,
) -> Situation:
    """The situation to re-plan (:func:`momtsp_env.situation_after`, from ``start`` for a re-plan's plan),
    errors prefixed with ``path``."""
    try:
        return situation_after(site.instance, routes, events, start=start)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
