"""One REINFORCE step of Algorithm 1: the batch's sizes, preference and instances, sampling, the
Tchebycheff reward, the shared K-start baseline and the loss, back-propagated in memory-bounded chunks.

Per step: one node count ``n ~ U{n_min..n_max}``, one agent count ``A ~ U{agents_min..agents_max}``
and one preference ``lam ~ U[0, 1]^2`` (or the config's fixed ``preference``) for the whole batch
(normalised to sum 1 before it reaches the model and the reward); ``batch_size`` uniform instances; ``K`` sampled rollouts per instance, agent
0's first node forced to K different nodes (all n when ``starts = 0``). Reward ``R = -g_tc`` with
``g_tc = max_j lam_j f_j`` (ideal point z* = 0): maximising R minimises the Tchebycheff value. The
baseline is the mean R of an instance's K rollouts; loss ``-mean((R - R_b) * log p)``. With
``first="sample"`` the K rollouts of an instance all leave the depot free (none forced; one encoding),
and with ``first="rotate"`` (one agent, the calibration's control against POMO) the K = n + 1 rollouts
of an instance are one free rollout from each node made the depot (:func:`depot_rotations`).
With ``symmetries = L > 1`` (Sym-NCO) every instance is also decoded under the first L dihedral transforms
of its coordinates (the distances, and so the objectives' meaning, do not change), K rollouts per view with
their own uniforms, and the baseline is the mean over the instance's L x K rollouts.
Memory: a batch of more than ``max_rollouts`` rollouts is decoded and back-propagated in chunks of
instances whose gradients add up to the whole batch's, and since every sampled action is drawn from
its own uniform (inverse CDF), the chunking does not change what is sampled.

Randomness: every step draws from generators seeded by ``(seed, epoch, step)`` (sizes, preference)
and ``(seed, epoch, step, rank)`` (instances, actions), so a resumed run continues bit for bit and
DDP ranks share sizes but not instances. The model is CAMO or MO-PARCO: anything with ``encode``
(its forward), ``rollout`` and ``draws_per_step``.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
import torch
import torch.distributed as dist

from .config import TrainConfig
from .inference import dihedral
from .tchebycheff import tchebycheff

__all__ = [
    "BACKWARD_RANGE",
    "Batch",
    "depot_rotations",
    "sample_batch",
    "seeded_generator",
    "reinforce_backward",
    "train_step",
    "optimizer_step",
    "world",
]

#: profiler range around backward and the optimizer step (the bench reports its share)
BACKWARD_RANGE = "camo.backward_and_step"


def seeded_generator(*key: int) -> torch.Generator:
    """A torch generator seeded by the integer tuple ``key`` (through numpy's SeedSequence)."""
    seed = int(np.random.SeedSequence(list(key)).generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
    return torch.Generator().manual_seed(seed)


def world() -> tuple[int, int]:
    """``(rank, world size)`` of this process (``(0, 1)`` without torch.distributed)."""
    if dist.is_available() and dist.is_initialized():
        return dist.get_rank(), dist.get_world_size()
    return 0, 1


@dataclass
class Batch:
    """One step's data on this process: ``b`` instances of ``n`` nodes and ``n_agents`` agents."""

    coords: torch.Tensor  # (b, n+1, 2)
    dists: torch.Tensor  # (b, n+1, n+1)
    preference: torch.Tensor  # (2,), sums to 1
    first: torch.Tensor | None  # (b, K) forced first nodes of agent 0; None: first="sample" or "rotate"
    uniforms: torch.Tensor  # (b, L x K, n + A, draws per step): view l's rollouts are columns l K .. (l + 1) K - 1
    n_agents: int
    rule: str = "depot"  # TrainConfig.first
    symmetries: int = 1  # TrainConfig.symmetries, L


def depot_rotations(coords: torch.Tensor, dists: torch.Tensor | None = None):
    """Each node made the depot once: ``coords: (b, N, 2)`` -> ``(b, N, N, 2)`` (row r: node r first, the
    others in their order), and ``dists: (b, N, N)`` -> ``(b, N, N, N)`` likewise (None: not given)."""
    n_nodes = coords.shape[1]
    idx = torch.arange(n_nodes, device=coords.device)
    order = torch.stack([torch.cat([idx[r : r + 1], idx[:r], idx[r + 1 :]]) for r in range(n_nodes)])  # (N, N)
    rotated = coords[:, order]
    if dists is None:
        return rotated, None
    return rotated, dists[:, order[:, :, None], order[:, None, :]]


def sample_batch(cfg: TrainConfig, epoch: int, step: int, draws_per_step, device: torch.device) -> Batch:
    """The batch of (epoch, step) for this rank; ``draws_per_step(n_agents)`` uniforms per decoding step."""
    rank, size = world()
    n_min, n_max, starts = cfg.stage(epoch)
    shared = seeded_generator(cfg.seed, epoch, step)
    n = int(torch.randint(n_min, n_max + 1, (1,), generator=shared))
    n_agents = int(torch.randint(cfg.agents_min, cfg.agents_max + 1, (1,), generator=shared))
    lam = torch.rand(2, generator=shared)  # drawn even when fixed, so that the streams after it stay the same
    lam = lam / lam.sum() if lam.sum() > 0 else torch.full((2,), 0.5)
    if cfg.preference is not None:
        lam = torch.tensor(cfg.preference, dtype=lam.dtype)
    own = seeded_generator(cfg.seed, epoch, step, rank)
    b = max(1, cfg.batch_size // size)
    coords = torch.rand(b, n + 1, 2, generator=own)
    k = n if starts == 0 or starts >= n else starts
    if cfg.first == "rotate":
        k, first = n + 1, None
    elif cfg.first == "sample":
        first = None
    elif k == n:
        first = torch.arange(1, n + 1)[None].expand(b, n)
    else:
        first = torch.rand(b, n, generator=own).argsort(dim=1)[:, :k] + 1
    uniforms = torch.rand(
        b, cfg.symmetries * k, n + n_agents, draws_per_step(n_agents), generator=own
    )  # every sampled action's draw
    dists = (coords[:, :, None] - coords[:, None]).norm(dim=-1)
    coords, dists, lam, uniforms = (t.to(device) for t in (coords, dists, lam, uniforms))
    first = None if first is None else first.to(device)
    return Batch(coords, dists, lam, first, uniforms, n_agents, cfg.first, cfg.symmetries)


def _rollouts(model, core, batch: Batch, rows: slice, device: torch.device):
    """``(objectives (size, K, 2), log_prob (size, K))`` of the batch's instances ``rows``, sampled."""
    size = rows.stop - rows.start
    lam = batch.preference
    if batch.rule != "rotate":  # "depot": K forced first targets; "sample": K free rollouts (first None)
        views = batch.symmetries
        coords, dists, uniforms = batch.coords[rows], batch.dists[rows], batch.uniforms[rows]
        first = None if batch.first is None else batch.first[rows]
        if views > 1:  # (size, L, ...) flattened instance-major: row i L + l is instance i's view l
            coords = dihedral(coords)[:views].transpose(0, 1).reshape(size * views, *coords.shape[1:])
            dists = dists.repeat_interleave(views, dim=0)
            first = None if first is None else first.repeat_interleave(views, dim=0)
            uniforms = uniforms.reshape(size * views, -1, *uniforms.shape[2:])
        enc = model(coords, lam.expand(size * views, 2))
        out = core.rollout(
            enc, coords, dists, torch.arange(size * views, device=device), batch.n_agents, first, uniforms=uniforms
        )
        return out.objectives.reshape(size, -1, 2), out.log_prob.reshape(size, -1)
    k = batch.uniforms.shape[1]
    uniforms = batch.uniforms[rows].reshape(size * k, 1, *batch.uniforms.shape[2:])
    coords, dists = depot_rotations(batch.coords[rows], batch.dists[rows])  # (size, K = N, N, 2), (size, K, N, N)
    n_nodes = coords.shape[2]
    coords, dists = coords.reshape(size * k, n_nodes, 2), dists.reshape(size * k, n_nodes, n_nodes)
    enc = model(coords, lam.expand(size * k, 2))
    out = core.rollout(
        enc, coords, dists, torch.arange(size * k, device=device), batch.n_agents, None, uniforms=uniforms
    )
    return out.objectives.view(size, k, -1), out.log_prob.view(size, k)


def reinforce_backward(
    model: torch.nn.Module,
    core: torch.nn.Module,
    cfg: TrainConfig,
    epoch: int,
    step: int,
    device: torch.device,
    weight: float = 1.0,
) -> tuple[float, float]:
    """Back-propagate ``weight`` x the REINFORCE loss of step (epoch, step) into the gradients (no
    zeroing, no optimiser step); returns ``(loss, mean reward)`` of this process's batch.

    ``model`` is ``core`` or its DistributedDataParallel wrapper (whose forward is ``encode``).
    """
    batch = sample_batch(cfg, epoch, step, core.draws_per_step, device)
    lam = batch.preference
    b, k = batch.uniforms.shape[:2]
    amp = cfg.autocast(device)
    chunk = max(1, cfg.max_rollouts // k)  # instances per backward pass
    loss_sum = reward_sum = 0.0
    for lo in range(0, b, chunk):
        rows = slice(lo, min(b, lo + chunk))
        last = rows.stop == b
        sync = contextlib.nullcontext() if last or not hasattr(model, "no_sync") else model.no_sync()
        with sync:
            with torch.autocast(device.type, dtype=torch.bfloat16, enabled=amp):
                objectives, log_prob = _rollouts(model, core, batch, rows, device)
            reward = -tchebycheff(objectives.float(), lam)  # (size, K), z* = 0
            advantage = reward - reward.mean(dim=1, keepdim=True)
            loss = -(advantage.detach() * log_prob.float()).sum() / (b * k)  # this chunk's share of the mean
            with torch.profiler.record_function(BACKWARD_RANGE):
                (weight * loss).backward()
        loss_sum += float(loss.detach())
        reward_sum += float(reward.sum())
    return loss_sum, reward_sum / (b * k)


def train_step(
    model: torch.nn.Module,
    core: torch.nn.Module,
    optimizer: torch.optim.Optimizer,
    cfg: TrainConfig,
    epoch: int,
    step: int,
    device: torch.device,
) -> tuple[float, float]:
    """One REINFORCE step (:func:`reinforce_backward`, then the optimiser); returns ``(loss, mean reward)``."""
    optimizer.zero_grad(set_to_none=True)
    result = reinforce_backward(model, core, cfg, epoch, step, device)
    optimizer_step(core, optimizer, cfg)
    return result


def optimizer_step(core: torch.nn.Module, optimizer: torch.optim.Optimizer, cfg: TrainConfig) -> None:
    """The optimiser's step on the accumulated gradients, their global norm clipped to ``cfg.grad_clip`` first
    (when it is > 0); every training loop steps through here."""
    with torch.profiler.record_function(BACKWARD_RANGE):
        if cfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(core.parameters(), cfg.grad_clip)
        optimizer.step()
