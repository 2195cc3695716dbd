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

__all__ = ["Failure", "NewTargets", "check_events", "drive", "situation_after", "plan_end", "position_at"]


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
    path = [0, *(int(v) for v in route), 0]
    reached: list[int] = []
    clock = 0.0
    for a, b in zip(path[:-1], path[1:]):
        edge = float(instance.dist[a, b])
        if clock + edge <= t:
            clock += edge
            if b:
                reached.append(b)
            continue
        # between a and b: Euclidean interpolation (drive's instances are Euclidean)
        frac = (t - clock) / edge if edge > 0 else 0.0
        if frac <= 0.0:
            return reached, a, instance.coords[a].copy(), clock
        point = instance.coords[a] + frac * (instance.coords[b] - instance.coords[a])
        return reached, -1, point, float(t)
    return reached, 0, instance.coords[0].copy(), clock


def drive(instance: Instance, routes: Routes, t: float) -> Situation:
    """The situation of ``routes`` at time ``t`` (every robot in service; see the module doc)."""
    return situation_after(instance, routes, [], at=t)


def _time(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(float(value)):
        raise ValueError(f"{what} must be a finite number, got {value!r}")
    if float(value) < 0:
        raise ValueError(f"{what} must be >= 0, got {value}")
    return float(value)


def check_events(instance: Instance, routes: Routes, events: Sequence[Failure | NewTargets], scale: float = 1.0,
                 units: str = "") -> tuple[list[float], dict[int, float], list[np.ndarray]]:
    """``(times, {failed robot: its failure time}, new targets' coordinates)`` of ``events`` on the plan
    ``routes``, every event checked: ``routes`` are checked routes of ``instance``.

    Its messages give times times ``scale`` followed by ``units`` (a caller reading a file in other units
    says so: ``scale=site.scale, units=" in file units"``).

    Raises:
        ValueError: naming the event, for an unknown robot, a robot failing twice, a time that is
            negative or after the plan has ended, or new targets that are not finite ``(k, 2)``.
    """
    end = plan_end(instance, routes)
    times = [_time(e.at, f"event {i} time") for i, e in enumerate(events)]
    failed_at: dict[int, float] = {}
    added: list[np.ndarray] = []
    for i, (event, t) in enumerate(zip(events, times)):
        if t > end:
            raise ValueError(f"event {i} at time {t * scale:.6g}{units} is after the plan has ended "
                             f"(its makespan is {end * scale:.6g})")
        if isinstance(event, Failure):
            robot = event.robot
            if isinstance(robot, bool) or not isinstance(robot, numbers.Integral) or not 0 <= robot < instance.n_agents:
                raise ValueError(f"event {i}: robot {robot!r} is unknown; robots are 0..{instance.n_agents - 1}")
            if int(robot) in failed_at:
                raise ValueError(f"event {i}: robot {robot} fails twice (first at time {failed_at[int(robot)] * scale:.6g}{units})")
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


def situation_after(instance: Instance, routes: Routes, events: Sequence[Failure | NewTargets],
                    at: float | None = None) -> Situation:
    """The situation to re-plan after ``events`` (see the module doc), at time ``at`` (default: the last
    event's time).

    Raises:
        ValueError: naming the event (:func:`check_events`), or for a re-planning time that is negative,
            after the plan has ended or before the last event.
    """
    checked = [list(map(int, r)) for r in check_routes(routes, instance.n, instance.n_agents)]
    times, failed_at, added = check_events(instance, checked, events)
    end = plan_end(instance, checked)
    now = _time(at, "the re-planning time") if at is not None else (max(times) if times else 0.0)
    if now > end:
        raise ValueError(f"the re-planning time {now:.6g} is after the plan has ended (its makespan is {end:.6g})")
    if times and now < max(times):
        raise ValueError(f"the re-planning time {now:.6g} is before the last event ({max(times):.6g})")
    executed, at_list, travelled, planned = [], [], [], []
    for k, route in enumerate(checked):
        reached, node, point, done = position_at(instance, route, failed_at.get(k, now))
        executed.append(reached)
        at_list.append(node if node >= 0 else point)
        travelled.append(done)
        planned.append(route[len(reached):])
    site = instance
    new_ids: list[int] = []
    if added:
        if not np.array_equal(instance.dist, euclidean_matrix(instance.coords)):
            raise ValueError("new targets need Euclidean distances, but this instance carries its own distance matrix "
                             "(e.g. TSPLIB's rounded one): their distances to the others are unknown")
        extra = np.concatenate(added)
        site = Instance(np.vstack([instance.coords, extra]), instance.n_agents, name=instance.name)
        new_ids = list(range(instance.n + 1, instance.n + 1 + len(extra)))
    return Situation.of(site, executed, at=at_list, travelled=travelled, failed=sorted(failed_at), added=new_ids,
                        planned=planned)
