"""The CAMO policy network: conditional encoder and collaborative decoder (paper §IV-B, §IV-C).

Shapes: ``G`` encoded (instance, preference) pairs, ``K`` rollouts (starts) per pair, ``N = n+1``
nodes with the depot at index 0, ``A`` agents, ``d = embed_dim``.

Choices where the paper leaves room (each says why):

- Raw features: the depot and the nodes get separate linear embeddings of their (x, y), as in the
  Attention Model for routing, so the network can tell the depot apart; the preference is embedded
  after normalising it to sum 1 (the reward uses the normalised preference, so two preferences that
  mean the same thing get the same embedding).
- Instance norm in a CA layer runs over the token set {preference} + nodes per feature: the
  preference embedding is a single vector, whose instance norm on its own would be zero.
- The decoder's FF blocks (query of agent selection, keys of agents) are the encoder's 2-layer ReLU
  MLP with its own gated aggregation but without the instance norm, which is undefined for one query
  vector and over agents would couple the agents' keys (then a moved agent would change every key).
- The mean over agents is taken before the linear layer ``W_a`` (the same function, A times cheaper).
- Node selection folds two per-step products into the encoding (the same function, computed once per
  encoding instead of once per step): the node part of ``W_q`` applied to every node embedding, and
  ``W^xi`` moved onto the keys of the final SHA (``(W^xi g) . h_j = g . (W^xi^T h_j)``).
"""

from __future__ import annotations

import math
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .config import CAMOConfig
from .gather import take_rows
from .rollout import Encoding, first_node_scores, rollout
from .teacher import sample_order_actions

__all__ = ["ConditionalEncoder", "CAMOModel", "Encoding", "compile_decoder"]


class TokenNorm(nn.Module):
    """Instance norm over the token axis of ``x: (G, T, d)``, per feature, with affine weights."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.norm = nn.InstanceNorm1d(dim, affine=True)

    def forward(self, x: Tensor) -> Tensor:
        return self.norm(x.transpose(1, 2)).transpose(1, 2)


class Aggregate(nn.Module):
    """GA(X, Y) = X + sigmoid(U_g X - b_g) * Y, or the plain residual X + Y when not ``gated``."""

    def __init__(self, dim: int, gated: bool) -> None:
        super().__init__()
        self.gate = nn.Linear(dim, dim) if gated else None

    def forward(self, x: Tensor, y: Tensor) -> Tensor:
        if self.gate is None:
            return x + y
        return x + torch.sigmoid(self.gate(x)) * y


class FeedForward(nn.Module):
    """Two-layer ReLU MLP followed by its aggregation: ``GA(x, MLP(x))``; ``x: (..., d)``."""

    def __init__(self, dim: int, hidden: int, gated: bool) -> None:
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(dim, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, dim))
        self.aggregate = Aggregate(dim, gated)

    def forward(self, x: Tensor) -> Tensor:
        return self.aggregate(x, self.mlp(x))


class ConditionalAttentionLayer(nn.Module):
    """One CA layer over ``x: (G, 1+N, d)``; token 0 is the preference, tokens 1.. the nodes."""

    def __init__(self, cfg: CAMOConfig) -> None:
        super().__init__()
        d = cfg.embed_dim
        self.n_heads = cfg.n_heads
        self.norm_attn = TokenNorm(d)
        self.conditional = cfg.conditional_attention
        if self.conditional:
            self.film_gamma = nn.Linear(d, d, bias=False)
            self.film_beta = nn.Linear(d, d, bias=False)
        self.qkv = nn.Linear(d, 3 * d, bias=False)
        self.out = nn.Linear(d, d)
        self.aggregate_attn = Aggregate(d, cfg.gated_aggregation)
        self.norm_ff = TokenNorm(d)
        self.mlp = nn.Sequential(nn.Linear(d, cfg.ff_hidden), nn.ReLU(inplace=True), nn.Linear(cfg.ff_hidden, d))
        self.aggregate_ff = Aggregate(d, cfg.gated_aggregation)

    def forward(self, x: Tensor) -> Tensor:
        h = self.norm_attn(x)
        if self.conditional:
            pref, nodes = h[:, :1], h[:, 1:]
            nodes = self.film_gamma(pref) * nodes + self.film_beta(pref)  # FiLM, (G, N, d)
            h = torch.cat([pref, nodes], dim=1)
        g, t, d = h.shape
        q, k, v = self.qkv(h).view(g, t, 3, self.n_heads, d // self.n_heads).permute(2, 0, 3, 1, 4)
        y = F.scaled_dot_product_attention(q, k, v)  # (G, heads, T, dk)
        y = self.out(y.transpose(1, 2).reshape(g, t, d))
        x = self.aggregate_attn(x, y)
        return self.aggregate_ff(x, self.mlp(self.norm_ff(x)))


class ConditionalEncoder(nn.Module):
    """CAMO's conditional encoder (paper §IV-B): depot, node and preference embeddings, then ``L``
    conditional-attention layers; :meth:`embed` gives the final node embeddings. The decoders of
    CAMO (:class:`CAMOModel`) and MO-PARCO (:class:`camo.parco.MOPARCOModel`) build on it."""

    def __init__(self, cfg: CAMOConfig) -> None:
        super().__init__()
        self.cfg = cfg
        d = cfg.embed_dim
        self.depot_embed = nn.Linear(2, d)
        self.node_embed = nn.Linear(2, d)
        self.pref_embed = nn.Linear(2, d)
        self.layers = nn.ModuleList(ConditionalAttentionLayer(cfg) for _ in range(cfg.n_layers))
        self.final_norm = TokenNorm(d) if cfg.final_norm else None

    def embed(self, coords: Tensor, preference: Tensor) -> Tensor:
        """Node embeddings ``(G, N, d)`` of ``coords: (G, N, 2)`` (depot row 0) under ``preference: (G, 2)``."""
        h = torch.cat([self.depot_embed(coords[:, :1]), self.node_embed(coords[:, 1:])], dim=1)
        x = torch.cat([self.pref_embed(preference)[:, None], h], dim=1)  # (G, 1+N, d)
        for layer in self.layers:
            x = layer(x)
        if self.final_norm is not None:
            x = self.final_norm(x)
        return x[:, 1:]


class CAMOModel(ConditionalEncoder):
    """CAMO: ``encode`` once per (instance, preference), then ``agent_logits`` / ``node_logits`` per step.

    ``forward`` is ``encode`` (what DistributedDataParallel wraps); the decoder methods are called
    directly and their gradients reach the same parameters.
    """

    def __init__(self, cfg: CAMOConfig | None = None) -> None:
        cfg = cfg or CAMOConfig()
        super().__init__(cfg)
        d, f, gated = cfg.embed_dim, cfg.ff_hidden, cfg.gated_aggregation
        # agent selection
        self.agent_pool = nn.Linear(d, d)  # W_a, b_a
        self.agent_query = FeedForward(d, f, gated)
        self.agent_context = nn.Linear(3, d)  # (x, y, length) -> d, then FeedForward
        self.agent_key = FeedForward(d, f, gated)
        # node selection
        self.node_query = nn.Linear(d + 1, d, bias=False)  # W_q over [c_a; r_a]
        self.node_kv = nn.Linear(d, 2 * d, bias=False)  # W_k, W_v
        self.node_out = nn.Linear(d, d, bias=False)  # W^xi

    # ------------------------------------------------------------------ encoder
    def encode(self, coords: Tensor, preference: Tensor) -> Encoding:
        """Encode ``coords: (G, N, 2)`` (depot row 0) under ``preference: (G, 2)`` (normalised)."""
        nodes = self.embed(coords, preference)
        g, n, d = nodes.shape
        heads = self.cfg.n_heads
        kv = self.node_kv(nodes).view(g, n, 2, heads, d // heads).permute(2, 0, 3, 1, 4)
        queries = nodes @ self.node_query.weight[:, :d].T
        targets = nodes @ self.node_out.weight
        # keys and values contiguous: every decoding step attends over them (a strided view costs 2x per step)
        return Encoding(nodes, nodes.mean(dim=1), kv[0].contiguous(), kv[1].contiguous(), queries, targets)

    def draws_per_step(self, n_agents: int) -> int:
        """Uniforms a sampled decoding step draws: one for the agent, one for the node."""
        return 2

    @staticmethod
    def teacher_actions(routes, visit_step, home_step):
        """``(first node, (T, 2) free steps)`` this decoder is taught ``routes`` by (:mod:`camo.teacher`)."""
        seq = sample_order_actions(routes, visit_step, home_step)
        return int(seq[0, 1]), seq[1:]

    def rollout(
        self,
        enc: Encoding,
        coords: Tensor,
        dist: Tensor,
        row_instance: Tensor,
        n_agents: int,
        first_nodes: Tensor | None,
        *,
        uniforms: Tensor | None = None,
        forced: Tensor | None = None,
        start=None,
    ):
        """:func:`camo.rollout.rollout` with this model."""
        return rollout(
            self, enc, coords, dist, row_instance, n_agents, first_nodes, uniforms=uniforms, forced=forced, start=start
        )

    def first_node_scores(self, enc: Encoding, coords: Tensor, start=None) -> Tensor:
        """``(B, n)`` scores of agent 0's first node, or a ``start``'s lead agent's (the ranking of POMO starts)."""
        return first_node_scores(self, enc, coords, start)

    def forward(self, coords: Tensor, preference: Tensor) -> Encoding:
        return self.encode(coords, preference)

    # ------------------------------------------------------------------ agent selection
    def agent_keys(self, position_xy: Tensor, length: Tensor) -> Tensor:
        """Key vectors of agents from their ``(x, y)``: ``(..., 2)`` and ``length: (...)``; ``(..., d)``."""
        return self.agent_key(self.agent_context(torch.cat([position_xy, length[..., None]], dim=-1)))

    def agent_logits(self, enc: Encoding, pool: Tensor, keys: Tensor, allowed: Tensor) -> Tensor:
        """Clipped agent scores ``(B, K, A)`` (row b of the state = row b of ``enc``), ``-inf`` where not ``allowed``.

        Args:
            pool: ``(B, K, A, d)`` running max-pool of each agent's visited node embeddings.
            keys: ``(B, K, A, d)`` agent key vectors (cached, see :meth:`agent_keys`).
            allowed: ``(B, K, A)`` bool.
        """
        g = self.agent_pool(pool.mean(dim=2)) + enc.graph[:, None]  # (B, K, d)
        query = self.agent_query(g)
        score = torch.einsum("bkad,bkd->bka", keys, query) / math.sqrt(query.shape[-1])
        score = self.cfg.clip * torch.tanh(score)
        return score.masked_fill(~allowed, float("-inf"))

    # ------------------------------------------------------------------ node selection
    def node_logits(self, enc: Encoding, current: Tensor, length: Tensor, allowed: Tensor) -> Tensor:
        """Clipped node scores ``(B, K, N)`` of the selected agents, ``-inf`` where not ``allowed``.

        Args:
            current: ``(B, K)`` node each selected agent stands on.
            length: ``(B, K)`` distance each selected agent has travelled.
            allowed: ``(B, K, N)`` bool.
        """
        b, k = current.shape
        d = enc.nodes.shape[-1]
        heads = self.cfg.n_heads
        q = take_rows(enc.queries, current) + length[..., None] * self.node_query.weight[:, d]  # W_q [c_a; r_a]
        q = q.view(b, k, heads, d // heads).transpose(1, 2)  # (B, heads, K, dk)
        mask = allowed[:, None]  # (B, 1, K, N)
        glimpse = F.scaled_dot_product_attention(q, enc.keys, enc.values, attn_mask=mask)
        glimpse = glimpse.transpose(1, 2).reshape(b, k, d)  # (B, K, d); W^xi is in enc.targets
        score = torch.bmm(glimpse, enc.targets.transpose(1, 2)) / math.sqrt(d)
        score = self.cfg.clip * torch.tanh(score)
        return score.masked_fill(~allowed, float("-inf"))


#: the decoder functions CAMO's decoding loop calls once per step (the encoder runs once per batch)
STEP_FUNCTIONS = ("agent_logits", "node_logits", "agent_keys")


def compile_decoder(model: CAMOModel) -> CAMOModel:
    """``model`` with its per-step decoder functions compiled by ``torch.compile`` (dynamic shapes: the
    node and rollout counts change between batches). On this project's CPU: 1.11x per training step and
    1.07x in inference, gradients within 1e-6 (relative L2) of eager and the same routes
    (``results/camo/step_profile.md``); the first steps pay the compilation (tens of seconds)."""
    if not isinstance(model, CAMOModel):
        raise ValueError(f"compile_decoder compiles CAMO's sequential decoder; got a {type(model).__name__}")
    for name in STEP_FUNCTIONS:
        setattr(model, name, torch.compile(getattr(model, name), dynamic=True))
    return model
