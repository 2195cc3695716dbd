"""An example solver from another package: one nearest-neighbour tour from the depot, cut into one piece per
robot at random places, many times (seeded); ``solvers.base.Solver`` replays every plan and keeps the front.

Installed (``pip install examples/plugin``), it is the solver ``greedy-split`` of ``momtsp solve --method``,
``momtsp reproduce ... --methods``, ``momtsp compare`` and ``solvers.get_solver``, through the entry point in
``pyproject.toml``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solvers.base import Solver

__all__ = ["GreedySplitConfig", "GreedySplitSolver"]


@dataclass
class GreedySplitConfig:
    """How many random cuts of the tour to try."""

    restarts: int = 200
    """plans made (each a random choice of the robots' cut points in the tour)"""


class GreedySplitSolver(Solver):
    """Random-restart splits of a nearest-neighbour tour (the config: :class:`GreedySplitConfig`)."""

    name = "greedy-split"
    config_class = GreedySplitConfig

    def solve_residual(self, problem, *, seed: int = 0, callback=None):
        n, agents, dist = problem.n, problem.n_agents, problem.dist
        tour, left, here = [], set(range(1, n + 1)), 0
        while left:
            here = min(left, key=lambda j: dist[here, j])
            tour.append(here)
            left.remove(here)
        rng = np.random.default_rng(seed)
        plans = []
        for _ in range(self.config.restarts):
            cuts = sorted(rng.choice(np.arange(1, n), size=min(agents - 1, n - 1), replace=False).tolist())
            pieces = [tour[a:b] for a, b in zip([0, *cuts], [*cuts, n])]
            plans.append(pieces + [[] for _ in range(agents - len(pieces))])
        return plans, {"restarts": self.config.restarts}
