"""Score a solution by playing it through the envs' game.

Every solver's reported objectives come from :func:`replay`, so all methods are measured by the
same rules (feasibility, distances, summation order). It plays :class:`momtsp_env.game.MomtspGame`, the
rules both envs step (:meth:`~momtsp_env.game.MomtspGame.check_action`, then
:meth:`~momtsp_env.game.MomtspGame.apply`), without the AEC env's rewards, observations and infos, which a replay
does not read (24 plans of 1,000 targets and 20 robots: 0.96 s through the AEC env, 0.06 s here, the same
objectives bit for bit).
"""

from __future__ import annotations

import numpy as np

from .game import MomtspGame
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
    if situation.active.size == 0:
        raise ValueError("the situation has every robot failed: there is nothing left to play")
    return [np.asarray(stops, dtype=np.int64) for stops in situation.suffixes(checked)]


def _play(instance: Instance, routes: list[np.ndarray], situation: Situation | None) -> np.ndarray:
    game = MomtspGame(instance, situation=situation)
    # idle agents finish first, while others are still active; then each agent plays its route
    order = [a for a, r in enumerate(routes) if len(r) == 0] + [a for a, r in enumerate(routes) if len(r)]
    for a in [a for a in order if not game.finished[a]]:  # failed robots do not move
        for node in routes[a].tolist():
            game.apply(a, game.check_action(a, node))
        if not game.done:
            game.apply(a, game.check_action(a, 0))
    if not game.done:
        raise RuntimeError("replay ended before the episode terminated; routes were checked, this is a bug")
    return game.objectives()


def replay(instance: Instance, routes: Routes, situation: Situation | None = None) -> np.ndarray:
    """Objective vector ``(f1, f2)`` (``(2,)`` float64) of ``routes`` played through the envs' game.

    With a ``situation`` (a plan part-way, :mod:`momtsp_env.situation`; its instance is ``instance``),
    ``routes`` are every robot's whole route: its executed stops, unchanged, then the new ones; the game
    starts from the situation and plays the new stops, and (f1, f2) counts what was already travelled.

    Raises:
        ValueError: if ``routes`` is not a feasible solution of ``instance`` (every target exactly once),
            or, from a situation, a robot's route does not start with its executed stops or a failed
            robot moves again.
    """
    return _play(instance, _checked(instance, routes, situation), situation)


def replay_many(instance: Instance, solutions: list[Routes], situation: Situation | None = None) -> np.ndarray:
    """Objective vectors ``(k, 2)`` of ``k`` solutions of one instance."""
    points = np.zeros((len(solutions), 2))
    for i, routes in enumerate(solutions):
        points[i] = _play(instance, _checked(instance, routes, situation), situation)
    return points
