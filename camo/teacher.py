"""Teacher forcing: a route set as the action sequence of each decoder, by one canonical rule.

A route set does not fix the order in which CAMO's decoder would build it: which agent acts when,
which agent gets which route, in which direction each route is driven. The rule:

1. **Orientation and assignment: as given.** Route ``k`` is agent ``k``'s, driven in the order listed.
   A pseudo-label keeps those of the labelling model's own sample (the local search keeps each
   route's slot and, mostly, its direction), so the model is taught its own habits there. Measured
   on the shipped camo.pt's greedy solutions (8 instances each at N50A3 / N100A4): re-oriented from
   the end nearer the depot and reassigned longest-first, its own solutions had a log-likelihood of
   -3.3 / -4.0 per node under it; as given, -1.3 / -1.5. :func:`canonical_routes` gives the one
   canonical form (nearer end first, longest route to agent 0, idle agents last) for route sets
   with no such origin.
2. **Interleaving**, by decoder:

- **Collaborative decoder (CAMO, the AEC env).** The agent that acts next is the unfinished agent
  with the smallest distance travelled so far (ties: the lowest index), as if robots drove at one
  speed and the one that arrives first chooses first. It visits its next node, or, its route done,
  returns (node 0) and is finished. The sequence ends with the last visit, where the game sends every
  unfinished agent home. Actions ``(T, 2)`` rows ``(agent, node)``; ``T <= n + A``.
- **Parallel decoder (MO-PARCO, the parallel env).** Every unfinished agent moves each step: agent
  ``k`` visits the ``t``-th node of its route at step ``t``, and node 0 (return, finished) at step
  ``len(route_k)``. Routes are disjoint, so no step has a conflict. Actions ``(T, A)`` (0 for agents
  already finished); ``T = longest route``; the last step that visits a node ends the episode.

An agent whose route is empty finishes at its first turn. Both replay to the same routes and
objectives (tests/test_teacher.py); the log-likelihood of a
sequence under a model is :func:`camo.rollout.rollout` / :func:`camo.parco.parco_rollout` with
``forced`` actions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["canonical_routes", "collaborative_actions", "parallel_actions", "pad_actions"]


def _length(route: Sequence[int], dist: np.ndarray) -> float:
    stops = [0, *route, 0]
    return float(sum(dist[a, b] for a, b in zip(stops[:-1], stops[1:])))


def canonical_routes(routes: Sequence[Sequence[int]], dist: np.ndarray) -> list[list[int]]:
    """``routes`` (A lists of nodes 1..n) in canonical form: each driven from the end nearer the depot
    (``dist[0, first] > dist[last, 0]`` reverses it; ties: the smaller end node first), non-empty
    routes in descending length (ties: smaller first node first), idle agents last; ``dist: (n+1, n+1)``."""
    oriented = []
    for route in routes:
        r = [int(v) for v in route]
        if r and (dist[0, r[0]] > dist[r[-1], 0] or (dist[0, r[0]] == dist[r[-1], 0] and r[-1] < r[0])):
            r.reverse()
        oriented.append(r)
    busy = sorted((r for r in oriented if r), key=lambda r: (-_length(r, dist), r[0]))
    return busy + [[] for r in oriented if not r]


def collaborative_actions(routes: Sequence[Sequence[int]], dist: np.ndarray) -> np.ndarray:
    """The collaborative decoder's ``(T, 2)`` int64 ``(agent, node)`` sequence of ``routes`` (the module's rule)."""
    routes = [[int(v) for v in r] for r in routes]
    a = len(routes)
    remaining = sum(len(r) for r in routes)
    if remaining == 0:
        raise ValueError("a route set needs at least one node")
    length, position, done, nxt = np.zeros(a), [0] * a, [False] * a, [0] * a
    actions = []
    while remaining:
        k = min((i for i in range(a) if not done[i]), key=lambda i: (length[i], i))
        if nxt[k] == len(routes[k]):
            node, done[k] = 0, True
        else:
            node = routes[k][nxt[k]]
            nxt[k] += 1
            remaining -= 1
        length[k] += dist[position[k], node]
        position[k] = node
        actions.append((k, node))
    return np.asarray(actions, dtype=np.int64)


def parallel_actions(routes: Sequence[Sequence[int]], dist: np.ndarray) -> np.ndarray:
    """The parallel decoder's ``(T, A)`` int64 joint steps of ``routes`` (the module's rule)."""
    steps = max(len(r) for r in routes)
    if steps == 0:
        raise ValueError("a route set needs at least one node")
    actions = np.zeros((steps, len(routes)), dtype=np.int64)
    for k, route in enumerate(routes):
        actions[: len(route), k] = route
    return actions


def pad_actions(sequences: Sequence[np.ndarray], steps: int) -> np.ndarray:
    """Stack ``sequences`` (each ``(T_i, W)``) into ``(len, steps, W)``, padded with 0 (the dummy action)."""
    width = sequences[0].shape[1]
    out = np.zeros((len(sequences), steps, width), dtype=np.int64)
    for i, seq in enumerate(sequences):
        if len(seq) > steps:
            raise ValueError(f"sequence {i} has {len(seq)} steps, more than {steps}")
        out[i, : len(seq)] = seq
    return out
