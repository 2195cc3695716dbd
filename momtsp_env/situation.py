"""A plan part-way through execution, and the smaller problem that is left to re-plan.

A :class:`Situation` says, for each robot, which targets it has visited (``executed``), where it is now
(on a node, or at any point of the plane: a robot between two stops), how far it has travelled, and
whether it is out of service; its ``instance`` holds the targets added since the plan was made after
the original ones (ids ``n_plan + 1 ..``). The rest of a plan is a *suffix* per robot: the targets it
visits from where it is, then the depot.

Objectives of a finished plan count what was already travelled (:meth:`Situation.lengths`):

- an active robot's length is ``travelled + (position -> suffix -> depot)``;
- a failed robot stays where it is and never moves again: its length is what it travelled before it
  failed (it does not drive home), and that length enters both objectives like any other robot's:
  f1 adds it, and f2 is the largest length over every robot, failed ones included (the makespan a
  dispatcher reads off the robots' odometers, which a failure does not reset);
- f1 sums the robots' lengths in robot order and f2 takes their maximum, as
  :func:`momtsp_env.objectives.objectives_from_lengths` does for a fresh plan.

:meth:`Situation.residual` gives the left-over problem in the form the solvers work on
(:class:`Residual`): the depot and the unvisited targets as an ordinary :class:`Instance` whose agents
are the active robots, plus each robot's start row in an augmented distance matrix and its travelled
offset. Every solver's answer goes back through :meth:`Residual.full_routes` and is scored by
:func:`momtsp_env.replay` with the situation, like a fresh plan.

Distances from a robot between stops are Euclidean, so such a position needs an instance whose
distances are the Euclidean ones of its coordinates (every generated instance and every site is; an
instance with TSPLIB's official rounded distances takes robots on nodes only).
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .instance import Instance, euclidean_matrix
from .objectives import objectives_from_lengths, route_lengths
from .routes import Routes

__all__ = ["Situation", "Residual", "residual_of"]

_TOL = 1e-9


def _node_id(value: object, what: str, n: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{what} must be an integer node id, got {value!r}")
    if not 1 <= int(value) <= n:
        raise ValueError(f"{what} is {value}: targets are 1..{n} (the depot 0 is implicit)")
    return int(value)


@dataclass(frozen=True, eq=False)
class Situation:
    """The state of a plan part-way through execution (see the module doc).

    Attributes:
        instance: the site now: depot, the plan's targets, then the added ones; ``n_agents`` robots.
        executed: per robot, the targets it has visited, in order (ids 1..n).
        node: ``(A,)`` int64, the node each robot stands on (0 = depot), -1 for a robot between stops.
        point: ``(A, 2)`` float64, each robot's position (a node's coordinates when it stands on one).
        travelled: ``(A,)`` float64, the distance each robot has driven so far.
        failed: ``(A,)`` bool, robots out of service.
        added: ids of the targets added since the plan was made (for reports; any unvisited target is
            re-planned, added or not).
        planned: per robot the stops the plan still had for it (None when unknown): what a repair of
            the current plan starts from; a failed robot's planned stops are orphans.
        time: the clock of the situation (robots drive at unit speed from time 0, when the plan started):
            :func:`momtsp_env.situation_after` sets it; None when unknown.

    Build one with :meth:`start` (the empty start of a fresh plan) or :meth:`of`, which checks every entry.
    """

    instance: Instance
    executed: tuple[tuple[int, ...], ...]
    node: np.ndarray
    point: np.ndarray
    travelled: np.ndarray
    failed: np.ndarray
    added: tuple[int, ...] = ()
    planned: tuple[tuple[int, ...], ...] | None = None
    time: float | None = None

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def start(cls, instance: Instance) -> Situation:
        """Every robot at the depot, nothing visited, nothing travelled (a fresh plan)."""
        a = instance.n_agents
        return cls._make(
            instance,
            tuple(() for _ in range(a)),
            np.zeros(a, dtype=np.int64),
            np.repeat(instance.coords[:1], a, axis=0),
            np.zeros(a),
            np.zeros(a, dtype=bool),
            (),
            None,
            0.0,
        )

    @classmethod
    def of(
        cls,
        instance: Instance,
        executed: Sequence[Sequence[int]],
        at: Sequence[object] | None = None,
        travelled: Sequence[float] | None = None,
        failed: Sequence[int] = (),
        added: Sequence[int] = (),
        planned: Sequence[Sequence[int]] | None = None,
        time: float | None = None,
    ) -> Situation:
        """A checked situation.

        Args:
            instance: the site now (added targets included).
            executed: one list of visited targets per robot, in order.
            at: per robot its position: a node id (0 = depot) or an ``(x, y)`` point; default: the last
                target it visited (the depot if none).
            travelled: per robot the distance driven; default: the length of depot -> executed -> ``at``.
            failed: indices of the robots out of service.
            added: ids of the targets added since the plan.
            planned: per robot the stops the plan still had for it (unvisited targets, each once).
            time: the situation's clock (a finite number >= 0, or None).

        Raises:
            ValueError: naming the robot or target, for a wrong count, an unknown or repeated target, a
                position that is not a node nor a finite point, a point on an instance without
                Euclidean distances, a travelled distance that is negative or shorter than the robot's
                executed stops, an unknown or repeated failed robot, or every robot failed while
                targets remain.
        """
        n, a = instance.n, instance.n_agents
        prefixes, seen = _stop_lists(executed, "executed", "visited targets", "visited twice: by", a, n)
        failed_set = _failed_robots(failed, a)
        added_ids = tuple(_node_id(v, "added target", n) for v in added)
        if len(set(added_ids)) != len(added_ids):
            raise ValueError(f"added targets repeat an id: {list(added_ids)}")
        node, point = _positions(instance, prefixes, at)
        done = _travelled(instance, prefixes, node, point, travelled)
        out = np.zeros(a, dtype=bool)
        out[list(failed_set)] = True
        if out.all() and len(seen) < n:
            raise ValueError(
                f"every robot has failed and {n - len(seen)} targets remain unvisited: nothing can visit them"
            )
        if time is not None and (
            isinstance(time, bool) or not isinstance(time, numbers.Real) or not np.isfinite(float(time)) or time < 0
        ):
            raise ValueError(f"the situation's time must be a finite number >= 0, got {time!r}")
        if time is not None:  # robots drive at unit speed from time 0: none can have driven further than the clock
            k = int(np.argmax(done))
            if done[k] > float(time) + _TOL * max(1.0, float(time)):
                raise ValueError(
                    f"robot {k} has travelled {done[k]:.6g} by time {float(time):.6g}, but robots drive at unit "
                    "speed from time 0 (the plan's start): it cannot have driven further than the clock"
                )
        return cls._make(
            instance,
            prefixes,
            node,
            point,
            done,
            out,
            added_ids,
            _planned(planned, seen, a, n),
            None if time is None else float(time),
        )

    @classmethod
    def _make(cls, instance, executed, node, point, travelled, failed, added, planned, time=None) -> Situation:
        for array in (node, point, travelled, failed):
            array.setflags(write=False)
        return cls(instance, executed, node, point, travelled, failed, added, planned, time)

    def check_instance(self, instance: Instance) -> None:
        """Raise ``ValueError`` unless ``instance`` is this situation's (the same object or equal contents)."""
        own = self.instance
        if own is instance or (
            own.n_agents == instance.n_agents
            and np.array_equal(own.coords, instance.coords)
            and np.array_equal(own.dist, instance.dist)
        ):
            return
        raise ValueError(f"the situation belongs to another instance ({own!r}, not {instance!r})")

    # -- what is left ---------------------------------------------------------------------------
    @cached_property
    def visited(self) -> np.ndarray:
        """``(n+1,)`` bool: targets visited so far (entry 0, the depot, False)."""
        out = np.zeros(self.instance.n + 1, dtype=bool)
        for route in self.executed:
            out[list(route)] = True
        return out

    @property
    def remaining(self) -> np.ndarray:
        """The unvisited targets, ascending, ``(m,)`` int64."""
        return np.flatnonzero(~self.visited[1:]).astype(np.int64) + 1

    @property
    def active(self) -> np.ndarray:
        """The robots in service, ascending, ``(A',)`` int64."""
        return np.flatnonzero(~self.failed).astype(np.int64)

    @property
    def is_start(self) -> bool:
        """True for a fresh plan: every robot at the depot, nothing visited or travelled, none failed."""
        return bool(
            (self.node == 0).all() and not self.travelled.any() and not self.failed.any() and not self.visited.any()
        )

    def start_rows(self) -> np.ndarray:
        """``(A, n+1)`` distances from each robot's position to the depot and every target."""
        rows = np.empty((self.instance.n_agents, self.instance.n + 1))
        for k in range(self.instance.n_agents):
            if self.node[k] >= 0:
                rows[k] = self.instance.dist[self.node[k]]
            else:
                rows[k] = np.sqrt(((self.instance.coords - self.point[k]) ** 2).sum(axis=1))
        return rows

    # -- scoring a suffix -------------------------------------------------------------------------
    def suffixes(self, routes: Routes) -> list[list[int]]:
        """Split full routes (``executed[k]`` then the new stops) into the new stops per robot.

        Raises:
            ValueError: naming the robot whose route does not start with its executed stops, or a failed
                robot that is given new stops.
        """
        if len(routes) != self.instance.n_agents:
            raise ValueError(f"routes must hold one list per robot ({self.instance.n_agents}), got {len(routes)}")
        out = []
        for k, route in enumerate(routes):
            route = [int(v) for v in route]
            done = list(self.executed[k])
            if route[: len(done)] != done:
                raise ValueError(
                    f"robot {k}'s route must start with its executed stops {done}, got {route[: len(done) + 3]}"
                )
            if self.failed[k] and len(route) > len(done):
                raise ValueError(f"robot {k} has failed and cannot move again, but its route adds {route[len(done) :]}")
            out.append(route[len(done) :])
        return out

    def lengths(self, suffixes: Sequence[Sequence[int]]) -> np.ndarray:
        """``(A,)`` each robot's whole length: travelled, then from where it is through ``suffixes[k]`` to
        the depot, summed edge by edge as the env does (a failed robot: travelled only). No feasibility
        check (see :func:`momtsp_env.replay`)."""
        rows, dist = self.start_rows(), self.instance.dist
        out = self.travelled.copy()
        for k, stops in enumerate(suffixes):
            if self.failed[k]:
                continue
            path = np.asarray(stops, dtype=np.int64)
            if path.size == 0:
                out[k] += rows[k, 0]
                continue
            edges = np.concatenate(([out[k], rows[k, path[0]]], dist[path[:-1], path[1:]], [dist[path[-1], 0]]))
            out[k] = np.cumsum(edges)[-1]
        return out

    def objectives(self, suffixes: Sequence[Sequence[int]]) -> np.ndarray:
        """``(f1, f2)`` of the finished plan, ``(2,)`` float64 (see the module doc)."""
        return objectives_from_lengths(self.lengths(suffixes))

    def residual(self) -> Residual:
        """The left-over problem in the solvers' form (:class:`Residual`)."""
        return Residual(self)

    def describe(self) -> dict:
        """A JSON-able summary: per robot its stops, position, travelled distance and state."""
        return {
            "robots": [
                {
                    "robot": k,
                    "executed": list(self.executed[k]),
                    "at": int(self.node[k]) if self.node[k] >= 0 else self.point[k].tolist(),
                    "travelled": float(self.travelled[k]),
                    "failed": bool(self.failed[k]),
                }
                for k in range(self.instance.n_agents)
            ],
            "remaining": self.remaining.tolist(),
            "added": list(self.added),
            "time": self.time,
        }


def _stop_lists(
    lists, what: str, noun: str, verb: str, a: int, n: int, taken: dict[int, int] | None = None
) -> tuple[tuple[tuple[int, ...], ...], dict[int, int]]:
    """``lists`` checked: one list of target ids per robot, no target twice (``verb`` words the error), none
    in ``taken`` (target -> the robot that visited it); returns the lists as tuples and target -> robot."""
    if isinstance(lists, (str, bytes)) or len(lists) != a:
        raise ValueError(f"{what} must hold one list of {noun} per robot ({a}), got {len(lists)}")
    owner: dict[int, int] = {}
    out = []
    for k, stops in enumerate(lists):
        ids = tuple(_node_id(v, f"{what}[{k}] entry {i}", n) for i, v in enumerate(stops))
        for v in ids:
            if taken is not None and v in taken:
                raise ValueError(f"{what}[{k}] holds target {v}, which robot {taken[v]} has visited")
            if v in owner:
                raise ValueError(f"target {v} is {verb} robot {owner[v]} and robot {k}")
            owner[v] = k
        out.append(ids)
    return tuple(out), owner


def _planned(planned, visited: dict[int, int], a: int, n: int) -> tuple[tuple[int, ...], ...] | None:
    """``planned`` checked: one list per robot of unvisited targets, none planned twice."""
    return None if planned is None else _stop_lists(planned, "planned", "stops", "planned twice: for", a, n, visited)[0]


def _failed_robots(failed: Sequence[int], a: int) -> set[int]:
    """The failed robots' indices, each checked (known, once)."""
    out: set[int] = set()
    for k in failed:
        if isinstance(k, bool) or not isinstance(k, numbers.Integral) or not 0 <= int(k) < a:
            raise ValueError(f"failed robot {k!r} is unknown: robots are 0..{a - 1}")
        if int(k) in out:
            raise ValueError(f"robot {k} fails twice")
        out.add(int(k))
    return out


def _positions(
    instance: Instance, prefixes: Sequence[tuple[int, ...]], at: Sequence[object] | None
) -> tuple[np.ndarray, np.ndarray]:
    """``(node (A,), point (A, 2))`` of each robot: the node it stands on (-1 between stops) and where it is
    (see :meth:`Situation.of`'s ``at``), each checked."""
    a = instance.n_agents
    node = np.full(a, -1, dtype=np.int64)
    point = np.zeros((a, 2))
    euclidean = None
    for k in range(a):
        where = (prefixes[k][-1] if prefixes[k] else 0) if at is None else at[k]
        if isinstance(where, numbers.Integral) and not isinstance(where, bool):
            if int(where) != 0 and (not prefixes[k] or int(where) != prefixes[k][-1]):
                last = prefixes[k][-1] if prefixes[k] else None
                raise ValueError(
                    f"robot {k} is at node {where}, but a robot stands on the depot or on the last "
                    f"target it visited ({last}); give a point (x, y) for a robot between stops"
                )
            node[k] = int(where)
            point[k] = instance.coords[node[k]]
            continue
        try:
            xy = np.array(where, dtype=np.float64).reshape(2)
        except (TypeError, ValueError):
            raise ValueError(f"robot {k}'s position must be a node id or a point (x, y), got {where!r:.60}") from None
        if not np.isfinite(xy).all():
            raise ValueError(f"robot {k}'s position must be finite, got {xy.tolist()}")
        if euclidean is None:
            euclidean = bool(np.array_equal(instance.dist, euclidean_matrix(instance.coords)))
        if not euclidean:
            raise ValueError(
                f"robot {k} is between stops at {xy.tolist()}, but this instance's distances are not "
                "the Euclidean ones of its coordinates (e.g. TSPLIB's rounded ones): place it on a node"
            )
        point[k] = xy
    return node, point


def _travelled(
    instance: Instance,
    prefixes: Sequence[tuple[int, ...]],
    node: np.ndarray,
    point: np.ndarray,
    travelled: Sequence[float] | None,
) -> np.ndarray:
    """``(A,)`` each robot's distance driven: given (checked against its executed stops and position) or
    the length of depot -> executed stops -> its position."""
    a = instance.n_agents
    if travelled is None:
        return np.array([_path_length(instance, prefixes[k], node[k], point[k]) for k in range(a)])
    try:
        done = np.array(travelled, dtype=np.float64).reshape(a)
    except (TypeError, ValueError):
        raise ValueError(f"travelled must hold one distance per robot ({a}), got {travelled!r:.60}") from None
    for k in range(a):
        if not np.isfinite(done[k]) or done[k] < 0:
            raise ValueError(f"robot {k}'s travelled distance must be finite and >= 0, got {done[k]}")
        least = _path_length(instance, prefixes[k], node[k], point[k])
        if done[k] < least - _TOL * max(1.0, least):
            raise ValueError(
                f"robot {k} has travelled {done[k]:.6g}, but its executed stops and position already take {least:.6g}"
            )
    return done


def _path_length(instance: Instance, prefix: tuple[int, ...], node: int, point: np.ndarray) -> float:
    """Length of depot -> ``prefix`` -> the position (``node``, or ``point`` when ``node`` is -1)."""
    path = [0, *prefix]
    length = float(np.sum(instance.dist[path[:-1], path[1:]])) if len(path) > 1 else 0.0
    if node >= 0:
        return length + float(instance.dist[path[-1], node])
    return length + float(np.hypot(*(instance.coords[path[-1]] - point)))


class Residual:
    """The problem left by a :class:`Situation`, as solvers see it.

    Attributes:
        instance: the depot and the ``m`` unvisited targets (residual node ``i`` is target
            ``targets[i-1]``), with ``A'`` agents, the active robots (residual agent ``r`` is robot
            ``robots[r]``); its ``dist`` is the original one restricted to these nodes. None when every
            target is visited (``m = 0``: the only plan left sends each active robot home).
        targets: ``(m,)`` int64 original ids of the residual nodes 1..m.
        robots: ``(A',)`` int64 original indices of the residual agents.
        dist: ``(m+1+S, m+1+S)`` the residual distances plus one row and column per robot that is not at
            the depot (``S`` of them): symmetric, what the local-search kernels walk (entries between
            two start rows are never walked).
        coords: ``(m+1+S, 2)`` the position of every row of ``dist``.
        starts: ``(A',)`` int64 each agent's first row in ``dist``: 0 for a robot at the depot, else its own.
        offsets: ``(A',)`` float64 each agent's travelled distance.
        base: ``(2,)`` the failed robots' part of (f1, f2): the sum and the largest of their lengths.
        symmetric: True when the agents are interchangeable (all at the depot with equal offsets): then a
            route set's agent order and each route's direction do not change (f1, f2).

    For a fresh plan the residual is the instance itself: ``dist`` is ``instance.dist``, every start is 0.
    """

    def __init__(self, situation: Situation) -> None:
        self.situation = situation
        inst = situation.instance
        self.targets = situation.remaining
        self.robots = situation.active
        m, a = self.targets.size, self.robots.size
        if a == 0:
            raise ValueError("every robot has failed: there is nothing to re-plan")
        keep = np.concatenate(([0], self.targets))
        sub = inst.dist if situation.is_start else inst.dist[np.ix_(keep, keep)]
        self.coords = inst.coords[keep]
        if situation.is_start:
            self.instance = inst
            self.dist = np.ascontiguousarray(inst.dist)
        elif m == 0:
            # every target visited: each robot only drives home (Solver.solve answers it before any solver runs,
            # so solve_residual always gets an instance)
            self.instance = None  # type: ignore[assignment]
        else:
            self.instance = Instance(
                inst.coords[keep], a, name=f"{inst.name}@replan" if inst.name else "replan", dist=sub
            )
        away = [k for k in self.robots if situation.node[k] != 0]
        self.starts = np.zeros(a, dtype=np.int64)
        if away and not situation.is_start:
            rows = situation.start_rows()[away][:, keep]  # (S, m+1)
            size = m + 1 + len(away)
            dist = np.zeros((size, size))
            dist[: m + 1, : m + 1] = sub
            dist[m + 1 :, : m + 1] = rows
            dist[: m + 1, m + 1 :] = rows.T
            points = situation.point[away]
            dist[m + 1 :, m + 1 :] = np.sqrt(((points[:, None] - points[None]) ** 2).sum(-1))
            self.dist = dist
            self.coords = np.vstack([self.coords, points])
            for j, k in enumerate(away):
                self.starts[int(np.flatnonzero(self.robots == k)[0])] = m + 1 + j
        elif not situation.is_start:
            self.dist = np.ascontiguousarray(sub)
        self.offsets = situation.travelled[self.robots].astype(np.float64)
        lost = situation.travelled[situation.failed]
        self.base = np.array([lost.sum(), lost.max()]) if lost.size else np.zeros(2)
        self.symmetric = bool((self.starts == 0).all() and (self.offsets == self.offsets[0]).all())

    @property
    def n(self) -> int:
        """Number of unvisited targets ``m``."""
        return int(self.targets.size)

    @property
    def n_agents(self) -> int:
        """Number of active robots ``A'``."""
        return int(self.robots.size)

    def full_routes(self, routes: Sequence[Sequence[int]]) -> list[list[int]]:
        """Residual routes (``A'`` lists of residual nodes 1..m) as every robot's whole route in original
        ids: its executed stops, then the new ones (failed robots: executed only)."""
        if len(routes) != self.n_agents:
            raise ValueError(
                f"a residual solution holds one route per active robot ({self.n_agents}), got {len(routes)}"
            )
        full = [list(route) for route in self.situation.executed]
        for r, route in enumerate(routes):
            full[int(self.robots[r])].extend(int(self.targets[int(v) - 1]) for v in route)
        return full

    def residual_routes(self, routes: Sequence[Sequence[int]]) -> list[list[int]]:
        """The inverse of :meth:`full_routes`: every robot's whole route (original ids, executed stops
        first) as residual routes of the active robots.

        Raises:
            ValueError: as :meth:`Situation.suffixes`, or for a stop that is not an unvisited target.
        """
        index = {int(v): i + 1 for i, v in enumerate(self.targets)}
        suffixes = self.situation.suffixes(routes)
        out = []
        for r in self.robots.tolist():
            missing = [v for v in suffixes[r] if v not in index]
            if missing:
                raise ValueError(f"robot {r}'s new stops {missing} are not targets left to visit")
            out.append([index[v] for v in suffixes[r]])
        return out

    def lengths(self, routes: Sequence[Sequence[int]]) -> np.ndarray:
        """``(A',)`` each agent's whole length for residual ``routes`` (offset + start -> route -> depot)."""
        return self.offsets + route_lengths(self.dist, routes, self.starts)

    def objectives(self, routes: Sequence[Sequence[int]]) -> np.ndarray:
        """``(f1, f2)`` of residual ``routes`` with the failed robots' part (internal fitness; reported
        objectives come from :func:`momtsp_env.replay`)."""
        lengths = self.lengths(routes)
        return np.array([self.base[0] + lengths.sum(), max(self.base[1], lengths.max())])


def residual_of(instance: Instance, situation: Situation | None) -> Residual:
    """The residual of ``situation`` (a fresh start of ``instance`` when None).

    Raises:
        ValueError: if ``situation`` belongs to another instance.
    """
    if situation is None:
        return Situation.start(instance).residual()
    if not isinstance(situation, Situation):
        raise ValueError(f"situation must be a momtsp_env.Situation, got {type(situation).__name__}")
    situation.check_instance(instance)
    return situation.residual()
