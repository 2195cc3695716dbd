"""Naive repair of the current plan: the baseline every re-planner must beat.

Each robot in service keeps the stops the plan still had for it (:attr:`momtsp_env.Situation.planned`);
the orphaned targets (a failed robot's planned stops, then the added targets, in id order) are inserted
one at a time where they lengthen the total least (cheapest insertion over every position of every
route in service, ties to the lowest robot and position). One plan, in microseconds: what a
dispatcher does without a solver.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from momtsp_env import Residual

from .base import Callback, Solver

__all__ = ["RepairConfig", "RepairSolver", "cheapest_insertion"]


@dataclass
class RepairConfig:
    """The repair has no parameters."""

    RANGES: ClassVar[dict] = {}

    progress: bool = True
    """kept for the common interface; the repair shows no bar"""


def cheapest_insertion(dist: np.ndarray, starts: np.ndarray, routes: list[list[int]], nodes) -> list[list[int]]:
    """Insert ``nodes`` one at a time into ``routes`` (each from row ``starts[r]`` of ``dist``, back to 0)
    where the total length grows least; returns the new routes."""
    routes = [list(r) for r in routes]
    for v in nodes:
        best = (np.inf, 0, 0)
        for r, route in enumerate(routes):
            path = np.array([starts[r], *route, 0])
            grow = dist[path[:-1], v] + dist[v, path[1:]] - dist[path[:-1], path[1:]]  # insert before position i
            i = int(np.argmin(grow))
            if grow[i] < best[0]:
                best = (float(grow[i]), r, i)
        _, r, i = best
        routes[r].insert(i, int(v))
    return routes


class RepairSolver(Solver):
    name = "repair"

    def solve_residual(self, problem: Residual, *, seed: int = 0, callback: Callback | None = None):
        """The repaired plan (``seed`` is unused: the result is deterministic).

        Raises:
            ValueError: for a situation that does not know the current plan (``planned``; a fresh plan
                has nothing to repair).
        """
        situation = problem.situation
        if situation.planned is None:
            raise ValueError(
                "repair needs the current plan: a situation with its planned stops "
                "(momtsp_env.situation_after gives them); a fresh plan has nothing to repair"
            )
        start = time.perf_counter()
        index = {int(v): i + 1 for i, v in enumerate(problem.targets)}
        kept = [[index[v] for v in situation.planned[int(k)]] for k in problem.robots]
        placed = {v for route in kept for v in route}
        orphans = [i for i in range(1, problem.n + 1) if i not in placed]
        routes = cheapest_insertion(problem.dist, problem.starts, kept, orphans)
        if callback is not None:
            callback(1, problem.objectives(routes)[None])
        return [routes], {"seconds": time.perf_counter() - start, "orphans": len(orphans)}
