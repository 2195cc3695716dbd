"""MOMTSP as a PettingZoo AEC environment with vector rewards (MOMAland style).

| | |
|---|---|
| Agents | ``agent_0 .. agent_{A-1}`` (``A = n_agents``) |
| Action space | ``Discrete(n+1)``: 0 = return to the depot and finish, ``i`` = go to node ``i`` |
| Observation space | ``Dict(observation=Box(float32, (3(n+1) + 5A + 2,)), action_mask=Box(int8, (n+1,)))`` |
| Reward space | ``Box(-inf, 0, (2,), float32)``: ``-(delta total length, delta makespan)`` |
| State space | ``Box(float32, (3(n+1) + 4A + 2,))``: ``state()``, the observation without the ``self`` one-hot |
| Import | ``momtsp_env.env(n_nodes=20, n_agents=2)`` |

## Observation
``observation`` is float32, laid out as :func:`observation_layout` gives (same for every agent
except the ``self`` one-hot): ``coords`` (depot then nodes, x/y interleaved), ``visited`` flags
(entry 0, the depot, always 0), each agent's ``position`` (x, y), ``length`` travelled so far,
``finished`` flag, the ``self`` one-hot of the observing agent, and the episode ``preference``.
``action_mask`` is int8 ``(n+1,)``: the acting agent's legal actions (zeros once it has finished).
Masks never allow an infeasible state: visited nodes are closed and the last active agent can not
finish while nodes remain.

``mask_location="info"`` moves the mask into ``infos[agent]`` and makes the observation the flat
Box; ``observation_key`` / ``mask_key`` rename the Dict's entries; ``bounded=True`` gives finite
bounds for unit-square instances (:mod:`momtsp_env.spaces`).

## Illegal actions and the step limit
``illegal_action="raise"`` (default): an illegal action raises ``ValueError`` naming the agent, the
action and the rule. ``"stay"`` (for clients that sample without masks, such as RLlib's default
modules): the agent stays where it is, ``infos[agent]["illegal_action"]`` is True, the turn rule picks
the next agent, and the step's team reward is ``-(D, D)``, ``D`` the longest distance an agent can move
(:meth:`momtsp_env.game.MomtspGame.fine`): at least what any legal move costs, charged when it is made,
so that a discounted return sees it. ``max_steps``: the episode is truncated (``truncations``) after
this many steps; by default ``4 (n + A)`` under ``"stay"``, none under ``"raise"``
(:func:`momtsp_env.reset.step_limit`). A truncated episode is charged for the plan it left unfinished:
the truncating step's reward adds what brings the charges up to ``B``, an upper bound on the
``(f1, f2)`` of every plan that completes it (:meth:`momtsp_env.game.MomtspGame.completion_bound`), where
the lengths travelled and the fines are less; each agent's episode sum is then ``-max(B, F_t + fines)``
per objective, and no truncated play (doing nothing included) scores better than a legal play that
finishes from the same state, discounted or not. ``infos[agent]["completion_bound"]`` is the bound of
the current state from reset on, and on the truncating step what was charged in all
(:meth:`raw_env.charged_objectives`).

## Reward
A team reward: after every step each agent receives ``-(F_t - F_{t-1})`` where ``F_t`` is
(total, longest) distance travelled so far, so each agent's episode sum is ``-(f1, f2)`` of the final
solution (float32). Use :mod:`momtsp_env.wrappers` for a scalar reward.

``infos[agent]["objectives"]`` is the (total, longest) distance travelled so far (float32) from
``reset`` on: the final ``(f1, f2)`` once the episode terminates, so no client has to unwrap.

## Turns
``turn_rule="least_cost"`` (default): the unfinished agent with the smallest length so far acts next,
ties to the lowest index; ``"round_robin"``: the next unfinished agent in cyclic order. A solver that
picks agents itself (CAMO's agent selection) calls :meth:`raw_env.select_agent` before ``step``,
before or after ``last()``: the reward ``last()`` reported is the one reset at the next step (so
every agent's sum of ``last()`` rewards is ``-(f1, f2)`` in any call order).
The episode terminates when every node is visited; unfinished agents then return automatically.

## Reset
``reset(seed=None, options={"instance": Instance, "preference": (w1, w2)})``. Without an instance a
uniform one is drawn from the env's seeded generator; without a preference one is drawn uniformly
from ``[0, 1]^2`` and normalised. The instance must match ``n_nodes`` and ``n_agents``.

``options={"situation": Situation}`` (:mod:`momtsp_env.situation`) starts from a plan part-way: its
instance (added targets included), visited targets closed, each robot where it stands with its
travelled length in the observation's ``position`` and ``length`` fields, failed robots finished
(``finished`` flag set, never selected). The first agent to act is the turn rule's. The rewards then
sum to minus the *remaining* part of (f1, f2): ``infos[agent]["objectives"]`` starts at what was
already travelled and ends at the whole plan's (f1, f2).

## Version history
- v0: first release.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium.utils import EzPickle, seeding
from pettingzoo import AECEnv
from pettingzoo.utils import wrappers

from .game import TURN_RULES, MomtspGame
from .rendering import RenderMixin
from .spaces import ObservationFormat, observation_layout
from .instance import Instance, check_count
from .reset import completion_info, start_episode, step_limit

__all__ = ["raw_env", "env", "observation_layout"]


class raw_env(RenderMixin, AECEnv, EzPickle):
    """The MOMTSP AEC environment without PettingZoo's order-enforcing wrapper (see module doc)."""

    metadata = {
        "render_modes": ["human", "rgb_array"],
        "name": "momtsp_v0",
        "is_parallelizable": False,
        "render_fps": 4,
        "has_manual_policy": False,
        "reward": "vector (2,): -(delta total length, delta makespan)",
    }

    def __init__(
        self,
        n_nodes: int = 20,
        n_agents: int = 2,
        turn_rule: str = "least_cost",
        render_mode: str | None = None,
        mask_location: str = "obs",
        observation_key: str = "observation",
        mask_key: str = "action_mask",
        bounded: bool = False,
        illegal_action: str = "raise",
        max_steps: int | None = None,
    ) -> None:
        EzPickle.__init__(
            self,
            n_nodes,
            n_agents,
            turn_rule,
            render_mode,
            mask_location,
            observation_key,
            mask_key,
            bounded,
            illegal_action,
            max_steps,
        )
        super().__init__()
        self.n_nodes = check_count(n_nodes, "n_nodes", 1)
        self.n_agents = check_count(n_agents, "n_agents", 1)
        if turn_rule not in TURN_RULES:
            raise ValueError(f"turn_rule must be one of {TURN_RULES}, got {turn_rule!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.turn_rule = turn_rule
        self.render_mode = render_mode
        self.illegal_action = illegal_action
        self.max_steps = step_limit(illegal_action, max_steps, self.n_nodes, self.n_agents)
        self.possible_agents = [f"agent_{i}" for i in range(self.n_agents)]
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self._format = ObservationFormat(self.n_nodes, self.n_agents, mask_location, observation_key, mask_key, bounded)
        self._layout = observation_layout(self.n_nodes, self.n_agents)
        obs_space = self._format.space()
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        act_space: gymnasium.spaces.Discrete = gymnasium.spaces.Discrete(self.n_nodes + 1)
        self.action_spaces = {a: act_space for a in self.possible_agents}
        rew_space = gymnasium.spaces.Box(-np.inf, 0.0, (2,), np.float32)
        self.reward_spaces = {a: rew_space for a in self.possible_agents}
        self.state_space = self._format.state_space()
        self.np_random, _ = seeding.np_random(None)
        self.instance: Instance | None = None
        self.preference: np.ndarray | None = None
        self._figure = None
        self._cum: dict = {}
        self._reported: str | None = None

    # -- spaces -----------------------------------------------------------------------------
    def observation_space(self, agent: str) -> gymnasium.spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> gymnasium.spaces.Space:
        return self.action_spaces[agent]

    def reward_space(self, agent: str) -> gymnasium.spaces.Space:
        """``Box((2,), float32)``: negated increments of (total length, makespan)."""
        return self.reward_spaces[agent]

    # -- episode ----------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        instance, self.preference, situation = start_episode(self, seed, options)
        self.instance = instance
        self._game = MomtspGame(instance, self.turn_rule, situation)
        self.agents = self.possible_agents[:]
        self.rewards = dict(zip(self.agents, np.zeros((self.n_agents, 2), dtype=np.float32)))
        # every agent's sum is a row of one block, so a step adds the team reward to all of them at once
        self._cum_block = np.zeros((self.n_agents, 2), dtype=np.float32)
        self._cumulative_rewards = dict(zip(self.agents, self._cum_block))
        self._reported = None
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self._objectives = self.game.objectives()
        self._steps = 0
        self.infos = self._infos()
        obs = np.zeros(self._layout["preference"].stop, dtype=np.float32)
        obs[self._layout["coords"]] = instance.coords.ravel()
        obs[self._layout["visited"]] = self.game.visited
        obs[self._layout["preference"]] = self.preference
        self._obs = obs
        self._update_obs(range(self.n_agents), 0)
        self.agent_selection = self.possible_agents[self.game.next_agent(-1)]
        if self.render_mode == "human":
            self.render()

    # -- reward bookkeeping ---------------------------------------------------------------
    # PettingZoo's last() reads _cumulative_rewards[agent_selection] (through any wrapper); the env
    # remembers which agent's sum was read so that the next step resets that one, not the agent a
    # select_agent() call made act: otherwise a select_agent() between last() and step() would reset
    # an unread sum and keep counting a read one (sums off by several times the objective).
    @property
    def _cumulative_rewards(self) -> dict:
        if getattr(self, "agent_selection", None) is not None:
            self._reported = self.agent_selection
        return self._cum

    @_cumulative_rewards.setter
    def _cumulative_rewards(self, value: dict) -> None:
        self._cum = value

    def _accumulate_rewards(self) -> None:
        # every agent is in play until the episode ends (all terminate at once, the dead steps come
        # after), so one add to the block equals PettingZoo's loop over self.rewards
        self._cum_block += self.rewards[self.possible_agents[0]]

    def state(self) -> np.ndarray:
        """The global state (:attr:`state_space`): the observation without any agent's ``self`` one-hot."""
        self.game_or_raise("state()")
        return self._format.state(self._obs)

    def observe(self, agent: str):
        obs = self._obs.copy()
        index = self._index[agent]
        obs[self._layout["self"].start + index] = 1.0
        return self._format.observation(obs, self.game.action_mask(index))

    def _infos(self, illegal: str | None = None) -> dict[str, dict]:
        """Every agent's info, with the same keys from reset on: ``objectives``, ``illegal_action`` (the
        last step's action of this agent was illegal and ignored, under ``"stay"``), ``completion_bound``
        (:func:`momtsp_env.reset.completion_info`), and the mask under ``mask_location="info"``."""
        objectives = _rows(self._objectives, len(self.agents))
        bound = completion_info(self.game)
        masks = self.game.masks() if self._format.mask_location == "info" else None  # else no (A, n+1) masks
        return {
            name: {
                "objectives": row,
                "illegal_action": name == illegal,
                "completion_bound": bound.copy(),
                **({} if masks is None else self._format.info(masks[self._index[name]])),
            }
            for name, row in zip(self.agents, objectives)
        }

    def current_objectives(self) -> np.ndarray:
        """(total, longest) distance travelled so far, ``(2,)`` float64; ``(f1, f2)`` at the end."""
        return self._objectives.copy()

    def charged_objectives(self) -> np.ndarray:
        """``(2,)`` float64, minus what the rewards sum to so far (:meth:`momtsp_env.game.MomtspGame.charged`):
        :meth:`current_objectives` plus the fines of illegal actions, or after a truncation what it charged
        in all."""
        return self.game.charged()

    def select_agent(self, agent: str) -> None:
        """Make ``agent`` the next to act (overriding the turn rule for this step).

        Raises:
            ValueError: for an unknown agent, a finished agent, or a game that is over.
        """
        if agent not in self._index:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
        self.game_or_raise("select_agent")
        if self.game.done:
            raise ValueError(f"cannot select {agent}: the episode is over")
        if self.game.finished[self._index[agent]]:
            raise ValueError(f"cannot select {agent}: it has already returned to the depot")
        self.agent_selection = agent

    def step(self, action: int | None) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        index = self._index[agent]
        try:
            act = self.game.check_action(index, action)
        except ValueError:
            if self.illegal_action == "raise":
                raise
            act = None  # "stay": the agent stays where it is, and it is the turn rule's next agent's turn
        read = self._reported if self._reported in self._cum else agent
        self._cum[read][...] = 0.0  # its row of the block, in place
        self._reported = None
        game = self.game
        if act is not None:
            moved = game.apply(index, act)
            previous, self._objectives = self._objectives, game.objectives()
            reward = (previous - self._objectives).astype(np.float32)
            self._update_obs(moved, act)
        else:  # an illegal action is charged when it is made (a discounted return sees it)
            reward = -game.fine().astype(np.float32)
        self._steps += 1
        cut = not game.done and self.max_steps is not None and self._steps >= self.max_steps
        if cut:  # the rest of the plan is charged at its bound: stopping early never beats finishing
            reward = reward - game.truncate().astype(np.float32)
        self.rewards = dict(zip(self.agents, _rows(reward, len(self.agents))))
        self.infos = self._infos(illegal=agent if act is None else None)
        if game.done:
            for name in self.agents:
                self.terminations[name] = True
        else:
            if cut:
                for name in self.agents:
                    self.truncations[name] = True
            self.agent_selection = self.possible_agents[game.next_agent(index)]
        self._accumulate_rewards()
        if self.render_mode == "human":
            self.render()

    def _update_obs(self, agents: Sequence[int], action: int) -> None:
        lay, game, obs = self._layout, self.game, self._obs
        if action:
            obs[lay["visited"].start + action] = 1.0
        coords = game.coords
        for a in agents:
            p = lay["position"].start + 2 * a
            obs[p : p + 2] = coords[game.position[a]]
            obs[lay["length"].start + a] = game.lengths[a]
            obs[lay["finished"].start + a] = float(game.finished[a])

    def _clear_rewards(self) -> None:
        for name in self.rewards:
            self.rewards[name] = np.zeros(2, dtype=np.float32)


def _rows(vector: np.ndarray, count: int) -> np.ndarray:
    """``(count, 2)`` float32 copies of ``vector``: one row per agent, each its own (no aliasing between
    agents), made in one allocation."""
    out = np.empty((count, 2), dtype=np.float32)
    out[:] = vector
    return out


def env(**kwargs: Any) -> AECEnv:
    """The MOMTSP AEC env (``raw_env(**kwargs)``) inside PettingZoo's order-enforcing wrapper.

    Illegal actions raise ``ValueError`` from the env itself (no assertion wrapper, so the message
    names the agent, the action and the rule), and so does ``state()`` before ``reset()``, as in the
    parallel env.
    """
    return _OrderEnforcing(raw_env(**kwargs))


class _OrderEnforcing(wrappers.OrderEnforcingWrapper):
    """PettingZoo's order enforcing, but ``state()`` before ``reset()`` is the env's own ``ValueError``
    (the same as the parallel env's), not the wrapper's ``AssertionError``."""

    def state(self) -> np.ndarray:
        return self.env.state()
