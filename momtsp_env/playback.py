"""Score a solution by playing it through the AEC environment.

Every solver's reported objectives come from :func:`replay`, so all methods are measured by the
same rules (feasibility, distances, summation order).
"""

from __future__ import annotations

import numpy as np

from .aec import raw_env
from .instance import Instance
from .routes import Routes, check_routes

__all__ = ["replay", "replay_many"]


def _play(game_env: raw_env, instance: Instance, routes: list[np.ndarray]) -> np.ndarray:
    game_env.reset(options={"instance": instance, "preference": (0.5, 0.5)})
    # idle agents finish first, while others are still active; then each agent plays its route
    order = [a for a, r in enumerate(routes) if len(r) == 0] + [a for a, r in enumerate(routes) if len(r)]
    names = game_env.possible_agents
    for a in order:
        for node in routes[a].tolist():
            game_env.select_agent(names[a])
            game_env.step(node)
        if not game_env.game.done:
            game_env.select_agent(names[a])
            game_env.step(0)
    if not game_env.game.done:
        raise RuntimeError("replay ended before the episode terminated; routes were checked, this is a bug")
    return game_env.current_objectives()


def replay(instance: Instance, routes: Routes) -> np.ndarray:
    """Objective vector ``(f1, f2)`` (``(2,)`` float64) of ``routes`` played through the env.

    Raises:
        ValueError: if ``routes`` is not a feasible solution of ``instance``.
    """
    checked = check_routes(routes, instance.n, instance.n_agents)
    return _play(raw_env(n_nodes=instance.n, n_agents=instance.n_agents), instance, checked)


def replay_many(instance: Instance, solutions: list[Routes]) -> np.ndarray:
    """Objective vectors ``(k, 2)`` of ``k`` solutions of one instance (one env, reused)."""
    game_env = raw_env(n_nodes=instance.n, n_agents=instance.n_agents)
    points = np.zeros((len(solutions), 2))
    for i, routes in enumerate(solutions):
        points[i] = _play(game_env, instance, check_routes(routes, instance.n, instance.n_agents))
    return points
