"""The one solver interface of the project.

``solver.solve(instance, *, seed, callback=None) -> ParetoSet``. Every solver returns its final
route sets; :func:`pareto_set` replays them through :func:`momtsp_env.replay` and keeps the
non-dominated ones, so reported objectives never come from a solver's own arithmetic.
"""

from __future__ import annotations

import abc
import dataclasses
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from momtsp_env import Instance, non_dominated, pick, replay_many, route_lengths

__all__ = ["ParetoSet", "Solver", "Callback", "pareto_set"]

#: Called after each generation/iteration with ``(generation, points)``: the current
#: non-dominated objective vectors ``(k, 2)`` of the search (internal fitness, for convergence plots).
Callback = Callable[[int, np.ndarray], None]


@dataclass
class ParetoSet:
    """A solver's answer for one instance.

    Attributes:
        routes: ``k`` route sets (the project's route format), in ``points`` order.
        points: ``(k, 2)`` objective vectors (f1, f2) from :func:`momtsp_env.replay`, f1 ascending,
            mutually non-dominated.
        info: solver statistics (generations run, seconds, ...).
    """

    routes: list[list[list[int]]]
    points: np.ndarray
    info: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.routes)

    def pick(self, preference: object) -> int:
        """Index of the solution a preference picks (:func:`momtsp_env.pick`, the one pick rule)."""
        if len(self.points) == 0:
            raise ValueError("an empty front has no solution to pick")
        return pick(self.points, preference)

    def to_csv(self, scale: float = 1.0) -> str:
        """The front as CSV text: ``solution,f1,f2`` per row, objectives times ``scale`` (a
        :class:`momtsp_env.Site`'s ``scale`` gives the file's units)."""
        lines = ["solution,f1,f2"] + [f"{i},{f1 * scale:.10g},{f2 * scale:.10g}" for i, (f1, f2) in enumerate(self.points)]
        return "\n".join(lines) + "\n"

    def to_json(self, instance: Instance, names: Sequence[str] | None = None, scale: float = 1.0) -> str:
        """Every solution's routes as JSON: per solution f1, f2 and per agent the ordered stops (names,
        depot at both ends) and the length, all distances times ``scale``."""
        names = list(names) if names is not None else ["depot"] + [str(i) for i in range(1, instance.n + 1)]
        if len(names) != instance.n + 1:
            raise ValueError(f"names must give the depot and every node ({instance.n + 1}), got {len(names)}")
        lengths = [route_lengths(instance.dist, routes) for routes in self.routes]
        solutions = [{
            "solution": i, "f1": float(self.points[i][0] * scale), "f2": float(self.points[i][1] * scale),
            "agents": [{"agent": a, "stops": [names[0], *(names[v] for v in route), names[0]] if route else [names[0]],
                        "length": float(lengths[i][a] * scale)} for a, route in enumerate(routes)],
        } for i, routes in enumerate(self.routes)]
        return json.dumps({"instance": instance.name, "n_agents": instance.n_agents, "solutions": solutions}, indent=1)


def pareto_set(instance: Instance, solutions: Sequence[Sequence[Sequence[int]]], info: dict | None = None) -> ParetoSet:
    """Replay ``solutions`` on ``instance`` and keep the non-dominated ones (duplicates once)."""
    if len(solutions) == 0:
        raise ValueError("a solver returned no solution")
    points = replay_many(instance, list(solutions))
    keep = non_dominated(points)
    routes = [[list(map(int, r)) for r in solutions[i]] for i in keep]
    return ParetoSet(routes=routes, points=points[keep], info=dict(info or {}))


class Solver(abc.ABC):
    """Base class: a solver holds its config dataclass and solves one instance at a time."""

    #: registry name, e.g. ``"nsga2"``
    name: str = ""

    def __init__(self, config) -> None:
        self.config = config

    @abc.abstractmethod
    def solve(self, instance: Instance, *, seed: int, callback: Callback | None = None) -> ParetoSet:
        """Approximate the Pareto front of ``instance``; the same seed gives the same result."""

    def prepare(self) -> None:
        """Compile or load what the solver needs once per process (numba kernels, ...), so that a
        timed ``solve`` measures solving; ``solve`` calls it itself when it shows a progress bar."""

    def __repr__(self) -> str:
        fields = ", ".join(f"{f.name}={getattr(self.config, f.name)!r}" for f in dataclasses.fields(self.config))
        return f"{type(self).__name__}({fields})"
