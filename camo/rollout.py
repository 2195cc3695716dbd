"""Auto-regressive decoding of CAMO: agent selection, then node selection, until every rollout is done.

One loop serves training (sampling, with gradients) and inference (greedy, no gradients). What does
not change between steps is cached: the node-selection keys/values of the encoding, each agent's
running max-pool of visited node embeddings, and the key vectors of agents that did not move (only
the moved agent's key network runs each step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from .model import CAMOModel, Encoding, take_rows
from .state import MTSPState

__all__ = ["Rollout", "rollout", "first_node_scores", "routes_from_actions"]


@dataclass
class Rollout:
    """Decoded rollouts of ``B x K``.

    Attributes:
        agents, nodes: ``(B, K, T)`` int64, the action of every step (the forced first one included;
            dummy ``(0, 0)`` steps after a rollout is done).
        log_prob: ``(B, K)`` sum of log-probabilities of the free (not forced) steps.
        objectives: ``(B, K, 2)`` (total length, makespan) from the state.
    """

    agents: Tensor
    nodes: Tensor
    log_prob: Tensor
    objectives: Tensor


def _select(logits: Tensor, uniform: Tensor | None) -> Tensor:
    """Argmax of ``logits: (B, K, M)``, or with ``uniform: (B, K)`` in [0, 1) a sample by inverse CDF.

    Each rollout's draw depends on its own uniform only, so decoding a batch in chunks samples the
    same actions as decoding it whole. Entries of probability 0 (masked) are never drawn.
    """
    if uniform is None:
        return logits.argmax(dim=-1)
    probs = torch.softmax(logits, dim=-1)
    cdf = probs.cumsum(dim=-1)
    pick = torch.searchsorted(cdf, (uniform * cdf[..., -1])[..., None].contiguous(), right=True)[..., 0]
    index = torch.arange(probs.shape[-1], device=probs.device)
    last = torch.where(probs > 0, index, -1).max(dim=-1).values  # rounding can put the draw past the end
    return torch.minimum(pick, last)


class _Caches:
    """Per-agent max-pool and key vectors, ``(B, K, A, d)`` each, updated for the moved agent only."""

    def __init__(self, model: CAMOModel, enc: Encoding, coords: Tensor, starts: int, n_agents: int) -> None:
        b, _, d = enc.nodes.shape
        self.model, self.enc, self.coords = model, enc, coords
        self.pool = enc.nodes[:, 0][:, None, None].expand(b, starts, n_agents, d)
        depot_key = model.agent_keys(coords[:, 0], torch.zeros(b, dtype=coords.dtype, device=coords.device))
        self.keys = depot_key[:, None, None].expand(b, starts, n_agents, d)
        self._owned = False  # pool and keys are still broadcast views

    def moved(self, state: MTSPState, agent: Tensor, node: Tensor) -> None:
        b, k, a, d = self.pool.shape
        flat = torch.arange(b * k, device=agent.device) * a + agent.reshape(-1)  # rows of (B*K*A, d)
        seen = take_rows(self.enc.nodes, node)  # (B, K, d)
        pooled = torch.maximum(self.pool.reshape(-1, d).index_select(0, flat).view(b, k, d), seen)
        xy = take_rows(self.coords, state.agent_position(agent))
        key = self.model.agent_keys(xy, state.agent_length(agent))
        if torch.is_grad_enabled():  # autograd needs the old tensors: out of place
            self.pool = self.pool.reshape(-1, d).index_copy(0, flat, pooled.reshape(-1, d)).view(b, k, a, d)
            self.keys = self.keys.reshape(-1, d).index_copy(0, flat, key.reshape(-1, d)).view(b, k, a, d)
        else:
            if not self._owned:
                self.pool, self.keys, self._owned = self.pool.contiguous(), self.keys.contiguous(), True
            self.pool.view(-1, d).index_copy_(0, flat, pooled.reshape(-1, d))
            self.keys.view(-1, d).index_copy_(0, flat, key.reshape(-1, d))


def _forced(forced: Tensor, t: int, column: int, allowed: Tensor) -> Tensor:
    """Column ``column`` of the forced actions of free step ``t``, ``(B, K)``, checked against ``allowed: (B, K, M)``."""
    if t >= forced.shape[2]:
        raise ValueError(f"forced actions end after {forced.shape[2]} steps, but some rollouts are not done")
    choice = forced[:, :, t, column]
    if not bool(allowed.gather(-1, choice[..., None]).all()):
        bad = (~allowed.gather(-1, choice[..., None])[..., 0]).nonzero()[0].tolist()
        what = "agent" if column == 0 else "node"
        raise ValueError(f"forced {what} {int(choice[tuple(bad)])} at free step {t} of rollout {tuple(bad)} is illegal")
    return choice


def _log_prob(logits: Tensor, choice: Tensor) -> Tensor:
    return torch.log_softmax(logits, dim=-1).gather(-1, choice[..., None])[..., 0]


def rollout(
    model: CAMOModel,
    enc: Encoding,
    coords: Tensor,
    dist: Tensor,
    row_instance: Tensor,
    n_agents: int,
    first_nodes: Tensor | None,
    *,
    uniforms: Tensor | None = None,
    forced: Tensor | None = None,
) -> Rollout:
    """Decode ``K`` rollouts for each of the ``B`` encoded rows.

    Args:
        enc: the encoding of the ``B`` rows (:meth:`CAMOModel.encode`).
        coords: ``(B, N, 2)`` the coordinates the model saw (after any augmentation).
        dist: ``(I, N, N)`` distances of the instances; ``row_instance: (B,)`` maps rows to them.
        first_nodes: ``(B, K)`` nodes in 1..n forced as agent 0's first move (POMO starts), or
            ``None`` for ``K = 1`` free rollout.
        uniforms: ``(B, K, T, 2)`` uniforms in [0, 1), ``T >= n + A``: sample the agent and the node of
            free step t from the policy with ``uniforms[:, :, t]`` (training); ``None``: greedy.
        forced: ``(B, K, T, 2)`` int64 ``(agent, node)`` of every free step (teacher forcing, dummy
            ``(0, 0)`` once a rollout is done; :mod:`camo.teacher`): ``log_prob`` is then the
            log-likelihood of these actions. An illegal forced action is an error.
    """
    starts = 1 if first_nodes is None else first_nodes.shape[1]
    state = MTSPState(dist, row_instance, n_agents, starts)
    caches = _Caches(model, enc, coords, starts, n_agents)
    b = coords.shape[0]
    sample = uniforms is not None
    steps = dist.shape[-1] - 1 + n_agents
    if sample and (uniforms.shape[:2] != (b, starts) or uniforms.shape[2] < steps or uniforms.shape[3:] != (2,)):
        raise ValueError(f"uniforms must be (B={b}, K={starts}, T >= n + A = {steps}, 2), got {tuple(uniforms.shape)}")
    if forced is not None and (forced.shape[:2] != (b, starts) or forced.shape[3:] != (2,)):
        raise ValueError(f"forced must be (B={b}, K={starts}, T, 2), got {tuple(forced.shape)}")
    log_prob = torch.zeros(b, starts, dtype=coords.dtype, device=coords.device)
    agents, nodes = [], []
    if first_nodes is not None:
        agent = torch.zeros_like(first_nodes)
        state.step(agent, first_nodes)
        caches.moved(state, agent, first_nodes)
        agents.append(agent)
        nodes.append(first_nodes)
    t = 0
    while not bool(state.done.all()):
        agent_scores = model.agent_logits(enc, caches.pool, caches.keys, state.agent_mask())
        if forced is not None:
            agent = _forced(forced, t, 0, state.agent_mask())
        else:
            agent = _select(agent_scores, uniforms[:, :, t, 0] if sample else None)
        here = state.agent_position(agent)
        node_mask = state.node_mask(agent)
        node_scores = model.node_logits(enc, here, state.agent_length(agent), node_mask)
        node = _forced(forced, t, 1, node_mask) if forced is not None else _select(
            node_scores, uniforms[:, :, t, 1] if sample else None)
        t += 1
        if sample or forced is not None or torch.is_grad_enabled():
            log_prob = log_prob + _log_prob(agent_scores, agent) + _log_prob(node_scores, node)
        state.step(agent, node)
        caches.moved(state, agent, node)
        agents.append(agent)
        nodes.append(node)
    return Rollout(torch.stack(agents, -1), torch.stack(nodes, -1), log_prob, state.objectives())


def first_node_scores(model: CAMOModel, enc: Encoding, coords: Tensor) -> Tensor:
    """``(B, n)`` scores of agent 0's first node among 1..n (the greedy ranking of POMO starts)."""
    b, n_nodes, _ = coords.shape
    zero = torch.zeros(b, 1, dtype=torch.long, device=coords.device)
    allowed = torch.ones(b, 1, n_nodes, dtype=torch.bool, device=coords.device)
    allowed[..., 0] = False
    length = torch.zeros(b, 1, dtype=coords.dtype, device=coords.device)
    return model.node_logits(enc, zero, length, allowed)[:, 0, 1:]


def routes_from_actions(agents: np.ndarray, nodes: np.ndarray, n_agents: int) -> list[list[int]]:
    """Route set of one rollout from its ``(T,)`` agent and node actions (node 0 adds nothing)."""
    routes: list[list[int]] = [[] for _ in range(n_agents)]
    for a, v in zip(agents.tolist(), nodes.tolist()):
        if v > 0:
            routes[a].append(v)
    return routes
