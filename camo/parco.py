"""MO-PARCO: PARCO (Berto et al., "PARCO: Learning Parallel Autoregressive Policies for Efficient
Multi-Agent Combinatorial Optimization") made multi-objective by CAMO's conditional encoder, the
paper's second neural method (sec. V-A, baseline 5).

In PARCO every agent chooses its next node in the same step. Per step:

1. per-agent context: ``W_c [h_pos; h_depot; length, length - mean length, longest length, share of
   nodes left; sin/cos code of the agent's index]`` (the agent's current node embedding, the
   depot's, its state, and an index code: the agents of MOMTSP are alike, and agents that stand on
   the same node with the same length would otherwise score every node alike and always collide);
2. communication: ``comm_layers`` transformer blocks (MHA + FF, each with CAMO's aggregation) across
   the agents;
3. the multiple pointer: each agent's query attends over the node embeddings (``n_heads``-head
   glimpse, then one clipped compatibility head, ``kappa tanh``), logits ``(B, K, A, N)`` with each
   agent's mask (visited nodes closed; 0 = return and finish, closed for the last unfinished agent);
4. PARCO's priority-based conflict handler: when agents choose one node, the one whose choice has
   the highest probability gets it and the others stay where they are; if every unfinished agent
   chooses to finish while nodes remain, the lowest-index one stays (the parallel env's rule).

The log-probability of a step is the sum over the unfinished agents of the log-probabilities of
the choices that happen (winners and uncontested choices; a loser's choice did not happen, it stayed).
Counting the losers' choices too (the joint sample's likelihood) trained worse in the learning test
of tests/test_parco.py.
Training (REINFORCE with CAMO's shared K-start baseline
and Tchebycheff reward), checkpoints and inference are CAMO's: the model has the same ``encode`` /
``rollout`` / ``first_node_scores`` interface (:mod:`camo.train`, :mod:`camo.inference`).
The decoded rollout is returned as the per-step events of every agent in index order (agent, node;
node 0 for an agent that did not visit a node), which :func:`camo.rollout.routes_from_actions` reads
like CAMO's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .config import CAMOConfig
from .decoding import Rollout, check_decoding_inputs, forced_choice, log_prob_of, rollout_count, select_actions
from .model import Aggregate, ConditionalEncoder, FeedForward
from .state import ParallelMTSPState, Start
from .teacher import parallel_actions

__all__ = ["MOPARCOConfig", "MOPARCOModel", "ParcoEncoding", "parco_rollout", "resolve_conflicts"]


@dataclass(frozen=True)
class MOPARCOConfig(CAMOConfig):
    """MO-PARCO's architecture: CAMO's encoder settings plus PARCO's communication layers."""

    comm_layers: int = 1
    """transformer blocks across agents per step (PARCO's communication layer)"""

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.comm_layers, bool) or not isinstance(self.comm_layers, int) or self.comm_layers < 0:
            raise ValueError(f"MOPARCOConfig.comm_layers must be a non-negative integer, got {self.comm_layers!r}")


#: angular frequencies of the agent-index code (any number of agents)
_FREQUENCIES = torch.tensor([1.0, 0.5, 0.25, 0.125])


class ParcoEncoding(NamedTuple):
    """Per (instance, preference): node embeddings, the pointer's keys/values and its final keys."""

    nodes: Tensor  # (G, N, d)
    keys: Tensor  # (G, heads, N, dk)
    values: Tensor  # (G, heads, N, dk)
    targets: Tensor  # (G, N, d)


class CommunicationLayer(nn.Module):
    """One transformer block over the agents of each rollout: ``x: (R, A, d)``."""

    def __init__(self, cfg: CAMOConfig) -> None:
        super().__init__()
        d = cfg.embed_dim
        self.attn = nn.MultiheadAttention(d, cfg.n_heads, batch_first=True)
        self.aggregate = Aggregate(d, cfg.gated_aggregation)
        self.ff = FeedForward(d, cfg.ff_hidden, cfg.gated_aggregation)

    def forward(self, x: Tensor) -> Tensor:
        y, _ = self.attn(x, x, x, need_weights=False)
        return self.ff(self.aggregate(x, y))


class MOPARCOModel(ConditionalEncoder):
    """MO-PARCO: CAMO's conditional encoder, PARCO's communication layer and multiple pointer."""

    def __init__(self, cfg: MOPARCOConfig | None = None) -> None:
        cfg = cfg or MOPARCOConfig()
        super().__init__(cfg)
        d = cfg.embed_dim
        self.context = nn.Linear(2 * d + 4 + 2 * len(_FREQUENCIES), d)
        self.comm = nn.ModuleList(CommunicationLayer(cfg) for _ in range(cfg.comm_layers))
        self.pointer_q = nn.Linear(d, d, bias=False)
        self.pointer_kv = nn.Linear(d, 2 * d, bias=False)
        self.pointer_out = nn.Linear(d, d, bias=False)

    def draws_per_step(self, n_agents: int) -> int:
        """Uniforms a sampled decoding step draws: one per agent."""
        return n_agents

    @staticmethod
    def teacher_actions(routes, visit_step, home_step):
        """``(first node, (T, A) joint steps)`` this decoder is taught ``routes`` by (:mod:`camo.teacher`;
        the first step includes agent 0's first node)."""
        seq = parallel_actions(routes)
        return int(seq[0, 0]), seq

    def encode(self, coords: Tensor, preference: Tensor) -> ParcoEncoding:
        nodes = self.embed(coords, preference)
        g, n, d = nodes.shape
        heads = self.cfg.n_heads
        kv = self.pointer_kv(nodes).view(g, n, 2, heads, d // heads).permute(2, 0, 3, 1, 4)
        # keys and values contiguous: every decoding step attends over them (a strided view costs 2x per step)
        return ParcoEncoding(nodes, kv[0].contiguous(), kv[1].contiguous(), nodes @ self.pointer_out.weight)

    def forward(self, coords: Tensor, preference: Tensor) -> ParcoEncoding:
        return self.encode(coords, preference)

    #: compute the per-agent context and the communication layers only for rollouts in which some agent
    #: has a choice (done rollouts and forced moves get any query: their one legal node is taken whatever
    #: it scores, with log-probability 0 and no gradient); False computes every rollout (the benchmark's before)
    skip_forced_rows: bool = True

    def logits(
        self, enc: ParcoEncoding, position: Tensor, length: Tensor, remaining: Tensor, allowed: Tensor
    ) -> Tensor:
        """Clipped scores ``(B, K, A, N)`` of every agent's next node, ``-inf`` where not ``allowed``.

        ``position, length: (B, K, A)``; ``remaining: (B, K)`` unvisited share in [0, 1];
        ``allowed: (B, K, A, N)`` bool (every row has at least one allowed entry). Where every agent of a
        rollout has a single allowed node, its scores are finite there and otherwise arbitrary
        (:attr:`skip_forced_rows`).
        """
        b, k, a = position.shape
        d = enc.nodes.shape[-1]
        rows = None
        if self.skip_forced_rows:
            choosing = (allowed.sum(-1) > 1).any(-1).reshape(-1)  # (B*K,) rollouts in which some agent chooses
            if not bool(choosing.all()):
                rows = choosing.nonzero().squeeze(1)
        x = self._agent_queries(enc, position, length, remaining, rows)  # (B*K or R, A, d)
        if rows is not None:
            x = torch.zeros(b * k, a, d, dtype=x.dtype, device=x.device).index_copy(0, rows, x)
        heads = self.cfg.n_heads
        q = x.view(b, k * a, heads, d // heads).transpose(1, 2)  # (B, heads, K*A, dk)
        mask = allowed.reshape(b, 1, k * a, -1)
        glimpse = F.scaled_dot_product_attention(q, enc.keys, enc.values, attn_mask=mask)
        glimpse = glimpse.transpose(1, 2).reshape(b, k * a, d)
        score = torch.bmm(glimpse, enc.targets.transpose(1, 2)).view(b, k, a, -1) / math.sqrt(d)
        return (self.cfg.clip * torch.tanh(score)).masked_fill(~allowed, float("-inf"))

    def _agent_queries(
        self, enc: ParcoEncoding, position: Tensor, length: Tensor, remaining: Tensor, rows: Tensor | None
    ) -> Tensor:
        """The pointer's queries ``(R, A, d)`` (context, communication, ``W_q``) of the rollouts ``rows`` of
        the flattened ``(B*K,)`` (None: all of them)."""
        b, k, a = position.shape
        d = enc.nodes.shape[-1]
        inst = torch.arange(b, device=position.device).repeat_interleave(k)  # (B*K,) the row's instance
        position, length, remaining = position.reshape(b * k, a), length.reshape(b * k, a), remaining.reshape(b * k)
        if rows is not None:
            inst, position, length, remaining = inst[rows], position[rows], length[rows], remaining[rows]
        n_nodes = enc.nodes.shape[1]
        flat = enc.nodes.reshape(b * n_nodes, d)
        here = flat.index_select(0, (position + (inst * n_nodes)[:, None]).reshape(-1)).view(-1, a, d)  # (R, A, d)
        depot = flat.index_select(0, inst * n_nodes)[:, None].expand_as(here)
        mean = length.mean(dim=-1, keepdim=True)
        feats = torch.stack(
            [
                length,
                length - mean,
                length.max(dim=-1, keepdim=True).values.expand_as(length),
                remaining[:, None].expand_as(length),
            ],
            dim=-1,
        )
        angle = torch.arange(a, device=length.device, dtype=length.dtype)[:, None] * _FREQUENCIES.to(length)
        code = torch.cat([angle.sin(), angle.cos()], dim=-1).expand(len(length), a, -1)
        x = self.context(torch.cat([here, depot, feats, code], dim=-1))
        for layer in self.comm:
            x = layer(x)
        return self.pointer_q(x)

    def rollout(
        self,
        enc: ParcoEncoding,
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
        return parco_rollout(
            self, enc, coords, dist, row_instance, n_agents, first_nodes, uniforms=uniforms, forced=forced, start=start
        )

    def first_node_scores(self, enc: ParcoEncoding, coords: Tensor, start: Start | None = None) -> Tensor:
        """``(B, n)`` agent 0's scores of the nodes 1..n at the start, or a ``start``'s lead agent's from
        where it stands, the others as they stand (the ranking of POMO starts)."""
        b, n_nodes, _ = coords.shape
        dev = coords.device
        if start is None:
            position = torch.zeros(b, 1, 1, dtype=torch.long, device=dev)
            allowed = torch.ones(b, 1, 1, n_nodes, dtype=torch.bool, device=dev)
            length = torch.zeros(b, 1, 1, dtype=coords.dtype, device=dev)
            remaining = torch.ones(b, 1, dtype=coords.dtype, device=dev)
            lead, targets = 0, n_nodes - 1
        else:
            a, lead, targets = start.position.shape[0], start.lead, start.targets
            position = start.position.to(dev).expand(b, 1, a)
            allowed = (~start.visited).to(dev).expand(b, 1, a, n_nodes).clone()
            length = start.length.to(dev, coords.dtype).expand(b, 1, a)
            left = int((~start.visited[1 : targets + 1]).sum())
            remaining = torch.full((b, 1), left / targets, dtype=coords.dtype, device=dev)
        allowed[..., 0] = False
        return self.logits(enc, position, length, remaining, allowed)[:, 0, lead, 1 : targets + 1]


def resolve_conflicts(choice: Tensor, priority: Tensor, live: Tensor, active: Tensor, remaining: Tensor) -> Tensor:
    """Which agents' choices happen, ``(B, K, A)`` bool: PARCO's conflict handler.

    ``choice, priority, live: (B, K, A)`` (live = unfinished agents of rollouts not done); among live
    agents that chose the same node > 0, the highest priority wins (ties: lowest index); if every
    live agent chose 0 while nodes remain, the lowest-index one stays. ``active, remaining: (B, K)``.
    """
    a = choice.shape[-1]
    same = (choice[..., :, None] == choice[..., None, :]) & (choice[..., :, None] > 0)
    same &= live[..., :, None] & live[..., None, :]
    index = torch.arange(a, device=choice.device)
    beats = (priority[..., None, :] > priority[..., :, None]) | (
        (priority[..., None, :] == priority[..., :, None]) & (index[None, :] < index[:, None])
    )  # [.., i, j]: j beats i
    beats &= ~torch.eye(a, dtype=torch.bool, device=choice.device)
    loses = (same & beats).any(dim=-1)
    happens = live & ~loses
    finishing = happens & (choice == 0)
    visiting = happens & (choice > 0)
    blocked = (finishing.sum(-1) == active) & (visiting.sum(-1) == 0) & (remaining > 0)
    first = torch.where(finishing, index, a).min(dim=-1).values
    refuse = blocked[..., None] & (index == first[..., None])
    return happens & ~refuse


def _pomo_start(choice: Tensor, priority: Tensor, live: Tensor, first_nodes: Tensor | None, lead: int = 0):
    """``(choice, priority, counted)`` of a step: with ``first_nodes`` (the first step of POMO starts)
    agent ``lead``'s choice is forced to them, wins every conflict and is not counted in the log-probability."""
    if first_nodes is None:
        return choice, priority, live
    choice, priority, counted = choice.clone(), priority.clone(), live.clone()
    choice[..., lead] = first_nodes
    priority[..., lead] = float("inf")
    counted[..., lead] = False
    return choice, priority, counted


def _check_forced_happen(choice: Tensor, happens: Tensor, live: Tensor, t: int) -> None:
    if not bool((happens | ~live).all()):
        bad = tuple((live & ~happens).nonzero()[0].tolist())
        raise ValueError(
            f"forced node {int(choice[bad])} at step {t} of rollout {bad} does not happen (two "
            f"agents chose it, or every agent chose to finish)"
        )


def parco_rollout(
    model: MOPARCOModel,
    enc: ParcoEncoding,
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
    """Decode ``K`` parallel rollouts per encoded row (arguments as :func:`camo.rollout.rollout`;
    ``uniforms: (B, K, T, A)`` with ``T >= n + A``, one draw per agent and step; ``forced: (B, K, T, A)``
    every agent's node of every step (teacher forcing, :mod:`camo.teacher`; 0 for finished agents and
    done rollouts); ``log_prob`` is then the log-likelihood of those choices, agent 0's first one
    excepted when ``first_nodes`` is given (they must agree)); from a ``start`` (a plan part-way,
    :class:`camo.state.Start`) ``first_nodes`` are its lead agent's)."""
    b = coords.shape[0]
    k = rollout_count(first_nodes, uniforms, forced)
    a, n_nodes = n_agents, dist.shape[-1]
    dev, dtype = coords.device, coords.dtype
    sample = uniforms is not None
    check_decoding_inputs(b, k, a, n_nodes, a, uniforms, forced, (a,))
    if forced is not None and first_nodes is not None and not torch.equal(forced[:, :, 0, 0], first_nodes):
        raise ValueError("first_nodes must be agent 0's forced node of step 0")
    state = ParallelMTSPState(dist, row_instance, a, k, start)
    lead, targets = (0, n_nodes - 1) if start is None else (start.lead, start.targets)
    log_prob = torch.zeros(b, k, dtype=dtype, device=dev)
    agents_seq, nodes_seq = [], []
    agent_ids = torch.arange(a, device=dev).expand(b, k, a)
    t = 0
    while not bool(state.done.all()):
        live = state.live()
        allowed = state.joint_mask()
        scores = model.logits(enc, state.position, state.length.to(dtype), state.remaining.to(dtype) / targets, allowed)
        if forced is not None:
            choice = forced_choice(forced, t, allowed)  # rollout index (b, k, agent)
        else:
            choice = select_actions(scores, uniforms[:, :, t] if sample else None)
        logp = log_prob_of(scores, choice)  # (B, K, A)
        choice, priority, counted = _pomo_start(choice, logp.detach(), live, first_nodes if t == 0 else None, lead)
        happens = resolve_conflicts(choice, priority, live, state.active, state.remaining)
        if forced is not None:
            _check_forced_happen(choice, happens, live, t)
        if sample or forced is not None or torch.is_grad_enabled():
            log_prob = log_prob + torch.where(counted & happens, logp, torch.zeros_like(logp)).sum(-1)
        visits = happens & (choice > 0)
        state.joint_step(choice, happens)
        agents_seq.append(agent_ids)
        nodes_seq.append(torch.where(visits, choice, torch.zeros_like(choice)))
        t += 1
    agents_out = torch.stack(agents_seq, dim=2).reshape(b, k, -1)
    nodes_out = torch.stack(nodes_seq, dim=2).reshape(b, k, -1)
    return Rollout(agents_out, nodes_out, log_prob, state.objectives())
