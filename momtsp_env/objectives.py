"""The one definition of the two MOMTSP objectives.

f1 = total length of all tours, f2 = makespan (the longest tour); both minimised. A tour's length
is accumulated edge by edge in visiting order (depot, nodes..., depot) and f1 adds the agents'
lengths in agent order; the AEC environment accumulates the same sums in the same order, so
``evaluate`` and ``replay`` agree to the last bit.
"""

from __future__ import annotations

import numpy as np

from .instance import Instance
from .routes import Routes, check_routes

__all__ = ["route_lengths", "objectives_from_lengths", "evaluate"]


def route_lengths(dist: np.ndarray, routes: Routes) -> np.ndarray:
    """Length of each closed tour, ``(n_agents,)`` float64, from ``dist: (n+1, n+1)``.

    No feasibility check: use :func:`evaluate` for untrusted routes.
    """
    lengths = np.zeros(len(routes), dtype=np.float64)
    for agent, route in enumerate(routes):
        if len(route) == 0:
            continue
        path = np.concatenate(([0], np.asarray(route, dtype=np.int64), [0]))
        lengths[agent] = np.cumsum(dist[path[:-1], path[1:]])[-1]
    return lengths


def objectives_from_lengths(lengths: np.ndarray) -> np.ndarray:
    """``(f1, f2)`` as ``(2,)`` float64 from the agents' tour lengths ``(n_agents,)``.

    f1 is summed sequentially in agent order (not pairwise) so every caller gets the same bits.
    """
    lengths = np.asarray(lengths, dtype=np.float64)
    if lengths.size == 0:
        return np.zeros(2)
    return np.array([np.cumsum(lengths)[-1], lengths.max()])


def evaluate(instance: Instance, routes: Routes) -> np.ndarray:
    """Objective vector ``(f1, f2)`` of a solution, shape ``(2,)`` float64.

    Raises:
        ValueError: if ``routes`` is not a feasible solution of ``instance`` (see
            :func:`momtsp_env.routes.check_routes`).
    """
    checked = check_routes(routes, instance.n, instance.n_agents)
    return objectives_from_lengths(route_lengths(instance.dist, checked))
