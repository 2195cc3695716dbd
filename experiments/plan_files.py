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
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from momtsp_env import Failure, Instance, NewTargets, Site, Situation, check_routes, route_lengths, situation_after
from momtsp_env.events import check_events, plan_end
from momtsp_env.sites import read_id, read_json, read_number
from solvers import ParetoSet

__all__ = ["routes_document", "pick_document", "read_plan", "read_events", "situation_of", "MANIFEST", "UNFINISHED",
           "manifest_document", "exported_names", "check_exported"]

#: the export's manifest, written last: every file it wrote with its sha256
MANIFEST = "export.json"
#: the marker an export writes first and removes last: a folder holding it is a half-written export
UNFINISHED = ".export-unfinished"


def manifest_document(files: dict[str, bytes]) -> dict:
    """The manifest of an export of ``files`` (name -> contents)."""
    return {"format": "momtsp export", "files": {name: hashlib.sha256(data).hexdigest() for name, data in files.items()}}


def exported_names(folder: Path) -> set[str]:
    """The files exports wrote into ``folder``: its manifest's, and those an unfinished export (its marker
    lists them) was writing; empty for a folder no export wrote."""
    names: set[str] = set()
    for path, what in ((folder / MANIFEST, "manifest"), (folder / UNFINISHED, "unfinished export's marker")):
        doc = read_json(path, what) if path.is_file() else {}
        files = doc.get("files") if isinstance(doc, dict) else None
        names |= set(files) if isinstance(files, (dict, list)) else set()
    return names


def check_exported(path: Path) -> None:
    """Refuse a plan file of an export that was not finished (killed while writing), or one that differs from
    what its folder's export wrote (a file of another export beside it); a plan file outside an export folder
    (no manifest there) passes."""
    folder = path.parent
    if (folder / UNFINISHED).exists():
        raise ValueError(f"{path}: the export into {folder} did not finish (it holds {UNFINISHED}: killed while "
                         f"writing?); export the plan again")
    if not (folder / MANIFEST).is_file():
        return
    listed = read_json(folder / MANIFEST, "manifest").get("files", {})
    if path.name not in listed or hashlib.sha256(path.read_bytes()).hexdigest() != listed[path.name]:
        raise ValueError(f"{path}: is not the file the export in {folder} wrote (its {MANIFEST} lists another); "
                         f"a file of another export? export the plan again")


def routes_document(front: ParetoSet, instance: Instance, names: Sequence[str] | None = None, scale: float = 1.0,
                    situation: Situation | None = None) -> dict:
    """``routes.json``: every solution of ``front`` (solved on ``instance``) with its f1, f2 and per agent
    the ordered stops (names, depot at both ends) and the length, all distances times ``scale``. From a
    ``situation`` (a re-plan) each agent also says how many of its stops were already ``executed`` and
    whether it ``failed`` (a failed robot's stops end where it stopped), and lengths count what was travelled."""
    names = list(names) if names is not None else ["depot"] + [str(i) for i in range(1, instance.n + 1)]
    if len(names) != instance.n + 1:
        raise ValueError(f"names must give the depot and every node ({instance.n + 1}), got {len(names)}")
    if situation is None:
        lengths = [route_lengths(instance.dist, routes) for routes in front.routes]
    else:
        lengths = [situation.lengths(situation.suffixes(routes)) for routes in front.routes]

    def agent(a: int, route, length: float) -> dict:
        failed = situation is not None and bool(situation.failed[a])
        stops = [names[0], *(names[v] for v in route)] + ([] if failed or not route else [names[0]])
        entry = {"agent": a, "stops": stops, "length": float(length * scale)}
        if situation is not None:
            entry.update(executed=len(situation.executed[a]), failed=failed)
        return entry

    solutions = [{
        "solution": i, "f1": float(front.points[i][0] * scale), "f2": float(front.points[i][1] * scale),
        "agents": [agent(a, route, lengths[i][a]) for a, route in enumerate(routes)],
    } for i, routes in enumerate(front.routes)]
    return {"instance": instance.name, "n_agents": instance.n_agents, "solutions": solutions}


def pick_document(routes: dict, index: int, preference) -> dict:
    """``pick.json``: solution ``index`` of the ``routes.json`` document ``routes`` and the preference that picked it."""
    return {"preference": list(map(float, preference)), **routes["solutions"][index]}


def read_plan(path: str | os.PathLike, site: Site, solution: int | None = None) -> list[list[int]]:
    """The routes (node ids of ``site``) of the plan in ``path``: a ``pick.json``, or a ``routes.json``
    and the index of its ``solution`` (needed when it holds several).

    Raises:
        ValueError: naming the file and entry when the plan does not match the site (another agent
            count, an unknown stop, a route that does not start and end at the depot, a target missed
            or visited twice).
    """
    path = Path(path)
    doc = read_json(path, "plan")
    check_exported(path)
    if isinstance(doc, dict) and "solutions" in doc:
        solutions = doc["solutions"]
        if not isinstance(solutions, list) or not solutions:
            raise ValueError(f"{path}: \"solutions\" must be a non-empty list")
        if solution is None:
            if len(solutions) > 1:
                raise ValueError(f"{path} holds {len(solutions)} solutions: say which one was executed (--solution I)")
            solution = 0
        if not 0 <= solution < len(solutions):
            raise ValueError(f"--solution {solution}: {path} holds solutions 0..{len(solutions) - 1}")
        doc = solutions[solution]
    elif solution is not None:
        raise ValueError(f"--solution goes with a routes.json; {path} holds one plan")
    agents = doc.get("agents") if isinstance(doc, dict) else None
    if not isinstance(agents, list):
        raise ValueError(f"{path}: a plan has \"agents\": [{{\"agent\": k, \"stops\": [...]}}, ...] (momtsp solve --export)")
    a = site.instance.n_agents
    if len(agents) != a:
        raise ValueError(f"{path}: the plan has {len(agents)} agents but the site is solved with {a} (--agents)")
    index = {name: i for i, name in enumerate(site.names)}
    depot = site.names[0]
    routes = []
    for k, entry in enumerate(agents):
        stops = entry.get("stops") if isinstance(entry, dict) else None
        if not isinstance(stops, list) or not stops or stops[0] != depot or (len(stops) > 1 and stops[-1] != depot):
            raise ValueError(f"{path}, agent {k}: \"stops\" must start and end at the depot {depot!r}, got {stops!r:.80}")
        route = []
        for name in stops[1:-1]:
            if str(name) not in index or index[str(name)] == 0:
                raise ValueError(f"{path}, agent {k}: stop {name!r} is not a target of the site {site.source}")
            route.append(index[str(name)])
        routes.append(route)
    try:
        check_routes(routes, site.instance.n, a)
    except ValueError as exc:
        raise ValueError(f"{path}: the plan does not match the site {site.source}: {exc}") from None
    _check_lengths(path, site, agents, routes)
    return routes


def _check_lengths(path: Path, site: Site, agents: list, routes: list[list[int]]) -> None:
    """Refuse a plan whose agents' recorded lengths are not their routes' lengths on ``site`` (a plan of
    another site with the same ids); a re-plan's agents (their lengths count what was travelled) pass."""
    lengths = site.user_lengths(routes)
    for k, entry in enumerate(agents):
        given = entry.get("length")
        if "executed" in entry or isinstance(given, bool) or not isinstance(given, (int, float)):
            continue
        if not math.isclose(given, lengths[k], rel_tol=1e-6, abs_tol=1e-9 * max(1.0, site.scale)):
            raise ValueError(f"{path}, agent {k}: its length {given:.6g} is not its stops' length on the site "
                             f"{site.source} ({lengths[k]:.6g}): a plan of another site?")


def read_events(path: str | os.PathLike, site: Site, routes: list[list[int]]) -> tuple[list, Site]:
    """The events of ``path`` in the solvers' units (:class:`momtsp_env.Failure`,
    :class:`momtsp_env.NewTargets`) and the site with the added targets (after the others, in order).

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
        raise ValueError(f"{path}: an events file is {{\"events\": [{{\"time\": T, \"fail\": k}}, ...]}} with at least one event")
    end = plan_end(site.instance, routes)
    out, names, points = [], [], []
    for i, event in enumerate(events):
        where = f"{path}, event {i}"
        if not isinstance(event, dict):
            raise ValueError(f"{where}: must be an object with \"time\" or \"fraction\" and \"fail\" or \"add\"")
        if ("time" in event) == ("fraction" in event):
            raise ValueError(f"{where}: give exactly one of \"time\" (file units) and \"fraction\" (of the makespan)")
        key = "time" if "time" in event else "fraction"
        value = read_number(path, f"event {i}", event[key], f'"{key}"')
        if value < 0:
            raise ValueError(f"{where}: \"{key}\" must be a finite number >= 0, got {event[key]!r}")
        at = value / site.scale if key == "time" else value * end
        if ("fail" in event) == ("add" in event):
            raise ValueError(f"{where}: give exactly one of \"fail\" (a robot index) and \"add\" (new targets)")
        if "fail" in event:
            out.append(Failure(at, event["fail"]))
            continue
        added = _targets(where, event["add"])
        names += [read_id(path, f"event {i}, target {j}", target.get("id") if isinstance(target, dict) else None)
                  for j, target in enumerate(added)]
        xy = [_target(path, i, j, target) for j, target in enumerate(added)]
        points += xy
        out.append(NewTargets(at, site.to_solver(np.asarray(xy))))
    try:
        check_events(site.instance, routes, out, site.scale, " in file units")
        extended = site.with_targets(names, np.asarray(points).reshape(-1, 2)) if names else site
    except ValueError as exc:
        raise ValueError(f"{path}, {exc}" if str(exc).startswith("event ") else f"{path}: {exc}") from None
    return out, extended


def _targets(where: str, added: object) -> list:
    if not isinstance(added, list) or not added:
        raise ValueError(f"{where}: \"add\" must be a non-empty list of {{\"id\": ..., \"x\": ..., \"y\": ...}}")
    return added


def _target(path: Path, i: int, j: int, target: dict) -> list[float]:
    """The ``[x, y]`` (file units) of new target ``j`` of event ``i`` (its id already read)."""
    where = f"event {i}, target {read_id(path, f'event {i}, target {j}', target['id'])!r}"
    return [read_number(path, where, target.get(axis), f'"{axis}"') for axis in ("x", "y")]


def situation_of(site: Site, routes: list[list[int]], events: list, path: str | os.PathLike = "events") -> Situation:
    """The situation to re-plan (:func:`momtsp_env.situation_after`), errors prefixed with ``path``."""
    try:
        return situation_after(site.instance, routes, events)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
