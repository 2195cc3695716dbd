"""What both envs do at ``reset``: seeding, the options, the episode's instance and preference."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from .instance import Instance
from .scalarization import normalize_preference

__all__ = ["RESET_OPTIONS", "start_episode"]

RESET_OPTIONS = ("instance", "preference")


def start_episode(env, seed: int | None, options: dict[str, Any] | None) -> tuple[Instance, np.ndarray]:
    """``(instance, preference)`` of a new episode of ``env`` (``n_nodes``, ``n_agents``, ``np_random``,
    ``_format``); reseeds ``env.np_random`` when ``seed`` is given. Without an instance a uniform one
    is drawn from the env's generator; without a preference one is drawn uniformly from [0, 1]^2."""
    if seed is not None:
        env.np_random, _ = seeding.np_random(seed)
    options = dict(options or {})
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        warnings.warn(f"reset ignores unknown options {unknown}; known: {list(RESET_OPTIONS)}", stacklevel=3)
    instance = options.get("instance")
    if instance is None:
        instance = Instance(env.np_random.random((env.n_nodes + 1, 2)), env.n_agents)
    elif not isinstance(instance, Instance):
        raise ValueError(f"options['instance'] must be a momtsp_env.Instance, got {type(instance).__name__}")
    elif (instance.n, instance.n_agents) != (env.n_nodes, env.n_agents):
        raise ValueError(f"options['instance'] has n={instance.n}, n_agents={instance.n_agents} but this env was "
                         f"built for n_nodes={env.n_nodes}, n_agents={env.n_agents}")
    env._format.check_instance(instance.coords)
    preference = options.get("preference")
    return instance, normalize_preference(env.np_random.random(2) + 1e-12 if preference is None else preference)
