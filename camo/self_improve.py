"""Self-improvement training (beyond the paper): cross-entropy on pseudo-labels that the model and the
project's local search make together, relabelled every epoch by the current model.

After Luo et al., "Self-Improved Learning for Scalable Neural Combinatorial Optimization" (2024),
and LEHD's supervised training on near-optimal labels (NeurIPS 2023), made preference-conditioned
and multi-agent: at the start of epoch ``e`` the model of that moment labels ``labels_per_epoch``
fresh instances (:mod:`camo.pseudo_labels`); each step of the epoch then takes one stored chunk of
the last ``label_rounds`` epochs and minimises the negative log-likelihood of its labels under the
chunk's preferences, as the decoder's action sequence (:mod:`camo.teacher`: the labelling sample's
agents, directions and order of moves where the local search kept them), per node:

    loss = -(1 / (b n)) sum_i log p_theta(actions_i | instance_i, lam_i)  [+ rl_weight x REINFORCE]

Which chunk a step takes comes from ``(seed, epoch, step)``, so a resumed run continues bit for bit;
the labels themselves are on disk, written before the epoch's first step.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from solvers.encoding import decode

from .checkpoint import save_checkpoint
from .config import TrainConfig
from .pseudo_labels import LABEL_STREAM, ChunkJob, LabelStore, label_chunk, make_chunk
from .reinforce import BACKWARD_RANGE, optimizer_step, reinforce_backward, seeded_generator, world
from .teacher import check_route_set, pad_actions
from .tchebycheff import tchebycheff

__all__ = ["LabelMap", "label_chunks", "ensure_labels", "self_improve_step", "store_for"]

#: ``label_map(fn, jobs)`` runs ``fn`` on every job (any order) and yields the results: a process
#: pool's or Ray's map (``experiments``' backends); ``None`` labels in this process
LabelMap = Callable[[Callable[[ChunkJob], float], Iterable[ChunkJob]], Iterator[float]]


def label_chunks(cfg: TrainConfig) -> int:
    """Chunks (batches) labelled per epoch."""
    return -(-cfg.labels_per_epoch // cfg.batch_size)


def ensure_labels(
    store: LabelStore,
    model: torch.nn.Module,
    model_state: Callable[[], dict],
    cfg: TrainConfig,
    epoch: int,
    *,
    label_map: LabelMap | None = None,
    progress: bool = True,
) -> float:
    """Write every missing chunk of ``epoch`` (labelled by ``model`` as it is now); returns the CPU
    seconds the workers of ``label_map`` spent (0 in this process: its own CPU time counts them)."""
    missing = store.missing(epoch, label_chunks(cfg))
    worker_s = 0.0
    if not missing:
        return worker_s
    bar = tqdm(total=len(missing), disable=not progress, unit="chunk", desc=f"labels epoch {epoch}", leave=False)
    if label_map is None:
        for chunk in missing:
            store.write(epoch, chunk, make_chunk(model, cfg, epoch, chunk))
            bar.update(1)
    else:  # workers read the labelling weights from the store
        save_checkpoint(store.model_path(epoch), model_state())
        jobs = [ChunkJob(str(store.root), str(store.model_path(epoch)), cfg.to_dict(), epoch, c) for c in missing]
        for seconds in label_map(label_chunk, jobs):
            worker_s += seconds
            bar.update(1)
    bar.close()
    model.train()
    return worker_s


def _pick_chunk(cfg: TrainConfig, epoch: int, step: int) -> tuple[int, int]:
    first = max(0, epoch - cfg.label_rounds + 1)
    count = label_chunks(cfg)
    g = seeded_generator(cfg.seed, LABEL_STREAM, epoch, step, 2)
    index = int(torch.randint((epoch + 1 - first) * count, (1,), generator=g))
    return first + index // count, index % count


def _forced_batch(core: torch.nn.Module, data: dict, rows: np.ndarray, device: torch.device):
    """The rows' coordinates, distances, preferences, forced actions ``(b, 1, T, W)`` and first nodes ``(b, 1)``."""
    n, a = int(data["n"]), int(data["n_agents"])
    coords = torch.as_tensor(data["coords"][rows], device=device)
    dist = (coords[:, :, None] - coords[:, None]).norm(dim=-1)
    taught = []
    for i in rows:
        routes = decode(data["routes"][i], n, a)
        check_route_set(routes, n)
        taught.append(core.teacher_actions(routes, data["visit_step"][i], data["home_step"][i]))
    forced = torch.as_tensor(pad_actions([seq for _, seq in taught], n + a), device=device)[:, None]
    first = torch.tensor([[f] for f, _ in taught], device=device)
    lam = torch.as_tensor(data["preference"][rows], device=device)
    return coords, dist, lam, forced, first, n, a


def self_improve_step(
    model: torch.nn.Module,
    core: torch.nn.Module,
    optimizer: torch.optim.Optimizer,
    cfg: TrainConfig,
    epoch: int,
    step: int,
    device: torch.device,
    store: LabelStore,
) -> tuple[float, float]:
    """One cross-entropy step on a stored chunk (plus ``rl_weight`` x REINFORCE); returns ``(loss,
    label gain)``: the loss of this process's rows and the chunk's mean Tchebycheff gain of the label
    over the labelling model's best sample (in %)."""
    rank, size = world()
    data = store.read(*_pick_chunk(cfg, epoch, step))
    rows = np.arange(rank, len(data["coords"]), size)
    coords, dist, lam, forced, first, n, a = _forced_batch(core, data, rows, device)
    amp = cfg.autocast(device)
    optimizer.zero_grad(set_to_none=True)
    sync = model.no_sync() if cfg.rl_weight > 0 and hasattr(model, "no_sync") else contextlib.nullcontext()
    with sync:
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=amp):
            enc = model(coords, lam)
            out = core.rollout(enc, coords, dist, torch.arange(len(rows), device=device), a, first, forced=forced)
        loss = -out.log_prob.float().sum() / (len(rows) * n)
        with torch.profiler.record_function(BACKWARD_RANGE):
            loss.backward()
    if cfg.rl_weight > 0:
        reinforce_backward(model, core, cfg, epoch, step, device, weight=cfg.rl_weight)
    optimizer_step(core, optimizer, cfg)
    lam_all = torch.as_tensor(data["preference"], dtype=torch.float64)
    model_g = tchebycheff(torch.as_tensor(data["model_obj"]), lam_all)
    label_g = tchebycheff(torch.as_tensor(data["label_obj"]), lam_all)
    return float(loss.detach()), float(100 * (model_g / label_g - 1).mean())


def store_for(out_dir: str | os.PathLike) -> LabelStore:
    """The label store of a run folder (``labels/`` in it)."""
    return LabelStore(Path(out_dir) / "labels")
