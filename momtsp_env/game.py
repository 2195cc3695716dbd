"""Game logic of MOMTSP construction, independent of PettingZoo.

Agents ``0..n_agents-1`` start at the depot. An action of agent ``a`` is ``0`` (return to the depot
and finish; an agent that never left stays idle) or a node ``i`` in 1..n (go there). Rules:

- a visited node can not be chosen again;
- a finished agent does not act again;
- the last unfinished agent can not finish while nodes remain (so every play ends feasible);
- once every node is visited, every unfinished agent returns to the depot and the game is over.

Tour lengths are accumulated edge by edge in float64, the same sums as
:func:`momtsp_env.objectives.route_lengths`.
"""

from __future__ import annotations

import numbers

import numpy as np

from .instance import Instance
from .objectives import objectives_from_lengths

__all__ = ["TURN_RULES", "MomtspGame"]

TURN_RULES = ("least_cost", "round_robin")


class MomtspGame:
    """Mutable state of one construction episode on ``instance``.

    Attributes:
        position: ``(n_agents,)`` int64, the node each agent stands on (0 = depot).
        lengths: ``(n_agents,)`` float64, distance travelled so far by each agent.
        finished: ``(n_agents,)`` bool, agents that have returned for good.
        visited: ``(n+1,)`` bool, visited nodes (entry 0, the depot, stays False).
        routes: the partial solution in the project's route format.
    """

    def __init__(self, instance: Instance, turn_rule: str = "least_cost") -> None:
        if turn_rule not in TURN_RULES:
            raise ValueError(f"turn_rule must be one of {TURN_RULES}, got {turn_rule!r}")
        self.instance = instance
        self.turn_rule = turn_rule
        self._dist = instance.dist
        n, a = instance.n, instance.n_agents
        self.position = np.zeros(a, dtype=np.int64)
        self.lengths = np.zeros(a, dtype=np.float64)
        self.finished = np.zeros(a, dtype=bool)
        self.visited = np.zeros(n + 1, dtype=bool)
        self.routes: list[list[int]] = [[] for _ in range(a)]
        self.remaining = n
        self.active = a
        # node part of every unfinished agent's mask: 1 for unvisited nodes
        self._open = np.ones(n + 1, dtype=np.int8)
        self._open[0] = 0

    @property
    def done(self) -> bool:
        """True once every node is visited and every agent is back at the depot."""
        return self.active == 0

    def objectives(self) -> np.ndarray:
        """``(total, max)`` of the lengths travelled so far; ``(f1, f2)`` once :attr:`done`."""
        return objectives_from_lengths(self.lengths)

    def action_mask(self, agent: int) -> np.ndarray:
        """Legal actions of ``agent`` as ``(n+1,)`` int8 (all zeros for a finished agent)."""
        if self.finished[agent]:
            return np.zeros_like(self._open)
        mask = self._open.copy()
        mask[0] = 1 if (self.active > 1 or self.remaining == 0) else 0
        return mask

    def check_action(self, agent: int, action: object) -> int:
        """Return ``action`` as an int if ``agent`` may take it, else raise ``ValueError`` saying why."""
        n = self.instance.n
        name = f"agent_{agent}"
        if isinstance(action, bool) or not isinstance(action, numbers.Integral):
            raise ValueError(f"{name}: action must be an integer in 0..{n}, got {action!r}")
        act = int(action)
        if self.done:
            raise ValueError(f"{name}: action {act} after the episode ended; call reset()")
        if self.finished[agent]:
            raise ValueError(f"{name}: action {act} is illegal: this agent has already returned to the depot")
        if act < 0 or act > n:
            raise ValueError(f"{name}: action {act} is out of range: 0 returns to the depot, 1..{n} are nodes")
        if act == 0:
            if self.active == 1 and self.remaining > 0:
                raise ValueError(
                    f"{name}: action 0 (return and finish) is illegal: it is the last active agent "
                    f"and {self.remaining} nodes remain unvisited"
                )
        elif self.visited[act]:
            raise ValueError(f"{name}: action {act} is illegal: node {act} was already visited")
        return act

    def apply(self, agent: int, action: int) -> None:
        """Apply a legal ``action`` (checked by :meth:`check_action`) for ``agent``."""
        if action == 0:
            self._return(agent)
            return
        self.lengths[agent] += self._dist[self.position[agent], action]
        self.position[agent] = action
        self.visited[action] = True
        self._open[action] = 0
        self.routes[agent].append(action)
        self.remaining -= 1
        if self.remaining == 0:
            for other in range(self.instance.n_agents):
                if not self.finished[other]:
                    self._return(other)

    def _return(self, agent: int) -> None:
        self.lengths[agent] += self._dist[self.position[agent], 0]
        self.position[agent] = 0
        self.finished[agent] = True
        self.active -= 1

    def next_agent(self, last: int) -> int:
        """The agent to act after ``last`` under the turn rule (``-1`` when the game is over).

        ``least_cost``: the unfinished agent with the smallest length so far, ties to the lowest
        index. ``round_robin``: the next unfinished agent after ``last`` in cyclic order.
        """
        if self.done:
            return -1
        if self.turn_rule == "least_cost":
            return int(np.argmin(np.where(self.finished, np.inf, self.lengths)))
        a = self.instance.n_agents
        for step in range(1, a + 1):
            cand = (last + step) % a
            if not self.finished[cand]:
                return cand
        return -1
