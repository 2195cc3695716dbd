"""Executing a plan and what can happen meanwhile: robots drive their routes, a robot fails, targets appear.

Robots drive at unit speed, so a time is a distance: at time ``t`` a robot has travelled
``min(t, its tour length)`` along depot -> its stops -> depot. :func:`drive` gives the
:class:`momtsp_env.Situation` of a plan at one time; :func:`situation_after` applies a list of events
(:class:`Failure`, :class:`NewTargets`) and gives the situation to re-plan at the last one:

- the robots in service have driven the plan up to the last event's time;
- a failed robot stopped where it was at its failure's time, and its unvisited targets go back to the pool;
- new targets join the instance after the existing ones (ids ``n+1 ..`` in the order given);
- the situation keeps each robot's unreached stops of the plan (``planned``): a repair starts there.

Bad events are errors naming the entry: an unknown robot, a robot that fails twice, an event at a
negative time or after the plan has ended, a non-finite coordinate.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .instance import Instance, euclidean_matrix
from .objectives import route_lengths
from .routes import Routes, check_routes
from .situation import Situation

__all__ = [
    "Failure",
    "NewTargets",
    "check_events",
    "drive",
    "situation_after",
    "situation_end",
    "plan_end",
    "position_at",
]


@dataclass(frozen=True)
class Failure:
    """At time ``at``, robot ``robot`` (0-based) stops for good where it is."""

    at: float
    robot: int


@dataclass(frozen=True)
class NewTargets:
    """At time ``at``, targets at ``coords: (k, 2)`` (the instance's units) become known."""

    at: float
    coords: np.ndarray


def plan_end(instance: Instance, routes: Routes) -> float:
    """The time the last robot is back: the plan's makespan."""
    return float(route_lengths(instance.dist, routes).max())


def position_at(instance: Instance, route: Sequence[int], t: float) -> tuple[list[int], int, np.ndarray, float]:
    """Where a robot driving ``route`` (closed at the depot) is at time ``t``: ``(targets reached,
    node or -1 between stops, point (2,), travelled)``. A target reached exactly at ``t`` counts as
    visited, and a robot back at the depot stands on node 0."""
    return _drive(instance, 0, instance.coords[0], instance.dist[0], route, t)


def _drive(
    instance: Instance, node: int, point: np.ndarray, row: np.ndarray, stops: Sequence[int], d: float
) -> tuple[list[int], int, np.ndarray, float]:
    """A robot standing on ``node`` (-1: between stops) at ``point`` (2,), ``row`` its distances to every
    node, driving ``stops`` then home for a distance ``d``: ``(targets reached, node or -1, point, driven)``."""
    path = [int(v) for v in stops] + [0]
    reached: list[int] = []
    clock = 0.0
    for j, b in enumerate(path):
        edge = float(row[b]) if j == 0 else float(instance.dist[path[j - 1], b])
        if clock + edge <= d:
            clock += edge
            if b:
                reached.append(b)
            continue
        # between a and b: Euclidean interpolation (drive's instances are Euclidean)
        a, here = (node, point) if j == 0 else (path[j - 1], instance.coords[path[j - 1]])
        frac = (d - clock) / edge if edge > 0 else 0.0
        if frac <= 0.0:
            return reached, a, np.array(here, dtype=np.float64), clock
        return reached, -1, here + frac * (instance.coords[b] - here), float(d)
    return reached, 0, instance.coords[0].copy(), clock


def situation_end(start: Situation, suffixes: Sequence[Sequence[int]]) -> float:
    """The time the last robot in service is back when the robots of ``start`` drive ``suffixes`` (their
    stops after the executed ones) from where they stand: ``start.time`` plus the longest way left."""
    left = start.lengths(suffixes) - start.travelled
    active = left[~start.failed]
    return float((start.time or 0.0) + (active.max() if active.size else 0.0))


def drive(instance: Instance, routes: Routes, t: float) -> Situation:
    """The situation of ``routes`` at time ``t`` (every robot in service; see the module doc)."""
    return situation_after(instance, routes, [], at=t)


def _time(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(float(value)):
        raise ValueError(f"{what} must be a finite number, got {value!r}")
    if float(value) < 0:
        raise ValueError(f"{what} must be >= 0, got {value}")
    return float(value)


def check_events(
    instance: Instance,
    routes: Routes,
    events: Sequence[Failure | NewTargets],
    scale: float = 1.0,
    units: str = "",
    start: Situation | None = None,
) -> tuple[list[float], dict[int, float], list[np.ndarray]]:
    """``(times, {failed robot: its failure time}, new targets' coordinates)`` of ``events`` on the plan
    ``routes`` (checked routes of ``instance``; with ``start``, the situation the plan was re-planned in,
    whole routes from the depot, executed stops first), every event checked.

    Its messages give times times ``scale`` followed by ``units`` (a caller reading a file in other units
    says so: ``scale=site.scale, units=" in file units"``).

    Raises:
        ValueError: naming the event, for an unknown robot, a robot failing twice (or failed before the
            re-plan), a time that is negative, before the re-plan or after the plan has ended, or new
            targets that are not finite ``(k, 2)``.
    """
    start = Situation.start(instance) if start is None else start
    end = situation_end(start, start.suffixes(routes))
    begin = start.time or 0.0
    times = [_time(e.at, f"event {i} time") for i, e in enumerate(events)]
    failed_at: dict[int, float] = {}
    added: list[np.ndarray] = []
    for i, (event, t) in enumerate(zip(events, times)):
        if t > end:
            raise ValueError(
                f"event {i} at time {t * scale:.6g}{units} is after the plan has ended "
                f"(its makespan is {end * scale:.6g})"
            )
        if t < begin:
            raise ValueError(
                f"event {i} at time {t * scale:.6g}{units} is before the re-plan this plan comes from "
                f"(at {begin * scale:.6g})"
            )
        if isinstance(event, Failure):
            robot = event.robot
            if isinstance(robot, bool) or not isinstance(robot, numbers.Integral) or not 0 <= robot < instance.n_agents:
                raise ValueError(f"event {i}: robot {robot!r} is unknown; robots are 0..{instance.n_agents - 1}")
            if start.failed[int(robot)]:
                raise ValueError(f"event {i}: robot {robot} failed before the re-plan this plan comes from")
            if int(robot) in failed_at:
                raise ValueError(
                    f"event {i}: robot {robot} fails twice (first at time {failed_at[int(robot)] * scale:.6g}{units})"
                )
            failed_at[int(robot)] = t
        elif isinstance(event, NewTargets):
            xy = np.asarray(event.coords, dtype=np.float64)
            if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) == 0:
                raise ValueError(f"event {i}: new targets must be a (k, 2) array of coordinates, got shape {xy.shape}")
            bad = np.flatnonzero(~np.isfinite(xy).all(axis=1))
            if bad.size:
                raise ValueError(f"event {i}: new target {bad[0]} has a non-finite coordinate {xy[bad[0]].tolist()}")
            added.append(xy)
        else:
            raise ValueError(f"event {i} must be a Failure or NewTargets, got {type(event).__name__}")
    return times, failed_at, added


def situation_after(
    instance: Instance,
    routes: Routes,
    events: Sequence[Failure | NewTargets],
    at: float | None = None,
    start: Situation | None = None,
) -> Situation:
    """The situation to re-plan after ``events`` (see the module doc), at time ``at`` (default: the last
    event's time). ``start``: the situation the plan ``routes`` was made in (a re-plan's: whole routes,
    executed stops first, its ``time`` the clock then; the robots drive on from where they stood, a robot
    failed then stays where it stopped); default a fresh plan, every robot at the depot at time 0.

    Raises:
        ValueError: naming the event (:func:`check_events`), or for a re-planning time that is negative,
            after the plan has ended or before the last event.
    """
    checked = [list(map(int, r)) for r in check_routes(routes, instance.n, instance.n_agents)]
    start = Situation.start(instance) if start is None else start
    start.check_instance(instance)
    suffixes = start.suffixes(checked)
    times, failed_at, added = check_events(instance, checked, events, start=start)
    end = situation_end(start, suffixes)
    begin = start.time or 0.0
    now = _time(at, "the re-planning time") if at is not None else (max(times) if times else begin)
    if now > end:
        raise ValueError(f"the re-planning time {now:.6g} is after the plan has ended (its makespan is {end:.6g})")
    if times and now < max(times):
        raise ValueError(f"the re-planning time {now:.6g} is before the last event ({max(times):.6g})")
    rows = start.start_rows()
    executed, at_list, travelled, planned = [], [], [], []
    for k, stops in enumerate(suffixes):
        if start.failed[k]:  # stopped for good before the re-plan
            reached: list[int] = []
            node, point, done = int(start.node[k]), start.point[k], 0.0
        else:
            reached, node, point, done = _drive(
                instance, int(start.node[k]), start.point[k], rows[k], stops, failed_at.get(k, now) - begin
            )
        executed.append([*start.executed[k], *reached])
        at_list.append(node if node >= 0 else point)
        travelled.append(start.travelled[k] + done)
        planned.append(stops[len(reached) :])
    site = instance
    new_ids: list[int] = []
    if added:
        if not np.array_equal(instance.dist, euclidean_matrix(instance.coords)):
            raise ValueError(
                "new targets need Euclidean distances, but this instance carries its own distance matrix "
                "(e.g. TSPLIB's rounded one): their distances to the others are unknown"
            )
        extra = np.concatenate(added)
        site = Instance(np.vstack([instance.coords, extra]), instance.n_agents, name=instance.name)
        new_ids = list(range(instance.n + 1, instance.n + 1 + len(extra)))
    failed = sorted(set(failed_at) | {int(k) for k in np.flatnonzero(start.failed)})
    return Situation.of(
        site,
        executed,
        at=at_list,
        travelled=travelled,
        failed=failed,
        added=[*start.added, *new_ids],
        planned=planned,
        time=now,
    )
