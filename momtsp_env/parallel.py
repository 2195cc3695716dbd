"""MOMTSP as a PettingZoo ``ParallelEnv``: every unfinished agent moves in every step.

| | |
|---|---|
| Agents | ``agent_0 .. agent_{A-1}`` |
| Action space | ``Discrete(n+1)``: 0 = return to the depot and finish, ``i`` = go to node ``i`` |
| Observation space | as the AEC env: ``Dict(observation=Box(float32), action_mask=Box(int8, (n+1,)))`` |
| Reward space | ``Box(-inf, 0, (2,), float32)``: ``-(delta total length, delta makespan)`` |
| State space | as the AEC env: ``state()``, the observation without the ``self`` one-hot (centralised critics) |
| Import | ``momtsp_env.parallel_env(n_nodes=20, n_agents=2)`` |

Same instance, feasibility rules, vector team reward and observation layout as the AEC env
(:mod:`momtsp_env.aec`); the differences are the moves:

- In a step every unfinished agent gives an action: an unvisited node, or 0 to return and finish.
  An agent may stay idle at the depot by finishing there at once (PARCO's HCVRP env instead sends
  every agent out at t = 0). An agent that has returned is finished: it stays in ``agents`` until
  the episode ends (so that it keeps receiving the team reward), its only legal action is 0, a no-op
  (SMAC's convention: every agent in ``agents`` has a legal action, so masked samplers such as
  TorchRL's ``MaskedCategorical`` never see an all-zero mask), and its actions are ignored. A client
  tells a finished agent by ``infos[agent]["finished"]`` or the observation's ``finished`` flags, and
  should leave its ignored actions out of a loss (TorchRL's per-agent "done" reads False for it until
  the episode ends).
- ``reset(options={"situation": Situation})`` starts from a plan part-way, as the AEC env does: failed
  robots are finished from the first step (their only legal action is the no-op 0), and the rewards
  sum to minus the remaining part of (f1, f2).
- Infos have the same keys from reset on: ``objectives``, ``finished``, ``moved``, ``illegal_action``,
  ``completion_bound`` (and the mask under ``mask_location="info"``).
- Conflicts (``conflict_rule``, :data:`momtsp_env.game.CONFLICT_RULES`): when several agents choose
  the same node, one gets it and the others stay where they are for this step, as in PARCO.
  ``"nearest"`` (default): the agent with the shortest way there; ``"lowest_index"``;
  ``"priority"``: the largest priority given by :meth:`parallel_raw_env.set_priorities` before the
  step (a policy's own, such as the probability of its choice). Ties go to the lowest index.
- If every unfinished agent chooses to finish while nodes remain after the step, the one of lowest
  index stays (the play stays feasible); once every node is visited, the unfinished agents return.
- ``mask_location``, ``observation_key``, ``mask_key``, ``bounded``: as the AEC env
  (:mod:`momtsp_env.spaces`).
- ``illegal_action="raise"`` (default): an illegal action raises ``ValueError`` naming the agent, the
  action and the rule; ``"stay"``: the agent stays where it is, ``infos[agent]["illegal_action"]``
  says so (for harnesses that sample without masks, such as PettingZoo's parallel seed test), and the
  step's team reward is charged ``(D, D)`` per illegal action, ``D`` the longest distance an agent can
  move (:meth:`momtsp_env.game.MomtspGame.fine`): at least what any legal move costs, charged when it
  is made, so that doing nothing loses to legal play under any discount.
- ``max_steps``: the episode is truncated (PettingZoo ``truncations``) after this many steps; by
  default ``4 (n + A)`` under ``"stay"``, none under ``"raise"`` (:func:`momtsp_env.reset.step_limit`).
  The truncating step charges the unfinished plan up to an upper bound of every completion (as the AEC
  env: ``infos[agent]["completion_bound"]``, :meth:`parallel_raw_env.charged_objectives`), so no
  truncated play scores better than a legal play that finishes from the same state.

Rewards: after every step each agent receives ``-(F_t - F_{t-1})`` with ``F_t`` the (total, longest)
distance travelled so far, so each agent's episode sum is ``-(f1, f2)`` and ``replay`` of the final
routes gives the objectives the env reports. ``infos[agent]["objectives"]`` is ``(total, longest)``
so far (float32), the final ``(f1, f2)`` at termination.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium.utils import EzPickle, seeding
from pettingzoo import ParallelEnv

from .game import CONFLICT_RULES, MomtspGame
from .rendering import RenderMixin
from .spaces import ObservationFormat, observation_layout
from .instance import Instance, check_count
from .reset import ILLEGAL_ACTIONS, completion_info, start_episode, step_limit

__all__ = ["parallel_raw_env", "parallel_env", "ILLEGAL_ACTIONS"]


class parallel_raw_env(RenderMixin, ParallelEnv, EzPickle):
    """The simultaneous-move MOMTSP env (see module doc)."""

    metadata = {
        "render_modes": ["human", "rgb_array"],
        "name": "momtsp_v0",
        "is_parallelizable": True,
        "render_fps": 4,
        "has_manual_policy": False,
        "reward": "vector (2,): -(delta total length, delta makespan)",
    }

    def __init__(
        self,
        n_nodes: int = 20,
        n_agents: int = 2,
        conflict_rule: str = "nearest",
        illegal_action: str = "raise",
        render_mode: str | None = None,
        mask_location: str = "obs",
        observation_key: str = "observation",
        mask_key: str = "action_mask",
        bounded: bool = False,
        max_steps: int | None = None,
    ) -> None:
        EzPickle.__init__(
            self,
            n_nodes,
            n_agents,
            conflict_rule,
            illegal_action,
            render_mode,
            mask_location,
            observation_key,
            mask_key,
            bounded,
            max_steps,
        )
        self.n_nodes = check_count(n_nodes, "n_nodes", 1)
        self.n_agents = check_count(n_agents, "n_agents", 1)
        if conflict_rule not in CONFLICT_RULES:
            raise ValueError(f"conflict_rule must be one of {CONFLICT_RULES}, got {conflict_rule!r}")
        self.max_steps = step_limit(illegal_action, max_steps, self.n_nodes, self.n_agents)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.conflict_rule, self.illegal_action, self.render_mode = conflict_rule, illegal_action, render_mode
        self.possible_agents = [f"agent_{i}" for i in range(self.n_agents)]
        self.agents: list[str] = []
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self._format = ObservationFormat(self.n_nodes, self.n_agents, mask_location, observation_key, mask_key, bounded)
        self._layout = observation_layout(self.n_nodes, self.n_agents)
        self._obs_space = self._format.space()
        self._act_space: gymnasium.spaces.Discrete = gymnasium.spaces.Discrete(self.n_nodes + 1)
        self._rew_space = gymnasium.spaces.Box(-np.inf, 0.0, (2,), np.float32)
        self.observation_spaces = {a: self._obs_space for a in self.possible_agents}
        self.action_spaces = {a: self._act_space for a in self.possible_agents}
        self.reward_spaces = {a: self._rew_space for a in self.possible_agents}  # MOMAland's MOParallelEnv
        self.state_space = self._format.state_space()
        self.np_random, _ = seeding.np_random(None)
        self.instance: Instance | None = None
        self.preference: np.ndarray | None = None
        self._priority: np.ndarray | None = None
        self._figure = None

    def observation_space(self, agent: str) -> gymnasium.spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> gymnasium.spaces.Space:
        return self.action_spaces[agent]

    def state(self) -> np.ndarray:
        """The global state (:attr:`state_space`): the observation without any agent's ``self`` one-hot."""
        self.game_or_raise("state()")
        return self._format.state(self._vector())

    def reward_space(self, agent: str) -> gymnasium.spaces.Space:
        """``Box((2,), float32)``: negated increments of (total length, makespan)."""
        return self.reward_spaces[agent]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        instance, self.preference, situation = start_episode(self, seed, options)
        self.instance = instance
        self._game = MomtspGame(instance, situation=situation)
        self.agents = self.possible_agents[:]
        self._objectives = self.game.objectives()
        self._priority = None
        self._steps = 0
        return self._observations(), self._infos()

    def set_priorities(self, priorities: dict[str, float]) -> None:
        """Priorities of this step's conflicts (``conflict_rule="priority"``): larger wins."""
        self.game_or_raise("set_priorities")
        unknown = sorted(set(priorities) - set(self._index))
        if unknown:
            raise ValueError(f"unknown agents {unknown}; agents are {self.possible_agents}")
        self._priority = np.array([float(priorities.get(a, -np.inf)) for a in self.possible_agents])

    def step(self, actions: dict[str, int]):
        if self._game is None or not self.agents:
            raise ValueError("step() after the episode ended or before reset(); call reset()")
        game = self.game
        unknown = sorted(set(actions) - set(self._index))
        if unknown:
            raise ValueError(f"actions for unknown agents {unknown}; agents are {self.possible_agents}")
        chosen, illegal = {}, set()
        for name in self.agents:
            index = self._index[name]
            if game.finished[index]:
                continue  # a finished agent's action is ignored
            if name not in actions:
                raise ValueError(f"{name}: no action given; every unfinished agent acts in every step")
            try:
                chosen[index] = game.check_action(index, actions[name])
            except ValueError:
                if self.illegal_action == "raise":
                    raise
                illegal.add(name)
        moves = game.resolve(chosen, self.conflict_rule, self._priority)
        self._priority = None
        game.apply_joint(moves)
        previous, self._objectives = self._objectives, game.objectives()
        reward = (previous - self._objectives).astype(np.float32)
        if illegal:  # each illegal action is charged when it is made (a discounted return sees it)
            reward = reward - game.fine(len(illegal)).astype(np.float32)
        done = game.done
        self._steps += 1
        cut = not done and self.max_steps is not None and self._steps >= self.max_steps
        if cut:  # the rest of the plan is charged at its bound: stopping early never beats finishing
            reward = reward - game.truncate().astype(np.float32)
        rewards = {name: reward.copy() for name in self.agents}
        terminations = {name: done for name in self.agents}
        truncations = {name: cut for name in self.agents}
        observations = self._observations()
        infos = self._infos(moves, illegal)
        if done or cut:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def _vector(self) -> np.ndarray:
        """The observation vector every agent shares (its ``self`` block zero)."""
        lay, game = self._layout, self.game
        obs = np.zeros(lay["preference"].stop, dtype=np.float32)
        obs[lay["coords"]] = self.instance.coords.ravel()  # type: ignore[union-attr]  # set at reset, with the game
        obs[lay["visited"]] = game.visited
        obs[lay["position"]] = game.coords[game.position].ravel()
        obs[lay["length"]] = game.lengths
        obs[lay["finished"]] = game.finished
        obs[lay["preference"]] = self.preference
        return obs

    def _observations(self) -> dict[str, dict[str, np.ndarray]]:
        lay, obs = self._layout, self._vector()
        out, masks = {}, self._masks()
        for name in self.agents:
            index = self._index[name]
            own = obs.copy()
            own[lay["self"].start + index] = 1.0
            out[name] = self._format.observation(own, masks[index])
        return out

    def _masks(self) -> np.ndarray:
        """``(A, n+1)`` int8 legal actions: the game's, and for a finished agent action 0 only (a no-op the
        env ignores), so that every agent in ``agents`` has a legal action (SMAC's convention)."""
        masks = self.game.masks()
        masks[self.game.finished, 0] = 1
        return masks

    def _infos(self, moved=(), illegal=()) -> dict[str, dict]:
        """Every agent's info, with the same keys from reset on: ``objectives``, ``finished`` (the agent has
        returned: its actions are ignored), ``moved`` (it moved in the last step; a conflict can keep it
        where it was), ``illegal_action`` (its action was illegal and ignored, under ``"stay"``),
        ``completion_bound`` (:func:`momtsp_env.reset.completion_info`), and the mask under
        ``mask_location="info"``."""
        objectives = self._objectives.astype(np.float32)
        bound = completion_info(self.game)
        masks = self._masks()
        out = {}
        for name in self.agents:
            index = self._index[name]
            out[name] = {
                "objectives": objectives.copy(),
                "finished": bool(self.game.finished[index]),
                "moved": index in moved,
                "illegal_action": name in illegal,
                "completion_bound": bound.copy(),
                **self._format.info(masks[index]),
            }
        return out

    def current_objectives(self) -> np.ndarray:
        """(total, longest) distance travelled so far, ``(2,)`` float64; ``(f1, f2)`` at the end."""
        return self._objectives.copy()

    def charged_objectives(self) -> np.ndarray:
        """``(2,)`` float64, minus what the rewards sum to so far (:meth:`momtsp_env.game.MomtspGame.charged`):
        :meth:`current_objectives` plus the fines of illegal actions, or after a truncation what it charged
        in all."""
        return self.game.charged()


def parallel_env(**kwargs: Any) -> parallel_raw_env:
    """The simultaneous-move MOMTSP env (:class:`parallel_raw_env`)."""
    return parallel_raw_env(**kwargs)
