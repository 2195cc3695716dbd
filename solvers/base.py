"""The one solver interface of the project.

``solver.solve(instance, *, seed, callback=None) -> ParetoSet``. Every solver returns its final
route sets; :func:`pareto_set` replays them through :func:`momtsp_env.replay` and keeps the
non-dominated ones, so reported objectives never come from a solver's own arithmetic.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from momtsp_env import Instance, non_dominated, replay_many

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

    def __repr__(self) -> str:
        fields = ", ".join(f"{f.name}={getattr(self.config, f.name)!r}" for f in dataclasses.fields(self.config))
        return f"{type(self).__name__}({fields})"
