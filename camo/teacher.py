"""Teacher forcing: a pseudo-label as the action sequence each decoder is trained to take.

A pseudo-label is the labelling model's own best sample, edited by the local search
(:mod:`camo.pseudo_labels`). A route set alone does not fix how a decoder builds it (which agent
acts when, which agent gets which route, which way round each is driven), and the rule decides how
far the model is asked to change its habits. The rule: **keep the sample's**.

1. **Agents and directions: the sample's.** Route ``k`` is agent ``k``'s, driven as listed (the local
   search keeps each route's slot and, mostly, its direction); an empty route 0 swaps places with
   the first non-empty one, since agent 0 makes the first move (the sample's forced POMO start).
2. **Order of moves (CAMO's collaborative decoder): the sample's, as far as the edits allow.** The
   first move is agent 0's first stop; then, of the unfinished agents, the one whose next event came
   first in the sample acts: its next stop (at the step the sample visited that node) or, its route
   done, going home (at the step the sample sent it home, and not before the step after its last
   stop). Where the local search changed nothing, this is the sample's own sequence.
3. **MO-PARCO's parallel decoder:** every unfinished agent moves each step, agent ``k`` to the ``t``-th
   stop of its route at step ``t`` and home at step ``len(route_k)``; routes are disjoint, so no step
   has a conflict.

Rules tried before this one (runs/README.md), each from the shipped camo.pt on the same labels:
canonical re-orientation (nearer end first, longest route to agent 0) with "the agent that has
travelled least acts next"; the sample's agents and directions with that turn rule; and the model's
own greedy agent choice. Under the turn rule the model's own best samples had a cross-entropy of
1.08 nats per node, and the node and agent entropies of the shipped model rose from 0.24 / 0.07 to
0.61 / 0.15 nats in 5 epochs while its validation HV fell; the model-led rule collapsed in one epoch.

The first action is the rollout's ``first_nodes`` (not imitated: it was a random forced start when
the label was made). The forced rollouts replay to the labels' routes and objectives
(tests/test_teacher.py).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["lead_route_first", "sample_order_actions", "parallel_actions", "pad_actions", "check_route_set"]


def check_route_set(routes: Sequence[Sequence[int]], n: int) -> None:
    """Refuse a route set that does not visit each node 1..n exactly once."""
    stops = sorted(int(v) for r in routes for v in r)
    if stops != list(range(1, n + 1)):
        raise ValueError(f"a route set must visit each of the nodes 1..{n} once, this one visits {stops}")


def lead_route_first(routes: Sequence[Sequence[int]]) -> tuple[list[list[int]], list[int]]:
    """``routes`` as lists with an empty route 0 swapped with the first non-empty route, and the
    permutation applied (new agent ``k`` was agent ``order[k]``)."""
    out = [[int(v) for v in r] for r in routes]
    order = list(range(len(out)))
    if not any(out):
        raise ValueError("a route set needs at least one node")
    if not out[0]:
        k = next(i for i, r in enumerate(out) if r)
        out[0], out[k] = out[k], out[0]
        order[0], order[k] = order[k], order[0]
    return out, order


def sample_order_actions(routes: Sequence[Sequence[int]], visit_step: np.ndarray, home_step: np.ndarray) -> np.ndarray:
    """The collaborative decoder's ``(T, 2)`` ``(agent, node)`` sequence of ``routes`` in the sample's
    order: ``visit_step: (n+1,)`` the step the sample visited each node at, ``home_step: (A,)`` the step
    it sent each agent home at (:func:`camo.pseudo_labels.sample_times`). Includes the first move."""
    routes, order = lead_route_first(routes)
    home = [int(home_step[k]) for k in order]
    a, remaining = len(routes), sum(len(r) for r in routes)
    nxt, done = [0] * a, [False] * a
    actions = [(0, routes[0][0])]
    nxt[0], remaining = 1, remaining - 1

    def key(k: int) -> tuple[float, int]:
        if nxt[k] < len(routes[k]):
            return float(visit_step[routes[k][nxt[k]]]), k
        last = float(visit_step[routes[k][-1]]) + 0.5 if routes[k] else -1.0
        return max(float(home[k]), last), k

    while remaining:
        k = min((i for i in range(a) if not done[i]), key=key)
        if nxt[k] < len(routes[k]):
            actions.append((k, routes[k][nxt[k]]))
            nxt[k] += 1
            remaining -= 1
        else:
            actions.append((k, 0))
            done[k] = True
    return np.asarray(actions, dtype=np.int64)


def parallel_actions(routes: Sequence[Sequence[int]]) -> np.ndarray:
    """The parallel decoder's ``(T, A)`` joint steps of ``routes`` (:func:`lead_route_first`)."""
    routes, _ = lead_route_first(routes)
    actions = np.zeros((max(len(r) for r in routes), len(routes)), dtype=np.int64)
    for k, route in enumerate(routes):
        actions[: len(route), k] = route
    return actions


def pad_actions(sequences: Sequence[np.ndarray], steps: int) -> np.ndarray:
    """Stack ``sequences`` (each ``(T_i, W)``) into ``(len, steps, W)``, padded with 0 (the dummy action)."""
    out = np.zeros((len(sequences), steps, sequences[0].shape[1]), dtype=np.int64)
    for i, seq in enumerate(sequences):
        if len(seq) > steps:
            raise ValueError(f"sequence {i} has {len(seq)} steps, more than {steps}")
        out[i, : len(seq)] = seq
    return out
