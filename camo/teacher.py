"""Teacher forcing: a route set as what each decoder is made to do, by one rule.

A route set does not fix how a decoder would build it: which agent acts when, which agent gets which
route, in which direction each route is driven. The rule:

1. **Assignment and direction: as given.** Route ``k`` is agent ``k``'s, driven in the order listed,
   except that an empty route 0 swaps places with the first non-empty route (agent 0 makes the
   first move, a POMO start). A pseudo-label keeps the agents and directions of the labelling
   model's own sample (the local search keeps each route's slot and, mostly, its direction): the
   shipped camo.pt's own greedy solutions had a log-likelihood of -3.3 / -4.0 nats per node under it
   (N50A3 / N100A4, 8 instances each) once re-oriented from the end nearer the depot and reassigned
   longest-first, -1.3 / -1.5 as given (with the interleaving fixed to "least travelled first").
2. **Which agent acts next** (the collaborative decoder, CAMO): the unfinished agent that has
   travelled least (ties: the lowest index), as if robots drove at one speed and the one that
   arrives first chooses first (the env's default turn rule); it goes to its route's next stop, or
   home (node 0, finished) once its route is done. Two other rules were tried (runs/README.md): the
   canonical re-orientation above, and the model's own greedy agent choice (the label giving only
   where it goes, the loss also counting the chosen agent to keep those choices steady). The
   latter collapsed within one epoch: the shipped model began to send agents home at once
   (validation HV 0.4022 -> 0.3835; at the preference (0, 1) an agent idle and the makespan 3.8-4.4
   instead of 2.8-3.4 on three N50A3 instances).
3. **The parallel decoder** (MO-PARCO): every unfinished agent moves each step, agent ``k`` to the
   ``t``-th stop of its route at step ``t`` and home at step ``len(route_k)``; routes are disjoint, so
   no step has a conflict.

Both take the same ``(A, L)`` table of stops (:func:`route_table`, 0-padded); the first stop of
route 0 is the rollout's ``first_nodes``, not imitated: it was a random forced start when the label
was made, and imitating it would teach the first-node scores that rank the POMO starts to be flat.
The forced rollouts replay to the same routes and objectives (tests/test_teacher.py); their
``log_prob`` is the log-likelihood of the choices (:func:`camo.rollout.rollout`,
:func:`camo.parco.parco_rollout` with ``forced``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["lead_route_first", "route_table"]


def lead_route_first(routes: Sequence[Sequence[int]]) -> list[list[int]]:
    """``routes`` as lists, an empty route 0 swapped with the first non-empty route."""
    out = [[int(v) for v in r] for r in routes]
    if not any(out):
        raise ValueError("a route set needs at least one node")
    if not out[0]:
        k = next(i for i, r in enumerate(out) if r)
        out[0], out[k] = out[k], out[0]
    return out


def route_table(route_sets: Sequence[Sequence[Sequence[int]]], n: int) -> np.ndarray:
    """``(len(route_sets), A, n)`` int64 stops of each route set (:func:`lead_route_first`), 0-padded;
    each set must visit every node 1..n exactly once."""
    tables = [lead_route_first(r) for r in route_sets]
    a = len(tables[0])
    out = np.zeros((len(tables), a, n), dtype=np.int64)
    for i, routes in enumerate(tables):
        if len(routes) != a:
            raise ValueError(f"route set {i} has {len(routes)} routes, the first has {a}")
        stops = sorted(v for r in routes for v in r)
        if stops != list(range(1, n + 1)):
            raise ValueError(f"route set {i} must visit each of the nodes 1..{n} once, visits {stops}")
        for k, route in enumerate(routes):
            out[i, k, : len(route)] = route
    return out
