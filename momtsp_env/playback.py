"""Score a solution by playing it through the AEC environment.

Every solver's reported objectives come from :func:`replay`, so all methods are measured by the
same rules (feasibility, distances, summation order).
"""

from __future__ import annotations

import numpy as np

from .aec import raw_env
from .instance import Instance
from .routes import Routes, check_routes
from .situation import Situation

__all__ = ["replay", "replay_many"]


def _checked(instance: Instance, routes: Routes, situation: Situation | None) -> list[np.ndarray]:
    """The routes to play: whole routes checked, then (from a situation) each robot's new stops."""
    checked = check_routes(routes, instance.n, instance.n_agents)
    if situation is None:
        return checked
    situation.check_instance(instance)
    return [np.asarray(stops, dtype=np.int64) for stops in situation.suffixes(checked)]


def _play(game_env: raw_env, instance: Instance, routes: list[np.ndarray], situation: Situation | None) -> np.ndarray:
    options = {"situation": situation} if situation is not None else {"instance": instance}
    game_env.reset(options={**options, "preference": (0.5, 0.5)})
    # idle agents finish first, while others are still active; then each agent plays its route
    game = game_env.game
    order = [a for a, r in enumerate(routes) if len(r) == 0] + [a for a, r in enumerate(routes) if len(r)]
    order = [a for a in order if not game.finished[a]]  # failed robots do not move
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


def replay(instance: Instance, routes: Routes, situation: Situation | None = None) -> np.ndarray:
    """Objective vector ``(f1, f2)`` (``(2,)`` float64) of ``routes`` played through the env.

    With a ``situation`` (a plan part-way, :mod:`momtsp_env.situation`; its instance is ``instance``),
    ``routes`` are every robot's whole route: its executed stops, unchanged, then the new ones; the env
    starts from the situation and plays the new stops, and (f1, f2) counts what was already travelled.

    Raises:
        ValueError: if ``routes`` is not a feasible solution of ``instance`` (every target exactly once),
            or, from a situation, a robot's route does not start with its executed stops or a failed
            robot moves again.
    """
    checked = _checked(instance, routes, situation)
    return _play(raw_env(n_nodes=instance.n, n_agents=instance.n_agents), instance, checked, situation)


def replay_many(instance: Instance, solutions: list[Routes], situation: Situation | None = None) -> np.ndarray:
    """Objective vectors ``(k, 2)`` of ``k`` solutions of one instance (one env, reused)."""
    game_env = raw_env(n_nodes=instance.n, n_agents=instance.n_agents)
    points = np.zeros((len(solutions), 2))
    for i, routes in enumerate(solutions):
        points[i] = _play(game_env, instance, _checked(instance, routes, situation), situation)
    return points
