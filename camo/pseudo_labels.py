"""Pseudo-labels for self-improvement training: the model's best of K samples, improved by the MTSP
local search, stored in chunks that are seeded, atomic and resumable.

A chunk is one training batch: ``batch_size`` uniform instances of one size ``n ~ U{n_min..n_max}``
and agent count ``A ~ U{agents_min..agents_max}`` (the curriculum stage's ranges), each with its own
preference ``lam ~ U[0, 1]^2`` (normalised to sum 1). Each instance is labelled by

1. ``label_samples`` sampled rollouts and as many greedy ones of the labelling model (agent 0's
   first node forced to ``label_samples`` distinct random nodes, POMO style), and the candidate of
   the smallest Tchebycheff value ``max_j lam_j f_j`` (z* = 0, CAMO's reward) kept;
2. the project's MTSP local search (:func:`solvers.local_search.improve`, the MOEAs' numba kernels)
   on the same Tchebycheff scalarisation, at most ``label_ls_steps`` improving moves.

Everything random comes from ``(seed, epoch, chunk)``, so a chunk is the same whoever computes it
(in process, a local pool or Ray: :func:`label_chunk` is a plain picklable function of its
:class:`ChunkJob`). A chunk is written atomically and never recomputed once it exists: an
interrupted labelling resumes with the missing chunks. Each chunk records its CPU seconds (sampling
and local search apart), the cost of a label.
"""

from __future__ import annotations

import os
import time
import zipfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from momtsp_env.atomic import atomic_write
from solvers.encoding import encode
from solvers.local_search import fresh_origin, improve, routes_state

from .config import TrainConfig
from .reinforce import seeded_generator
from .decoding import routes_from_actions
from .tchebycheff import tchebycheff

__all__ = ["ChunkJob", "LabelStore", "label_chunk", "chunk_sizes", "make_chunk", "sample_times", "LABEL_STREAM"]

#: first key of the labels' random streams (apart from the REINFORCE steps' (seed, epoch, step))
LABEL_STREAM = 7_771


def chunk_sizes(cfg: TrainConfig, epoch: int, chunk: int) -> tuple[int, int]:
    """``(n, n_agents)`` of chunk ``chunk`` of ``epoch``."""
    n_min, n_max, _ = cfg.stage(epoch)
    g = seeded_generator(cfg.seed, LABEL_STREAM, epoch, chunk)
    n = int(torch.randint(n_min, n_max + 1, (1,), generator=g))
    a = int(torch.randint(cfg.agents_min, cfg.agents_max + 1, (1,), generator=g))
    return n, a


@dataclass(frozen=True)
class ChunkJob:
    """Label chunk ``chunk`` of ``epoch`` with the model at ``model_path`` into ``store``."""

    store: str
    model_path: str
    train_config: dict
    epoch: int
    chunk: int


class LabelStore:
    """Chunks of labels under ``root``: ``e{epoch:04d}/c{chunk:05d}.npz``, plus each epoch's labelling
    model ``e{epoch:04d}/model.pt`` (the weights every worker labels with)."""

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)

    def path(self, epoch: int, chunk: int) -> Path:
        return self.root / f"e{epoch:04d}" / f"c{chunk:05d}.npz"

    def model_path(self, epoch: int) -> Path:
        return self.root / f"e{epoch:04d}" / "model.pt"

    def missing(self, epoch: int, chunks: int) -> list[int]:
        return [c for c in range(chunks) if not self.path(epoch, c).is_file()]

    def write(self, epoch: int, chunk: int, arrays: dict) -> Path:
        return atomic_write(self.path(epoch, chunk), lambda f: np.savez(f, **arrays))

    def read(self, epoch: int, chunk: int) -> dict:
        path = self.path(epoch, chunk)
        try:
            with np.load(path) as data:
                return {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
            raise ValueError(
                f"label chunk {path} is unreadable ({type(exc).__name__}: {exc}); delete it to relabel"
            ) from exc

    def prune(self, keep_from: int) -> None:
        """Delete the chunks of every epoch before ``keep_from`` (no step will read them again)."""
        for folder in sorted(self.root.glob("e[0-9][0-9][0-9][0-9]")):
            if int(folder.name[1:]) < keep_from:
                for path in folder.iterdir():
                    path.unlink()
                folder.rmdir()

    def seconds(self, epoch: int) -> dict[str, float]:
        """Summed ``sample_s`` and ``ls_s`` and the label count of the epoch's chunks."""
        total = {"sample_s": 0.0, "ls_s": 0.0, "labels": 0}
        for path in sorted((self.root / f"e{epoch:04d}").glob("c*.npz")):
            with np.load(path) as data:
                total["sample_s"] += float(data["sample_s"])
                total["ls_s"] += float(data["ls_s"])
                total["labels"] += int(data["coords"].shape[0])
        return total


@lru_cache(maxsize=2)
def _labeller(path: str, stamp: float):
    from .checkpoint import load_model

    return load_model(path)


def label_chunk(job: ChunkJob) -> float:
    """Compute and store one chunk (nothing if it exists); returns its seconds."""
    store = LabelStore(job.store)
    if store.path(job.epoch, job.chunk).is_file():
        return 0.0
    model = _labeller(job.model_path, Path(job.model_path).stat().st_mtime)
    arrays = make_chunk(model, TrainConfig.from_dict(job.train_config), job.epoch, job.chunk)
    store.write(job.epoch, job.chunk, arrays)
    return float(arrays["sample_s"] + arrays["ls_s"])


@torch.no_grad()
def make_chunk(model: torch.nn.Module, cfg: TrainConfig, epoch: int, chunk: int) -> dict:
    """The arrays of one chunk: ``coords (b, n+1, 2)`` float32, ``preference (b, 2)``, ``routes (b, n+A-1)``
    (the labels' delimiter encodings, :mod:`solvers.encoding`), ``label_obj`` / ``model_obj (b, 2)``
    (the label's objectives and the best sample's), ``visit_step (b, n+1)`` / ``home_step (b, A)`` (when
    the best sample visited each node and sent each agent home: :func:`sample_times`), ``n``,
    ``n_agents``, ``sample_s``, ``ls_s``."""
    n, a = chunk_sizes(cfg, epoch, chunk)
    g = seeded_generator(cfg.seed, LABEL_STREAM, epoch, chunk, 1)
    b = cfg.batch_size
    coords = torch.rand(b, n + 1, 2, generator=g)
    lam = torch.rand(b, 2, generator=g) + 1e-6
    lam = lam / lam.sum(dim=1, keepdim=True)
    k = min(cfg.label_samples, n)
    first = torch.rand(b, n, generator=g).argsort(dim=1)[:, :k] + 1
    uniforms = torch.rand(b, k, n + a, model.draws_per_step(a), generator=g)
    ls_seeds = torch.randint(0, 2**31 - 1, (b,), generator=g).numpy()
    dist = (coords[:, :, None] - coords[:, None]).norm(dim=-1)
    start = time.process_time()
    model.eval()
    enc = model.encode(coords, lam)
    rows = torch.arange(b)
    candidates = [
        model.rollout(enc, coords, dist, rows, a, first, uniforms=uniforms),
        model.rollout(enc, coords, dist, rows, a, first),
    ]
    obj = torch.cat([c.objectives for c in candidates], dim=1).double()  # (b, 2k, 2)
    width = max(c.agents.shape[-1] for c in candidates)  # parallel rollouts differ in length
    agents = torch.cat([F.pad(c.agents, (0, width - c.agents.shape[-1])) for c in candidates], dim=1)
    nodes = torch.cat([F.pad(c.nodes, (0, width - c.nodes.shape[-1])) for c in candidates], dim=1)
    pick = tchebycheff(obj, lam[:, None].double()).argmin(dim=1)
    model_obj = obj[rows, pick].numpy()
    chosen = [(agents[i, pick[i]].numpy(), nodes[i, pick[i]].numpy()) for i in range(b)]
    X = np.stack([encode(routes_from_actions(ag, nd, a), n) for ag, nd in chosen])
    times = [sample_times(ag, nd, n, a) for ag, nd in chosen]
    sample_s = time.process_time() - start
    start = time.process_time()
    dist64 = dist.double().numpy()
    lam64 = lam.double().numpy()
    Y = np.stack(
        [
            improve(
                X[i : i + 1],
                dist64[i],
                lam64[i : i + 1],
                seeds=ls_seeds[i : i + 1],
                scalarization="tchebycheff",
                max_steps=cfg.label_ls_steps,
                neighbors=cfg.label_ls_neighbors,
            )[0]
            for i in range(b)
        ]
    )
    ls_s = time.process_time() - start
    label_obj = np.stack([_objectives(Y[i], dist64[i], n, a) for i in range(b)])
    return {
        "coords": coords.numpy(),
        "preference": lam.numpy(),
        "routes": Y.astype(np.int16),
        "label_obj": label_obj,
        "model_obj": model_obj,
        "n": np.int64(n),
        "n_agents": np.int64(a),
        "visit_step": np.stack([t[0] for t in times]),
        "home_step": np.stack([t[1] for t in times]),
        "sample_s": np.float64(sample_s),
        "ls_s": np.float64(ls_s),
    }


def sample_times(agents: np.ndarray, nodes: np.ndarray, n: int, a: int) -> tuple[np.ndarray, np.ndarray]:
    """When a decoded rollout ``(T,)`` agents / nodes did what: the step each node was visited at,
    ``(n+1,)`` int32 (entry 0 unused), and the step each agent went home at, ``(A,)`` (the step after
    the last visit for agents the game sent home; the dummy steps after it do not count)."""
    visit = np.zeros(n + 1, dtype=np.int32)
    steps = np.flatnonzero(nodes > 0)
    visit[nodes[steps]] = steps
    end = int(steps.max()) + 1 if len(steps) else 0
    home = np.full(a, end, dtype=np.int32)
    for t in range(end):
        if nodes[t] == 0 and home[agents[t]] == end:
            home[agents[t]] = t
    return visit, home


def _objectives(x: np.ndarray, dist: np.ndarray, n: int, a: int) -> np.ndarray:
    """(total length, makespan) of the delimiter encoding ``x``."""
    _, _, L, *_ = routes_state(np.asarray(x, dtype=np.int64), dist, n, a, *fresh_origin(a)[:2])
    return np.array([L.sum(), L.max()])
