"""What both decoders (CAMO's collaborative one, MO-PARCO's parallel one) share: the decoded
:class:`Rollout`, greedy or inverse-CDF sampled choices, forced (teacher) choices, log-probabilities,
and route sets from action sequences."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

__all__ = [
    "Rollout",
    "select_actions",
    "check_decoding_inputs",
    "forced_choice",
    "check_forced",
    "log_prob_of",
    "routes_from_actions",
]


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


def select_actions(logits: Tensor, uniform: Tensor | None) -> Tensor:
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


def rollout_count(first_nodes: Tensor | None, uniforms: Tensor | None, forced: Tensor | None) -> int:
    """K, the rollouts per encoded row of both decoders: one per forced first node ``first_nodes: (B, K)``;
    without them, free rollouts: as many as ``uniforms: (B, K, ...)`` (sampling) or ``forced: (B, K, ...)``
    (teacher forcing) hold, one when greedy."""
    if first_nodes is not None:
        return first_nodes.shape[1]
    for t in (uniforms, forced):
        if t is not None:
            return t.shape[1]
    return 1


def check_decoding_inputs(
    b: int,
    k: int,
    a: int,
    n_nodes: int,
    draws: int,
    uniforms: Tensor | None,
    forced: Tensor | None,
    forced_tail: tuple[int, ...],
) -> None:
    """Refuse ``uniforms`` other than ``(B, K, T >= n + A, draws)`` and ``forced`` other than
    ``(B, K, T, *forced_tail)``: both decoders' inputs."""
    steps = n_nodes - 1 + a
    if uniforms is not None and (
        uniforms.shape[:2] != (b, k) or uniforms.shape[2] < steps or uniforms.shape[3:] != (draws,)
    ):
        raise ValueError(f"uniforms must be (B={b}, K={k}, T >= n + A = {steps}, {draws}), got {tuple(uniforms.shape)}")
    if forced is not None and (
        forced.dim() != 3 + len(forced_tail) or forced.shape[:2] != (b, k) or tuple(forced.shape[3:]) != forced_tail
    ):
        tail = ", ".join(str(v) for v in forced_tail)
        raise ValueError(f"forced must be (B={b}, K={k}, T, {tail}), got {tuple(forced.shape)}")


def forced_choice(forced: Tensor, t: int, allowed: Tensor) -> Tensor:
    """``forced[:, :, t]`` of ``forced: (B, K, T, ...)``, checked against ``allowed: (B, K, ..., M)``."""
    if t >= forced.shape[2]:
        raise ValueError(f"forced actions end after {forced.shape[2]} steps, but some rollouts are not done")
    choice = forced[:, :, t]
    check_forced(choice, allowed, t)
    return choice


def check_forced(choice: Tensor, allowed: Tensor, t: int) -> None:
    """An error naming the step and the rollout when a forced ``choice: (B, K, ...)`` is not ``allowed: (B, K, ..., M)``."""
    legal = allowed.gather(-1, choice[..., None])[..., 0]
    if not bool(legal.all()):
        bad = tuple((~legal).nonzero()[0].tolist())
        raise ValueError(f"forced node {int(choice[bad])} at step {t} of rollout {bad} is illegal")


def log_prob_of(logits: Tensor, choice: Tensor) -> Tensor:
    """``log softmax(logits)[choice]`` over the last axis; ``choice`` has ``logits``' shape without it."""
    return torch.log_softmax(logits, dim=-1).gather(-1, choice[..., None])[..., 0]


def routes_from_actions(agents: np.ndarray, nodes: np.ndarray, n_agents: int) -> list[list[int]]:
    """Route set of one rollout from its ``(T,)`` agent and node actions (node 0 adds nothing)."""
    routes: list[list[int]] = [[] for _ in range(n_agents)]
    for a, v in zip(agents.tolist(), nodes.tolist()):
        if v > 0:
            routes[a].append(v)
    return routes
