"""A preference-weighted greedy construction, played step by step through the AEC env.

At every step it picks, over all unfinished agents and unvisited nodes, the pair that minimises
``lam_1 * delta_f1 + lam_2 * delta_f2`` of the closed tours (each agent's tour counted with its way
back to the depot), appends the node to that agent's tour (agent chosen with
``raw_env.select_agent``), and lets the env send everyone home after the last node. Ties go to the
lowest agent, then the lowest node. Deterministic; a baseline, not a strong solver. From a situation, robots start where they are with
their travelled lengths, and failed robots (finished, not at the depot) count as they stand.
"""

from __future__ import annotations

import numpy as np

from momtsp_env import Instance, Situation, raw_env
from momtsp_env.scalarization import normalize_preference

__all__ = ["greedy_routes"]


def greedy_routes(instance: Instance, preference: object, situation: Situation | None = None) -> list[list[int]]:
    """Routes built greedily for ``preference`` (two non-negative weights, not both zero); from a
    ``situation`` (a plan part-way, whose instance is ``instance``), every robot's whole route."""
    lam = normalize_preference(preference)
    env = raw_env(n_nodes=instance.n, n_agents=instance.n_agents)
    if situation is not None:
        situation.check_instance(instance)
    env.reset(options={"situation": situation} if situation is not None else {"instance": instance, "preference": lam})
    game, dist = env.game, env.game.dist  # dist: (n+1+P, n+1), rows of robots between stops
    while not game.done:
        pos = game.position  # (A,)
        closed = game.lengths + np.where(game.finished, 0.0, dist[pos, 0])  # (A,) closed-tour lengths now
        grown = game.lengths[:, None] + dist[pos] + dist[0][None, :]  # (A, n+1) after appending j
        makespan = closed.max()
        if len(closed) > 1:
            others = np.array([np.delete(closed, a).max() for a in range(len(closed))])
        else:
            others = np.zeros(1)
        d_f1 = grown - closed[:, None]
        d_f2 = np.maximum(grown, others[:, None]) - makespan
        score = lam[0] * d_f1 + lam[1] * d_f2
        legal = game.masks().astype(bool)
        legal[:, 0] &= (
            game.remaining == 0
        )  # the greedy never sends an agent home early (a situation may have none left)
        score[~legal] = np.inf
        agent, node = np.unravel_index(np.argmin(score), score.shape)
        env.select_agent(env.possible_agents[int(agent)])
        env.step(int(node))
    return [list(r) for r in game.routes]
