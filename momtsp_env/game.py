"""Game logic of MOMTSP construction, independent of PettingZoo.

Agents ``0..n_agents-1`` start at the depot, or where a :class:`momtsp_env.situation.Situation` puts
them (a plan part-way: visited targets closed, each robot at its node or point with its travelled
length, failed robots finished where they stand). An action of agent ``a`` is ``0`` (return to the depot
and finish; an agent that never left stays idle) or a node ``i`` in 1..n (go there). Rules:

- a visited node can not be chosen again;
- a finished agent does not act again;
- the last unfinished agent can not finish while nodes remain (so every play ends feasible);
- once every node is visited, every unfinished agent returns to the depot and the game is over.

Tour lengths are accumulated edge by edge in float64, the same sums as
:func:`momtsp_env.objectives.route_lengths` (and :meth:`Situation.lengths` from a situation).
"""

from __future__ import annotations

import numbers

import numpy as np

from .instance import Instance
from .objectives import objectives_from_lengths
from .situation import Situation

__all__ = ["TURN_RULES", "CONFLICT_RULES", "MomtspGame"]

TURN_RULES = ("least_cost", "round_robin")
#: who gets a node that several agents choose in one simultaneous step (the others stay where they are)
CONFLICT_RULES = ("nearest", "lowest_index", "priority")


class MomtspGame:
    """Mutable state of one construction episode on ``instance``.

    Attributes:
        position: ``(n_agents,)`` int64, the row of :attr:`dist` and :attr:`coords` each agent stands on:
            a node (0 = depot), or ``n+1+k`` for agent ``k`` between stops at the start of a situation.
        dist: ``(n+1+P, n+1)`` the instance's distances, plus a row for each of the ``P`` agents between
            stops (from its point to every node).
        coords: ``(n+1+P, 2)`` the positions of those rows.
        lengths: ``(n_agents,)`` float64, distance travelled so far by each agent.
        finished: ``(n_agents,)`` bool, agents that have returned for good.
        visited: ``(n+1,)`` bool, visited nodes (entry 0, the depot, stays False).
        routes: the partial solution in the project's route format.
    """

    def __init__(self, instance: Instance, turn_rule: str = "least_cost", situation: Situation | None = None) -> None:
        if turn_rule not in TURN_RULES:
            raise ValueError(f"turn_rule must be one of {TURN_RULES}, got {turn_rule!r}")
        self.instance = instance
        self.turn_rule = turn_rule
        n, a = instance.n, instance.n_agents
        self.dist, self.coords = instance.dist, instance.coords
        self.position = np.zeros(a, dtype=np.int64)
        self.lengths = np.zeros(a, dtype=np.float64)
        self.finished = np.zeros(a, dtype=bool)
        self.visited = np.zeros(n + 1, dtype=bool)
        self.routes: list[list[int]] = [[] for _ in range(a)]
        if situation is not None:
            self._start_from(situation)
        self.remaining = n - int(self.visited.sum())
        self.active = a - int(self.finished.sum())
        self.bound: np.ndarray | None = None  # what a truncation charged in all (:meth:`truncate`)
        self.far = float(self.dist.max())  # D: the longest move an agent can make from any row it stands on
        self.fines = np.zeros(2)  # what illegal actions were charged so far (:meth:`fine`)
        # node part of every unfinished agent's mask: 1 for unvisited nodes
        self._open = (~self.visited).astype(np.int8)
        self._open[0] = 0

    def _start_from(self, situation: Situation) -> None:
        between = np.flatnonzero(situation.node < 0)
        if between.size:
            self.dist = np.vstack([self.dist, situation.start_rows()[between]])
            self.coords = np.vstack([self.coords, situation.point[between]])
        self.position[:] = situation.node
        self.position[between] = self.instance.n + 1 + np.arange(between.size)
        self.lengths[:] = situation.travelled
        self.finished[:] = situation.failed
        self.visited[:] = situation.visited
        self.routes = [list(route) for route in situation.executed]

    @property
    def done(self) -> bool:
        """True once every node is visited and every agent is back at the depot."""
        return self.active == 0

    def objectives(self) -> np.ndarray:
        """``(total, max)`` of the lengths travelled so far; ``(f1, f2)`` once :attr:`done`."""
        return objectives_from_lengths(self.lengths)

    def completion_bound(self) -> np.ndarray:
        """``(2,)`` float64: an upper bound on the ``(f1, f2)`` of every plan that completes the play from here.

        Every move still to come (a visit per remaining target, a return per unfinished agent) is at most
        ``D`` (:attr:`far`), the longest entry of :attr:`dist` (from any row an agent can stand on to any
        node), so ``f1 <= travelled + (remaining + unfinished) D``, and every unfinished agent's final length
        is at most its length + ``(remaining + 1) D`` (a finished agent's is its length). Once :attr:`done`,
        the objectives.
        """
        if self.done:
            return self.objectives()
        total = float(self.lengths.sum()) + (self.remaining + self.active) * self.far
        final = np.where(self.finished, self.lengths, self.lengths + (self.remaining + 1) * self.far)
        return np.array([total, float(final.max())])

    def fine(self, count: int = 1) -> np.ndarray:
        """Charge ``count`` illegal actions (ignored under ``illegal_action="stay"``) when they are made: each
        costs ``(D, D)``, at least what any legal move adds to either objective, so that a discounted return
        sees the cost of doing nothing at once. Returns the charge, ``(2,)`` float64."""
        charge = np.full(2, count * self.far)
        self.fines += charge
        return charge

    def truncate(self) -> np.ndarray:
        """End the play unfinished: :attr:`bound`, what the episode is charged in all, becomes per objective
        the larger of :meth:`completion_bound` and what was charged so far (travelled + fines), so that
        stopping early never beats finishing; returns what this adds to the charges (``(2,)``, >= 0)."""
        before = self.charged()
        self.bound = np.maximum(self.completion_bound(), before)
        return self.bound - before

    def charged(self) -> np.ndarray:
        """``(2,)``: what the envs' rewards have charged so far, negated: the objectives travelled plus the
        fines of illegal actions (:meth:`fine`), or after :meth:`truncate` :attr:`bound`."""
        return self.objectives() + self.fines if self.bound is None else self.bound.copy()

    def action_mask(self, agent: int) -> np.ndarray:
        """Legal actions of ``agent`` as ``(n+1,)`` int8 (all zeros for a finished agent)."""
        if self.finished[agent]:
            return np.zeros_like(self._open)
        mask = self._open.copy()
        mask[0] = 1 if (self.active > 1 or self.remaining == 0) else 0
        return mask

    @property
    def unfinished(self) -> np.ndarray:
        """``(n_agents,)`` bool: the agents that may still act."""
        return ~self.finished

    def masks(self) -> np.ndarray:
        """Legal actions of every agent, ``(n_agents, n+1)`` int8 (row ``a`` = :meth:`action_mask` of ``a``)."""
        out = np.repeat(self._open[None], self.instance.n_agents, axis=0)
        out[:, 0] = 1 if (self.active > 1 or self.remaining == 0) else 0
        out[self.finished] = 0
        return out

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

    def apply(self, agent: int, action: int) -> list[int]:
        """Apply a legal ``action`` (checked by :meth:`check_action`) for ``agent``; returns the agents
        that moved (the acting one, and every unfinished one when the last node sends them home)."""
        if action == 0:
            self._return(agent)
            return [agent]
        moved = [agent]
        self.lengths[agent] += self.dist[self.position[agent], action]
        self.position[agent] = action
        self.visited[action] = True
        self._open[action] = 0
        self.routes[agent].append(action)
        self.remaining -= 1
        if self.remaining == 0:
            for other in range(self.instance.n_agents):
                if not self.finished[other]:
                    self._return(other)
                    moved.append(other)
        return sorted(set(moved))

    def _return(self, agent: int) -> None:
        self.lengths[agent] += self.dist[self.position[agent], 0]
        self.position[agent] = 0
        self.finished[agent] = True
        self.active -= 1

    # -- simultaneous moves (the parallel env) ---------------------------------------------------
    def resolve(
        self, actions: dict[int, int], rule: str = "nearest", priority: np.ndarray | None = None
    ) -> dict[int, int]:
        """The moves that happen when the unfinished agents act at once: ``{agent: action}`` of legal
        actions (:meth:`check_action`) in, ``{agent: action}`` of the agents that move out; the
        others stay where they are this step.

        - Several agents choosing one node: the winner by ``rule`` gets it. ``"nearest"``: the
          shortest way there from where it stands; ``"lowest_index"``; ``"priority"``: the largest
          ``priority[agent]`` (a policy's own, e.g. the probability of its choice, as PARCO's
          conflict handler). Ties go to the lowest index.
        - Every unfinished agent choosing 0 (finish) while nodes remain after the step: the finisher
          of lowest index stays, so the play stays feasible.
        """
        if rule not in CONFLICT_RULES:
            raise ValueError(f"conflict rule must be one of {CONFLICT_RULES}, got {rule!r}")
        if rule == "priority" and priority is None:
            raise ValueError("conflict rule 'priority' needs the agents' priorities for this step")
        by_node: dict[int, list[int]] = {}
        for agent, action in actions.items():
            by_node.setdefault(action, []).append(agent)
        moves = {}
        for node, agents in by_node.items():
            if node == 0 or len(agents) == 1:
                moves.update({a: node for a in agents})
                continue
            if rule == "nearest":
                key = [(self.dist[self.position[a], node], a) for a in agents]
            elif rule == "priority" and priority is not None:  # priority: checked above
                key = [(-float(priority[a]), a) for a in agents]
            else:
                key = [(a, a) for a in agents]
            moves[min(key)[1]] = node
        finishing = sorted(a for a, v in moves.items() if v == 0)
        nodes_after = self.remaining - sum(1 for v in moves.values() if v > 0)
        if finishing and nodes_after > 0 and len(finishing) == self.active:
            del moves[finishing[0]]
        return moves

    def apply_joint(self, moves: dict[int, int]) -> None:
        """Apply resolved simultaneous ``moves`` (:meth:`resolve`): visits first, then returns."""
        for agent, action in sorted(moves.items(), key=lambda item: item[1] == 0):
            if action == 0 and self.finished[agent]:
                continue  # already sent home by the last visit of this step
            self.apply(agent, action)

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
