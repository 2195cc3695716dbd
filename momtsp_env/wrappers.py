"""Scalarisation wrappers: turn the env's vector reward into a scalar for single-objective MARL code.

With a scalarisation ``g`` (to be minimised) and ``F_t`` the (total, longest) distance travelled
after step ``t``, each step's reward is ``g(F_{t-1}) - g(F_t)``, the same for every agent. The
episode sum is ``g(0) - g(f1, f2)``: ``-g`` of the final solution when ``g(0) = 0`` (weighted sum,
or Tchebycheff with the ideal point at the origin, the default).

``weights=None`` uses each episode's preference (``env.unwrapped.preference``, part of the
observation), for preference-conditioned training. Given weights are also passed to ``reset`` as
the episode preference unless the caller names one.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo import AECEnv
from pettingzoo.utils.wrappers import BaseWrapper

from .scalarization import normalize_preference, tchebycheff, weighted_sum

__all__ = ["ScalarRewardWrapper", "TchebycheffReward", "WeightedSumReward"]


class ScalarRewardWrapper(BaseWrapper):
    """Base class: scalar team reward ``g(F_{t-1}) - g(F_t)``; subclasses define :meth:`scalarize`."""

    def __init__(self, env: AECEnv, weights: object | None = None) -> None:
        super().__init__(env)
        self.weights = None if weights is None else normalize_preference(weights)

    def scalarize(self, objectives: np.ndarray, preference: np.ndarray) -> float:
        """``g(F)`` for ``objectives: (2,)`` under ``preference: (2,)``; lower is better."""
        raise NotImplementedError

    def _g(self) -> float:
        base = self.env.unwrapped
        preference = base.preference if self.weights is None else self.weights
        return float(self.scalarize(base.current_objectives(), preference))

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        options = dict(options or {})
        if self.weights is not None:
            options.setdefault("preference", self.weights)
        self.env.reset(seed=seed, options=options)
        self.rewards = {a: 0.0 for a in self.env.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.env.agents}

    def step(self, action: int | None) -> None:
        agent = self.env.agent_selection
        dead = self.env.terminations[agent] or self.env.truncations[agent]
        before = self._g()
        self.env.step(action)
        live = self.env.agents
        if dead:
            self.rewards = {a: 0.0 for a in live}
            self._cumulative_rewards = {a: self._cumulative_rewards[a] for a in live}
            return
        reward = before - self._g()
        self._cumulative_rewards[agent] = 0.0
        self.rewards = {a: reward for a in live}
        for a in live:
            self._cumulative_rewards[a] += reward


class TchebycheffReward(ScalarRewardWrapper):
    """Reward from ``g(F) = max_j lam_j |F_j - z_j|`` (paper eq. 1), ideal point ``z`` (default 0)."""

    def __init__(self, env: AECEnv, weights: object | None = None, ideal: object = (0.0, 0.0)) -> None:
        super().__init__(env, weights)
        z = np.asarray(ideal, dtype=np.float64)
        if z.shape != (2,) or not np.isfinite(z).all():
            raise ValueError(f"ideal must be two finite numbers, got {ideal!r}")
        self.ideal = z

    def scalarize(self, objectives: np.ndarray, preference: np.ndarray) -> float:
        return tchebycheff(objectives, preference, self.ideal)


class WeightedSumReward(ScalarRewardWrapper):
    """Reward from ``g(F) = lam_1 F_1 + lam_2 F_2``."""

    def scalarize(self, objectives: np.ndarray, preference: np.ndarray) -> float:
        return weighted_sum(objectives, preference)
