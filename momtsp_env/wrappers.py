"""Scalarisation wrappers: turn the env's vector reward into a scalar for single-objective MARL code.

With a scalarisation ``g`` (to be minimised) and ``F_t`` the (total, longest) distance travelled
after step ``t``, each step's reward is ``g(F_{t-1}) - g(F_t)``, the same for every agent. The
episode sum is ``g(0) - g(f1, f2)``: ``-g`` of the final solution when ``g(0) = 0`` (weighted sum,
or Tchebycheff with the ideal point at the origin, the default). ``F_t`` is what the env has charged
(its ``charged_objectives()``): under ``illegal_action="stay"`` an illegal action adds ``(D, D)`` to it
when it is made (the longest distance of the instance), and a truncated episode's last step raises it to
``max(B, F_t)``, ``B`` the env's completion bound, so such an episode sums to ``-g(max(B, F_t))``, below
that of any finished play from the same state (``g`` is monotone).

``weights=None`` uses each episode's preference (``env.unwrapped.preference``, part of the
observation), for preference-conditioned training. Given weights are also passed to ``reset`` as
the episode preference unless the caller names one.

``split=True`` gives every agent ``1 / n_agents`` of the team reward, so that a client that sums the
agents' returns (RLlib's episode return) sees the team's ``-g(f1, f2)`` instead of ``n_agents`` times it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper, BaseWrapper

from .scalarization import normalize_preference, tchebycheff, weighted_sum

__all__ = [
    "ScalarRewardWrapper",
    "TchebycheffReward",
    "WeightedSumReward",
    "ParallelScalarRewardWrapper",
    "ParallelTchebycheffReward",
    "ParallelWeightedSumReward",
]


class _Scalarized:
    """What both kinds of wrapper share: the weights and ``g`` of the current objectives."""

    weights: np.ndarray | None
    env: Any

    def _init_weights(self, weights: object | None, split: bool = False) -> None:
        self.weights = None if weights is None else normalize_preference(weights)
        self.split = bool(split)

    def _share(self, reward: float) -> float:
        return reward / self.env.unwrapped.n_agents if self.split else reward

    def scalarize(self, objectives: np.ndarray, preference: np.ndarray) -> float:
        """``g(F)`` for ``objectives: (2,)`` under ``preference: (2,)``; lower is better."""
        raise NotImplementedError

    def _g(self) -> float:
        base = self.env.unwrapped
        preference = base.preference if self.weights is None else self.weights
        return float(self.scalarize(base.charged_objectives(), preference))

    def _reset_options(self, options: dict[str, Any] | None) -> dict[str, Any]:
        options = dict(options or {})
        if self.weights is not None:
            options.setdefault("preference", self.weights)
        return options


class _Tchebycheff(_Scalarized):
    """``g(F) = max_j lam_j |F_j - z_j|`` (paper eq. 1), ideal point ``z`` (default 0)."""

    def _init_ideal(self, ideal: object) -> None:
        z = np.asarray(ideal, dtype=np.float64)
        if z.shape != (2,) or not np.isfinite(z).all():
            raise ValueError(f"ideal must be two finite numbers, got {ideal!r}")
        self.ideal = z

    def scalarize(self, objectives: np.ndarray, preference: np.ndarray) -> float:
        return float(tchebycheff(objectives, preference, self.ideal))


class _WeightedSum(_Scalarized):
    """``g(F) = lam_1 F_1 + lam_2 F_2``."""

    def scalarize(self, objectives: np.ndarray, preference: np.ndarray) -> float:
        return float(weighted_sum(objectives, preference))


class ScalarRewardWrapper(_Scalarized, BaseWrapper):
    """AEC base class: scalar team reward ``g(F_{t-1}) - g(F_t)``; subclasses define :meth:`scalarize`."""

    def __init__(self, env: AECEnv, weights: object | None = None, split: bool = False) -> None:
        BaseWrapper.__init__(self, env)
        self._init_weights(weights, split)

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        self.env.reset(seed=seed, options=self._reset_options(options))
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
        reward = self._share(before - self._g())
        self._cumulative_rewards[agent] = 0.0
        self.rewards = {a: reward for a in live}
        for a in live:
            self._cumulative_rewards[a] += reward


class TchebycheffReward(_Tchebycheff, ScalarRewardWrapper):
    """AEC reward from ``g(F) = max_j lam_j |F_j - z_j|`` (paper eq. 1), ideal point ``z`` (default 0)."""

    def __init__(
        self, env: AECEnv, weights: object | None = None, ideal: object = (0.0, 0.0), split: bool = False
    ) -> None:
        ScalarRewardWrapper.__init__(self, env, weights, split)
        self._init_ideal(ideal)


class WeightedSumReward(_WeightedSum, ScalarRewardWrapper):
    """AEC reward from ``g(F) = lam_1 F_1 + lam_2 F_2``."""


class ParallelScalarRewardWrapper(_Scalarized, BaseParallelWrapper):
    """Parallel base class: every agent gets ``g(F_{t-1}) - g(F_t)`` after each joint step."""

    def __init__(self, env: ParallelEnv, weights: object | None = None, split: bool = False) -> None:
        BaseParallelWrapper.__init__(self, env)
        self._init_weights(weights, split)

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        return self.env.reset(seed=seed, options=self._reset_options(options))

    def step(self, actions: dict):
        before = self._g()
        obs, _, terminations, truncations, infos = self.env.step(actions)
        reward = self._share(before - self._g())
        return obs, {a: reward for a in terminations}, terminations, truncations, infos


class ParallelTchebycheffReward(_Tchebycheff, ParallelScalarRewardWrapper):
    """Parallel reward from ``g(F) = max_j lam_j |F_j - z_j|``, ideal point ``z`` (default 0)."""

    def __init__(
        self, env: ParallelEnv, weights: object | None = None, ideal: object = (0.0, 0.0), split: bool = False
    ) -> None:
        ParallelScalarRewardWrapper.__init__(self, env, weights, split)
        self._init_ideal(ideal)


class ParallelWeightedSumReward(_WeightedSum, ParallelScalarRewardWrapper):
    """Parallel reward from ``g(F) = lam_1 F_1 + lam_2 F_2``."""
