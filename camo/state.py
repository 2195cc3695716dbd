"""Batched MOMTSP construction state in torch: ``B`` rows (instance, preference) x ``K`` rollouts.

The same rules and masks as :class:`momtsp_env.game.MomtspGame`: an agent's action is node 0 (return
and finish) or an unvisited node; a finished agent never acts again; the last unfinished agent can not
finish while nodes remain; once every node is visited the unfinished agents return. A rollout that is
done keeps stepping with a dummy action (agent 0, node 0) that changes nothing.

Distances come from each instance's own matrix (``dist: (I, N, N)``, ``row_instance: (B,)`` says
which instance row b belongs to), so lengths are the environment's; reported objectives are still
taken from :func:`momtsp_env.replay` of the decoded routes.

A :class:`Start` begins every rollout from a plan part-way (:func:`start_of`: a
:class:`momtsp_env.Situation` on its instance, with one extra pre-visited row per robot between
stops), instead of every agent at the depot with nothing visited.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor

from momtsp_env import Situation

__all__ = ["Start", "start_of", "MTSPState", "ParallelMTSPState"]


class Start(NamedTuple):
    """Where every rollout begins, one situation for all rows.

    Attributes:
        position: ``(A,)`` int64, the row each agent stands on.
        length: ``(A,)`` its travelled distance.
        finished: ``(A,)`` bool, failed agents (they never act).
        visited: ``(N,)`` bool, visited targets and the robots' own rows (never a destination).
        seen: ``(A, N)`` bool, the rows each agent has stood on (its visited targets, its own row): the
            decoders' per-agent memory starts from them.
        targets: number of targets ``n`` (rows ``1..n``; rows ``n+1..`` are robots' positions).
    """

    position: Tensor
    length: Tensor
    finished: Tensor
    visited: Tensor
    seen: Tensor
    targets: int

    @property
    def lead(self) -> int:
        """The first agent in service: the one whose first move POMO starts force."""
        return int((~self.finished).nonzero()[0, 0])


def start_of(
    situation: Situation, dtype: torch.dtype = torch.float32, device: str | torch.device = "cpu"
) -> tuple[np.ndarray, np.ndarray, Start]:
    """``(coords (N, 2), dist (N, N), start)`` to decode ``situation`` from: its instance's rows, then one
    row per robot between stops (``N = n + 1 + P``; distances from those rows are Euclidean)."""
    inst = situation.instance
    n, a = inst.n, inst.n_agents
    between = np.flatnonzero(situation.node < 0)
    coords = np.vstack([inst.coords, situation.point[between]])
    size = n + 1 + between.size
    dist = np.zeros((size, size))
    dist[: n + 1, : n + 1] = inst.dist
    if between.size:
        rows = situation.start_rows()[between]
        dist[n + 1 :, : n + 1], dist[: n + 1, n + 1 :] = rows, rows.T
        points = situation.point[between]
        dist[n + 1 :, n + 1 :] = np.sqrt(((points[:, None] - points[None]) ** 2).sum(-1))
    position = situation.node.copy()
    position[between] = n + 1 + np.arange(between.size)
    visited = np.zeros(size, dtype=bool)
    visited[1 : n + 1] = situation.visited[1:]
    visited[n + 1 :] = True
    seen = np.zeros((a, size), dtype=bool)
    for k in range(a):
        seen[k, list(situation.executed[k])] = True
        seen[k, position[k]] = position[k] > 0
    start = Start(
        torch.as_tensor(position, device=device),
        torch.as_tensor(situation.travelled.copy(), dtype=dtype, device=device),
        torch.as_tensor(situation.failed.copy(), device=device),
        torch.as_tensor(visited, device=device),
        torch.as_tensor(seen, device=device),
        n,
    )
    return coords, dist, start


class MTSPState:
    """Mutable state of ``B x K`` rollouts on ``N = n+1`` nodes with ``A`` agents.

    Attributes:
        position: ``(B, K, A)`` int64, node each agent stands on.
        length: ``(B, K, A)`` distance travelled by each agent (dtype of ``dist``).
        finished: ``(B, K, A)`` bool.
        visited: ``(B, K, N)`` bool (entry 0, the depot, stays False).
        remaining: ``(B, K)`` int64, unvisited nodes.
        active: ``(B, K)`` int64, unfinished agents.
    """

    def __init__(
        self, dist: Tensor, row_instance: Tensor, n_agents: int, starts: int, start: Start | None = None
    ) -> None:
        self.dist = dist
        self.row_instance = row_instance
        b, k, n_nodes = row_instance.shape[0], starts, dist.shape[-1]
        dev = dist.device
        self.n_agents = n_agents
        if start is None:
            self.position = torch.zeros(b, k, n_agents, dtype=torch.long, device=dev)
            self.length = torch.zeros(b, k, n_agents, dtype=dist.dtype, device=dev)
            self.finished = torch.zeros(b, k, n_agents, dtype=torch.bool, device=dev)
            self.visited = torch.zeros(b, k, n_nodes, dtype=torch.bool, device=dev)
            self.remaining = torch.full((b, k), n_nodes - 1, dtype=torch.long, device=dev)
            self.active = torch.full((b, k), n_agents, dtype=torch.long, device=dev)
        else:
            self.position = start.position.to(dev).expand(b, k, n_agents).clone()
            self.length = start.length.to(dev, dist.dtype).expand(b, k, n_agents).clone()
            self.finished = start.finished.to(dev).expand(b, k, n_agents).clone()
            self.visited = start.visited.to(dev).expand(b, k, n_nodes).clone()
            self.remaining = torch.full(
                (b, k), int((~start.visited[1 : start.targets + 1]).sum()), dtype=torch.long, device=dev
            )
            self.active = torch.full((b, k), int((~start.finished).sum()), dtype=torch.long, device=dev)
        self._inst = row_instance[:, None].expand(b, k)

    @property
    def done(self) -> Tensor:
        """``(B, K)`` bool, rollouts where every agent is back for good."""
        return self.active == 0

    def agent_mask(self) -> Tensor:
        """``(B, K, A)`` bool, agents that may act (agent 0 alone in done rollouts, the dummy)."""
        allowed = ~self.finished
        allowed[..., 0] |= self.done
        return allowed

    def node_mask(self, agent: Tensor) -> Tensor:
        """``(B, K, N)`` bool, legal nodes of ``agent: (B, K)`` (only node 0 in done rollouts)."""
        allowed = ~self.visited
        allowed[..., 0] = (self.active > 1) | self.done
        allowed[..., 1:] &= ~self.done[..., None]
        return allowed

    def agent_position(self, agent: Tensor) -> Tensor:
        """``(B, K)`` node of ``agent: (B, K)``."""
        return torch.gather(self.position, 2, agent[..., None])[..., 0]

    def agent_length(self, agent: Tensor) -> Tensor:
        """``(B, K)`` length travelled by ``agent: (B, K)``."""
        return torch.gather(self.length, 2, agent[..., None])[..., 0]

    def step(self, agent: Tensor, node: Tensor) -> None:
        """Apply the legal actions ``(agent, node)``, both ``(B, K)`` int64 (dummies in done rollouts)."""
        live = ~self.done
        idx = agent[..., None]
        here = torch.gather(self.position, 2, idx)[..., 0]
        edge = self.dist[self._inst, here, node]  # (B, K); node 0 = the way home
        edge = torch.where(live, edge, torch.zeros_like(edge))
        self.length.scatter_add_(2, idx, edge[..., None])
        self.position.scatter_(2, idx, node[..., None])
        goes_home = live & (node == 0)
        self.finished.scatter_(2, idx, (torch.gather(self.finished, 2, idx)[..., 0] | goes_home)[..., None])
        self.active -= goes_home.long()
        visits = live & (node > 0)
        self.visited.scatter_(
            2, node[..., None], (torch.gather(self.visited, 2, node[..., None])[..., 0] | visits)[..., None]
        )
        self.remaining -= visits.long()
        self._return_home(visits & (self.remaining == 0))

    def _return_home(self, last: Tensor) -> None:
        """Send every unfinished agent of the rollouts ``last: (B, K)`` (their last node was just visited) home."""
        if bool(last.any()):
            home = self.dist[self._inst[..., None], self.position, torch.zeros_like(self.position)]  # (B, K, A)
            back = last[..., None] & ~self.finished
            self.length += torch.where(back, home, torch.zeros_like(home))
            self.position.masked_fill_(back, 0)
            self.finished |= back
            self.active.masked_fill_(last, 0)

    def objectives(self) -> Tensor:
        """``(B, K, 2)``: (total length, makespan) of the lengths so far (the final ones once done)."""
        return torch.stack([self.length.sum(-1), self.length.max(-1).values], dim=-1)


class ParallelMTSPState(MTSPState):
    """The same state under the parallel env's rules (MO-PARCO): every unfinished agent chooses a node
    each step, node 0 (return and finish) closed to all while a single agent is unfinished and nodes
    remain; which choices happen is the caller's conflict handler's (:func:`camo.parco.resolve_conflicts`).
    Finished agents and done rollouts always "choose" node 0, which changes nothing."""

    def live(self) -> Tensor:
        """``(B, K, A)`` bool, unfinished agents of rollouts not done."""
        return ~self.finished & ~self.done[..., None]

    def joint_mask(self) -> Tensor:
        """``(B, K, A, N)`` bool, each agent's legal nodes (only node 0 for agents that are not live)."""
        b, k, a = self.position.shape
        live = self.live()
        allowed = ~self.visited[..., None, :].expand(b, k, a, self.visited.shape[-1]).clone()
        allowed[..., 0] = ((self.active > 1) | (self.remaining == 0))[..., None].expand(b, k, a)
        allowed &= live[..., None]
        allowed[..., 0] |= ~live
        return allowed

    def joint_step(self, choice: Tensor, happens: Tensor) -> None:
        """Apply the choices ``choice: (B, K, A)`` of the agents where ``happens: (B, K, A)`` (the others stay)."""
        visits = happens & (choice > 0)
        home = happens & (choice == 0)
        edge = self.dist[self._inst[..., None], self.position, choice]
        self.length += torch.where(happens, edge, torch.zeros_like(edge))
        self.position = torch.where(happens, choice, self.position)
        self.visited = self.visited.scatter(2, torch.where(visits, choice, 0), visits) | self.visited
        self.visited[..., 0] = False
        self.remaining -= visits.sum(-1)
        self.finished |= home
        self.active -= home.sum(-1)
        self._return_home((self.remaining == 0) & (self.active > 0))
