"""The one definition of the two MOMTSP objectives.

f1 = total length of all tours, f2 = makespan (the longest tour); both minimised. A tour's length
is accumulated edge by edge in visiting order (depot, nodes..., depot) and f1 adds the agents'
lengths in agent order; the AEC environment accumulates the same sums in the same order, so
``evaluate`` and ``replay`` agree to the last bit.

Every reported objective comes from :func:`momtsp_env.replay`. The solvers also compute (f1, f2)
or a scalarisation of it in their own fast paths, as their internal fitness; each is pinned to this
module by a test:

- ``game.MomtspGame`` (AEC and parallel envs): lengths edge by edge; pinned by tests/test_objectives.py::test_replay_equals_evaluate_bitwise, tests/test_parallel.py (random play)
- ``solvers.encoding.population_objectives``: (f1, f2) of delimiter encodings; pinned by tests/test_local_search.py::test_encoding_roundtrip_objectives_and_canonical_hash
- ``solvers.local_search`` deltas and ``_g``: new route lengths of a move; weighted sum / Tchebycheff; pinned by tests/test_local_search.py::test_every_delta_equals_recomputation_and_keeps_feasibility
- ``solvers.reference.split_tour``: route lengths of a split giant tour; pinned by tests/test_reference.py::test_split_is_optimal
- ``solvers.exact`` (Held-Karp): shortest tour of every node subset; pinned by tests/test_exact.py::test_exact_equals_brute_force
- ``solvers.greedy``: increments of f1, f2 of one more node; pinned by tests/test_cli.py::test_greedy_follows_the_preference
- ``camo.state`` / ``camo.parco`` (torch): lengths of B x K rollouts; pinned by tests/test_camo.py / tests/test_parco.py: sampled rollouts match the env
- ``camo.tchebycheff`` (torch) and ``momtsp_env.scalarization`` (numpy): max_j lam_j f_j (z* = 0); pinned by tests/test_wrappers.py::test_tchebycheff_episode_sum
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .instance import Instance
from .routes import Routes, check_routes

__all__ = ["route_lengths", "objectives_from_lengths", "evaluate"]


def route_lengths(dist: np.ndarray, routes: Routes, starts: Sequence[int] | np.ndarray | None = None) -> np.ndarray:
    """Length of each tour, ``(n_agents,)`` float64, from ``dist: (n+1, n+1)``: closed at the depot, or
    from ``starts[k]`` (a robot part-way: a residual problem's start nodes) through the route to the depot.

    No feasibility check: use :func:`evaluate` for untrusted routes.
    """
    lengths = np.zeros(len(routes), dtype=np.float64)
    for agent, route in enumerate(routes):
        start = 0 if starts is None else int(starts[agent])
        if len(route) == 0 and start == 0:
            continue
        path = np.concatenate(([start], np.asarray(route, dtype=np.int64), [0]))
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
