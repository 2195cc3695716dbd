"""What both envs do at ``reset``: seeding, the options, the episode's instance and preference, and
the episode rules they share (what an illegal action does, the step limit)."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from .game import MomtspGame
from .instance import Instance
from .scalarization import normalize_preference
from .situation import Situation

__all__ = ["RESET_OPTIONS", "ILLEGAL_ACTIONS", "GameHolder", "start_episode", "step_limit"]


class GameHolder:
    """The episode's rules state, which both envs make at ``reset()`` (``_game``, None before)."""

    _game: MomtspGame | None = None

    @property
    def game(self) -> MomtspGame:
        """The episode's :class:`~momtsp_env.game.MomtspGame` (routes, positions, lengths, masks); a
        ``ValueError`` before ``reset()``."""
        return self.game_or_raise("the env's game")

    def game_or_raise(self, what: str) -> MomtspGame:
        """The game, or a ``ValueError`` saying that ``what`` came before ``reset()``."""
        if self._game is None:
            raise ValueError(f"{what} before reset(): call reset() first")
        return self._game


RESET_OPTIONS = ("instance", "preference", "situation")
#: what an illegal action does: ``"raise"`` a ValueError naming the agent, the action and the rule, or
#: ``"stay"``: the agent stays where it is and its info's ``illegal_action`` says so
ILLEGAL_ACTIONS = ("raise", "stay")


def step_limit(illegal_action: str, max_steps: int | None, n_nodes: int, n_agents: int) -> int | None:
    """The episode's step limit (truncation after it): ``max_steps`` if given, else under ``"stay"``
    ``4 (n + A)`` (a policy that keeps choosing visited nodes would otherwise play for ever), else none
    (under ``"raise"`` every step moves the play on: it ends within ``n + A`` steps)."""
    if illegal_action not in ILLEGAL_ACTIONS:
        raise ValueError(f"illegal_action must be one of {ILLEGAL_ACTIONS}, got {illegal_action!r}")
    if max_steps is not None:
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer or None, got {max_steps!r}")
        return int(max_steps)
    return 4 * (n_nodes + n_agents) if illegal_action == "stay" else None


def completion_info(game) -> np.ndarray:
    """``infos[agent]["completion_bound"]`` of both envs, ``(2,)`` float32, from reset on: the bound on the
    ``(f1, f2)`` of every plan that completes the play from this state
    (:meth:`momtsp_env.game.MomtspGame.completion_bound`); on a truncating step, what the episode was
    charged in all (:attr:`~momtsp_env.game.MomtspGame.bound`: that bound, or the travelled lengths plus the
    illegal actions' fines where those are more)."""
    return (game.completion_bound() if game.bound is None else game.bound).astype(np.float32)


def start_episode(
    env, seed: int | None, options: dict[str, Any] | None
) -> tuple[Instance, np.ndarray, Situation | None]:
    """``(instance, preference, situation)`` of a new episode of ``env`` (``n_nodes``, ``n_agents``,
    ``np_random``, ``_format``); reseeds ``env.np_random`` when ``seed`` is given. Without an instance a
    uniform one is drawn from the env's generator (a situation brings its own); without a preference
    one is drawn uniformly from [0, 1]^2. ``situation`` (a :class:`Situation`, a plan part-way) is None
    for a fresh start."""
    if seed is not None:
        env.np_random, _ = seeding.np_random(seed)
    options = dict(options or {})
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        warnings.warn(f"reset ignores unknown options {unknown}; known: {list(RESET_OPTIONS)}", stacklevel=3)
    instance, situation = options.get("instance"), options.get("situation")
    if situation is not None:
        if not isinstance(situation, Situation):
            raise ValueError(f"options['situation'] must be a momtsp_env.Situation, got {type(situation).__name__}")
        if instance is not None and instance is not situation.instance:
            raise ValueError(
                "options['instance'] and options['situation'] disagree: give the situation alone "
                "(it carries its instance)"
            )
        if situation.active.size == 0:
            raise ValueError("options['situation'] has every robot failed: there is nothing left to play")
        instance = situation.instance
    if instance is None:
        instance = Instance(env.np_random.random((env.n_nodes + 1, 2)), env.n_agents)
    elif not isinstance(instance, Instance):
        raise ValueError(f"options['instance'] must be a momtsp_env.Instance, got {type(instance).__name__}")
    elif (instance.n, instance.n_agents) != (env.n_nodes, env.n_agents):
        what = "situation" if situation is not None else "instance"
        raise ValueError(
            f"options['{what}'] has n={instance.n}, n_agents={instance.n_agents} but this env was "
            f"built for n_nodes={env.n_nodes}, n_agents={env.n_agents}"
        )
    env._format.check_instance(instance.coords)
    if situation is not None:
        env._format.check_situation(situation)
    preference = options.get("preference")
    return (
        instance,
        normalize_preference(env.np_random.random(2) + 1e-12 if preference is None else preference),
        situation,
    )
