"""The one route format of the project, its feasibility check and the giant-tour form.

Routes are a list of ``n_agents`` lists of node indices (1..n) in visiting order; the depot is
implicit at both ends and an empty list is an idle agent. ``[[3, 1], [], [2]]`` means agent 0
goes 0-3-1-0, agent 1 stays at the depot, agent 2 goes 0-2-0.

The giant-tour form ``[0, tour_0..., 0, tour_1..., 0, ..., 0]`` (``n + n_agents + 1`` entries,
two consecutive zeros for an idle agent) is what the reference data in ``shared/data/reference``
store.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["Routes", "check_routes", "routes_from_giant_tour", "giant_tour"]

Routes = Sequence[Sequence[int] | np.ndarray]


def _as_route(route: object, agent: int) -> np.ndarray:
    try:
        arr = np.asarray(route)
    except ValueError:
        raise ValueError(f"route of agent {agent} must be a flat list of node indices, got {route!r:.80}") from None
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    if arr.ndim != 1:
        raise ValueError(f"route of agent {agent} must be a flat list of node indices, got shape {arr.shape}")
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"route of agent {agent} must hold integer node indices, got {arr.tolist()!r:.80}")
    return arr.astype(np.int64, copy=False)


def check_routes(routes: Routes, n: int, n_agents: int) -> list[np.ndarray]:
    """Check that ``routes`` is a feasible MOMTSP solution and return it as int64 arrays.

    Feasible: exactly ``n_agents`` routes, every index in 1..n, every node visited exactly once.

    Raises:
        ValueError: naming the agent, node or count that breaks the rule.
    """
    if isinstance(routes, (str, bytes)) or not isinstance(routes, (Sequence, np.ndarray)):
        raise ValueError(f"routes must be a list of {n_agents} node lists, got {type(routes).__name__}")
    if len(routes) != n_agents:
        raise ValueError(f"routes must hold one list per agent: expected {n_agents}, got {len(routes)}")
    arrays = [_as_route(r, a) for a, r in enumerate(routes)]
    for agent, arr in enumerate(arrays):
        if arr.size and (arr.min() < 1 or arr.max() > n):
            bad = int(arr[(arr < 1) | (arr > n)][0])
            why = "the depot 0 is implicit at both ends of a route" if bad == 0 else f"nodes are 1..{n}"
            raise ValueError(f"route of agent {agent} holds node {bad}: {why}")
    counts = np.bincount(np.concatenate(arrays), minlength=n + 1) if n else np.zeros(1, dtype=np.int64)
    if (counts[1:] > 1).any():
        node = int(np.flatnonzero(counts[1:] > 1)[0]) + 1
        owners = [a for a, arr in enumerate(arrays) if node in arr]
        raise ValueError(f"node {node} is visited {counts[node]} times (agents {owners}); each node exactly once")
    missing = np.flatnonzero(counts[1:] == 0) + 1
    if missing.size:
        shown = missing[:10].tolist()
        more = f" and {missing.size - 10} more" if missing.size > 10 else ""
        raise ValueError(f"nodes {shown}{more} are not visited; each node exactly once")
    return arrays


def routes_from_giant_tour(tour: Sequence[int], n_agents: int) -> list[list[int]]:
    """Split ``[0, t0..., 0, t1..., 0, ..., 0]`` into ``n_agents`` routes (depot zeros removed)."""
    arr = np.asarray(tour, dtype=np.int64).ravel()
    zeros = np.flatnonzero(arr == 0)
    if arr.size < 2 or arr[0] != 0 or arr[-1] != 0 or zeros.size != n_agents + 1:
        raise ValueError(
            f"a giant tour for {n_agents} agents starts and ends with 0 and holds {n_agents + 1} zeros, "
            f"got {zeros.size} zeros in {arr.tolist()!r:.120}"
        )
    return [arr[zeros[i] + 1 : zeros[i + 1]].tolist() for i in range(n_agents)]


def giant_tour(routes: Routes) -> np.ndarray:
    """The giant-tour form of ``routes``: ``[0, r0..., 0, r1..., 0, ..., 0]`` as int64."""
    parts: list[int] = [0]
    for route in routes:
        parts.extend(int(v) for v in route)
        parts.append(0)
    return np.asarray(parts, dtype=np.int64)
