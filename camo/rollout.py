"""Auto-regressive decoding of CAMO: agent selection, then node selection, until every rollout is done.

One loop serves training (sampling, with gradients) and inference (greedy, no gradients). What does
not change between steps is cached: the node-selection keys/values of the encoding, each agent's
running max-pool of visited node embeddings, and the key vectors of agents that did not move (only
the moved agent's key network runs each step).
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import torch
from torch import Tensor

from .decoding import Rollout, check_decoding_inputs, forced_choice, log_prob_of, rollout_count, select_actions
from .gather import take_rows
from .state import MTSPState, Start

__all__ = ["Encoding", "CollaborativePolicy", "rollout", "first_node_scores"]


class Encoding(NamedTuple):
    """What the decoder needs of one encoded batch, computed once per (instance, preference).

    Attributes:
        nodes: ``(G, N, d)`` final node embeddings h^L (also the SHA keys of node selection).
        graph: ``(G, d)`` mean of the node embeddings.
        keys, values: ``(G, heads, N, dk)`` node-selection MHA keys and values.
        queries: ``(G, N, d)`` node part of the node-selection query, ``W_q[:, :d] h_j``.
        targets: ``(G, N, d)`` keys of the final SHA with ``W^xi`` folded in, ``W^xi^T h_j``.
    """

    nodes: Tensor
    graph: Tensor
    keys: Tensor
    values: Tensor
    queries: Tensor
    targets: Tensor


class CollaborativePolicy(Protocol):
    """What the decoding loop needs of a model (:class:`camo.model.CAMOModel` is one)."""

    def agent_keys(self, position_xy: Tensor, length: Tensor) -> Tensor: ...

    def agent_logits(self, enc: Encoding, pool: Tensor, keys: Tensor, allowed: Tensor) -> Tensor: ...

    def node_logits(self, enc: Encoding, current: Tensor, length: Tensor, allowed: Tensor) -> Tensor: ...


class _Caches:
    """Per-agent max-pool and key vectors, ``(B, K, A, d)`` each, updated for the moved agent only.

    From a :class:`camo.state.Start`, each agent's pool starts as the max over the depot and the rows it
    has stood on, and its key from where it stands with its travelled length."""

    def __init__(
        self,
        model: CollaborativePolicy,
        enc: Encoding,
        coords: Tensor,
        starts: int,
        n_agents: int,
        start: Start | None = None,
    ) -> None:
        b, _, d = enc.nodes.shape
        self.model, self.enc, self.coords = model, enc, coords
        if start is None:
            self.pool = enc.nodes[:, 0][:, None, None].expand(b, starts, n_agents, d)
            depot_key = model.agent_keys(coords[:, 0], torch.zeros(b, dtype=coords.dtype, device=coords.device))
            self.keys = depot_key[:, None, None].expand(b, starts, n_agents, d)
        else:
            seen = start.seen.clone()
            seen[:, 0] = True  # (A, N)
            nodes = enc.nodes[:, None].masked_fill(~seen[None, :, :, None], float("-inf"))  # (B, A, N, d)
            self.pool = nodes.max(dim=2).values[:, None].expand(b, starts, n_agents, d)
            xy = coords[:, start.position]  # (B, A, 2)
            keys = model.agent_keys(xy, start.length.to(coords.dtype)[None].expand(b, n_agents))
            self.keys = keys[:, None].expand(b, starts, n_agents, d)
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


def _choice(scores: Tensor, mask: Tensor, t: int, which: int, uniforms: Tensor | None, forced: Tensor | None) -> Tensor:
    """``(B, K)`` the agent (``which`` 0) or node (1) of free step ``t``: forced, sampled with ``uniforms``, or greedy."""
    if forced is not None:
        return forced_choice(forced[..., which], t, mask)
    return select_actions(scores, uniforms[:, :, t, which] if uniforms is not None else None)


def rollout(
    model: CollaborativePolicy,
    enc: Encoding,
    coords: Tensor,
    dist: Tensor,
    row_instance: Tensor,
    n_agents: int,
    first_nodes: Tensor | None,
    *,
    uniforms: Tensor | None = None,
    forced: Tensor | None = None,
    start: Start | None = None,
) -> Rollout:
    """Decode ``K`` rollouts for each of the ``B`` encoded rows.

    Args:
        enc: the encoding of the ``B`` rows (:meth:`CAMOModel.encode`).
        coords: ``(B, N, 2)`` the coordinates the model saw (after any augmentation).
        dist: ``(I, N, N)`` distances of the instances; ``row_instance: (B,)`` maps rows to them.
        first_nodes: ``(B, K)`` nodes in 1..n forced as agent 0's first move (POMO starts), or
            ``None`` for free rollouts: K of them as ``uniforms`` (or ``forced``) hold, one when greedy.
        uniforms: ``(B, K, T, 2)`` uniforms in [0, 1), ``T >= n + A``: sample the agent and the node of
            free step t from the policy with ``uniforms[:, :, t]`` (training); ``None``: greedy.
        forced: ``(B, K, T, 2)`` int64 ``(agent, node)`` of every free step (teacher forcing,
            :mod:`camo.teacher`; dummy ``(0, 0)`` once a rollout is done): ``log_prob`` is then the
            log-likelihood of these actions. An illegal forced action is an error.
        start: begin from a plan part-way (:class:`camo.state.Start`); ``first_nodes`` are then the
            first moves of its lead agent (the first one in service).
    """
    starts = rollout_count(first_nodes, uniforms, forced)
    state = MTSPState(dist, row_instance, n_agents, starts, start)
    caches = _Caches(model, enc, coords, starts, n_agents, start)
    b = coords.shape[0]
    sample = uniforms is not None
    check_decoding_inputs(b, starts, n_agents, dist.shape[-1], 2, uniforms, forced, (2,))
    log_prob = torch.zeros(b, starts, dtype=coords.dtype, device=coords.device)
    agents, nodes = [], []
    if first_nodes is not None:
        agent = torch.full_like(first_nodes, 0 if start is None else start.lead)
        state.step(agent, first_nodes)
        caches.moved(state, agent, first_nodes)
        agents.append(agent)
        nodes.append(first_nodes)
    t = 0
    while not bool(state.done.all()):
        agent_mask = state.agent_mask()
        agent_scores = model.agent_logits(enc, caches.pool, caches.keys, agent_mask)
        agent = _choice(agent_scores, agent_mask, t, 0, uniforms, forced)
        node_mask = state.node_mask(agent)
        node_scores = model.node_logits(enc, state.agent_position(agent), state.agent_length(agent), node_mask)
        node = _choice(node_scores, node_mask, t, 1, uniforms, forced)
        t += 1
        if sample or forced is not None or torch.is_grad_enabled():
            log_prob = log_prob + log_prob_of(agent_scores, agent) + log_prob_of(node_scores, node)
        state.step(agent, node)
        caches.moved(state, agent, node)
        agents.append(agent)
        nodes.append(node)
    return Rollout(torch.stack(agents, -1), torch.stack(nodes, -1), log_prob, state.objectives())


def first_node_scores(model: CollaborativePolicy, enc: Encoding, coords: Tensor, start: Start | None = None) -> Tensor:
    """``(B, n)`` scores of the first node among 1..n of agent 0 (from a ``start``: of its lead agent,
    from where it stands, visited targets at ``-inf``): the greedy ranking of POMO starts."""
    b, n_nodes, _ = coords.shape
    if start is None:
        here = torch.zeros(b, 1, dtype=torch.long, device=coords.device)
        allowed = torch.ones(b, 1, n_nodes, dtype=torch.bool, device=coords.device)
        length = torch.zeros(b, 1, dtype=coords.dtype, device=coords.device)
        targets = n_nodes - 1
    else:
        lead = start.lead
        here = start.position[lead].expand(b, 1).to(coords.device)
        allowed = (~start.visited).expand(b, 1, n_nodes).clone().to(coords.device)
        length = start.length[lead].to(coords.dtype).expand(b, 1).to(coords.device)
        targets = start.targets
    allowed[..., 0] = False
    return model.node_logits(enc, here, length, allowed)[:, 0, 1 : targets + 1]
