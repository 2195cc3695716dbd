"""The one solver interface of the project.

``solver.solve(instance, *, seed, callback=None, situation=None) -> ParetoSet``. With a ``situation``
(:class:`momtsp_env.Situation`, a plan part-way: robots mid-route, failed robots, added targets) the
solver re-plans what is left. Either way a solver implements one method, :meth:`Solver.solve_residual`,
on the left-over problem (:class:`momtsp_env.Residual`; for a fresh plan, the instance itself); the
base class maps its routes back to whole routes and :func:`pareto_set` replays them through
:func:`momtsp_env.replay` (from the situation) and keeps the non-dominated ones, so reported
objectives never come from a solver's own arithmetic.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from momtsp_env import Instance, Residual, Situation, clearly_dominated, non_dominated, pick, replay_many, residual_of

__all__ = ["ParetoSet", "Solver", "Callback", "pareto_set", "prepare_once", "tiny_instance"]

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
        lines = ["solution,f1,f2"] + [
            f"{i},{f1 * scale:.10g},{f2 * scale:.10g}" for i, (f1, f2) in enumerate(self.points)
        ]
        return "\n".join(lines) + "\n"


def pareto_set(
    instance: Instance,
    solutions: Sequence[Sequence[Sequence[int]]],
    info: dict | None = None,
    situation: Situation | None = None,
) -> ParetoSet:
    """Replay ``solutions`` on ``instance`` (from ``situation`` when given: whole routes, executed stops
    first) and keep the non-dominated ones (duplicates once)."""
    if len(solutions) == 0:
        raise ValueError("a solver returned no solution")
    points = replay_many(instance, list(solutions), situation)
    keep = non_dominated(points)
    routes = [[list(map(int, r)) for r in solutions[i]] for i in keep]
    return ParetoSet(routes=routes, points=points[keep], info=dict(info or {}))


#: what this process has prepared (:func:`prepare_once`)
_PREPARED: set[str] = set()


def prepare_once(key: str, work: Callable[[], object]) -> None:
    """Run ``work`` (compile kernels, load a model) the first time ``key`` is asked for in this process."""
    if key not in _PREPARED:
        work()
        _PREPARED.add(key)


def tiny_instance() -> Instance:
    """A 7-target, 2-agent instance to warm a solver up on."""
    return Instance(np.random.default_rng(0).random((8, 2)), 2, name="warm-up")


class Solver(abc.ABC):
    """Base class: a solver holds its config dataclass and solves one instance at a time."""

    #: registry name, e.g. ``"nsga2"``
    name: str = ""

    def __init__(self, config) -> None:
        self.config = config

    def solve(
        self, instance: Instance, *, seed: int = 0, callback: Callback | None = None, situation: Situation | None = None
    ) -> ParetoSet:
        """Approximate the Pareto front of ``instance``, or with ``situation`` (whose instance is
        ``instance``) the front of whole plans that keep its executed part; the same seed gives the
        same result. A situation with every target visited has one plan left: each robot drives home."""
        residual = residual_of(instance, situation)
        solutions: list[list[list[int]]]
        if residual.instance is None:
            solutions, info = [[[] for _ in range(residual.n_agents)]], {"seconds": 0.0}
        else:
            solutions, info = self.solve_residual(residual, seed=seed, callback=callback)
            if len(solutions) > 1:  # replay (O(n) env steps each) only what can be on the front
                fast = np.array([residual.objectives(routes) for routes in solutions])
                solutions = [solutions[i] for i in np.flatnonzero(~clearly_dominated(fast))]
        return pareto_set(instance, [residual.full_routes(routes) for routes in solutions], info, situation)

    @abc.abstractmethod
    def solve_residual(
        self, problem: Residual, *, seed: int, callback: Callback | None = None
    ) -> tuple[list[list[list[int]]], dict]:
        """Route sets of ``problem`` (residual node ids 1..m, one route per active robot, each from the
        robot's start: ``problem.starts``, ``problem.offsets``) and the solver's statistics."""

    def prepare(self) -> None:
        """Compile or load what the solver needs once per process (numba kernels, ...), so that a
        timed ``solve`` measures solving; ``solve`` calls it itself when it shows a progress bar."""

    def __repr__(self) -> str:
        fields = ", ".join(f"{f.name}={getattr(self.config, f.name)!r}" for f in dataclasses.fields(self.config))
        return f"{type(self).__name__}({fields})"
