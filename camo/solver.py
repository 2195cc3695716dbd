"""CAMO behind the project's solver interface: ``get_solver("camo")`` and ``get_solver("camo-ia")``."""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from momtsp_env import Instance, Residual, uniform_preferences
from solvers.base import Callback, ParetoSet, Solver, pareto_set

from .anytime import anytime_decode, start_rounds
from .checkpoint import load_model
from .device import torch_device
from .inference import KEEP_MODES, decode_instances, decode_situation

__all__ = [
    "DEFAULT_CHECKPOINT",
    "MOPARCO_CHECKPOINT",
    "CAMOSolverConfig",
    "CAMOIAConfig",
    "MOPARCOSolverConfig",
    "MOPARCOIAConfig",
    "CAMOSolver",
]

#: the best shipped checkpoint (see camo/checkpoints/MODEL_CARD.md)
DEFAULT_CHECKPOINT = Path(__file__).parent / "checkpoints" / "camo.pt"
#: the shipped MO-PARCO checkpoint (see camo/checkpoints/mo-parco.md)
MOPARCO_CHECKPOINT = Path(__file__).parent / "checkpoints" / "mo-parco.pt"


@dataclass(frozen=True)
class CAMOSolverConfig:
    """Inference settings of CAMO. The paper states neither the preferences nor the starts; 101 uniform
    preferences and K = n POMO starts are the PMOCO line of work's test settings (see
    :mod:`camo.inference`)."""

    RANGES: ClassVar[dict] = {
        "n_preferences": (1, None),
        "starts": (0, None),
        "max_rollouts": (1, None),
        "threads": (0, None),
        "keep": KEEP_MODES,
        "time_limit": (1e-6, None),
    }
    POLICY: ClassVar[str] = "camo"
    """the model a checkpoint must hold (:data:`camo.checkpoint.POLICIES`)"""
    LATER_FIELDS: ClassVar[dict] = {"time_limit": None}
    """fields added after results were cached, at the value that decodes as before (left out of cache keys there)"""

    checkpoint: str = str(DEFAULT_CHECKPOINT)
    """path of a CAMO checkpoint (default: the shipped one)."""
    n_preferences: int = 101
    """preferences (i/(P-1), 1 - i/(P-1)), i = 0..P-1."""
    starts: int = 0
    """K, greedy rollouts per preference: 0 = n (POMO); 1 = one free greedy rollout."""
    augment: bool = False
    """decode the 8 dihedral transforms of the unit square too (CAMO-IA)."""
    keep: str = "best"
    """"best": per preference the best Tchebycheff value over augmentations x starts; "union": all
    non-dominated candidates; "best_view": the paper's IA, the one augmentation whose front has the best HV."""
    max_rollouts: int = 2048
    """rollouts decoded at once (see :func:`camo.inference.decode_instances`)."""
    device: str = "cpu"
    bf16: bool = False
    """bfloat16 autocast of the network (faster on CPUs with AMX or AVX512-BF16 and on GPUs; its HV against
    float32 is not measured in the shipped tables, which decode in float32); objectives still come from replay."""
    threads: int = 0
    """torch CPU threads (0 = torch's default)."""
    progress: bool = False
    """a tqdm bar over the (preference x augmentation) rows decoded"""
    time_limit: float | None = None
    """wall-clock seconds per solve: decode as many preferences (coarse to fine) and starts (1, 8, then
    ``starts``) as fit (:mod:`camo.anytime`); None = all ``n_preferences`` with ``starts`` each."""

    def __post_init__(self) -> None:
        from solvers.config import check_config

        check_config(self)
        if self.time_limit is not None and self.keep != "best":
            raise ValueError(
                f"time_limit keeps each preference's best solution over its rounds: keep must be "
                f"'best', got {self.keep!r}"
            )
        torch_device(self.device)  # a ValueError naming the value for an unknown or unseen device


@dataclass(frozen=True)
class CAMOIAConfig(CAMOSolverConfig):
    """CAMO-IA: CAMO with the 8-fold instance augmentation."""

    augment: bool = True


@dataclass(frozen=True)
class MOPARCOSolverConfig(CAMOSolverConfig):
    """MO-PARCO with CAMO's inference settings (the decoding is the model's own: parallel moves)."""

    POLICY: ClassVar[str] = "mo-parco"
    checkpoint: str = str(MOPARCO_CHECKPOINT)


@dataclass(frozen=True)
class MOPARCOIAConfig(MOPARCOSolverConfig):
    """MO-PARCO with the 8-fold instance augmentation."""

    augment: bool = True


@lru_cache(maxsize=4)
def _cached_model(path: str, stamp: float, device: str, policy: str):
    return load_model(path, policy=policy).to(device)


def _model(path: str, device: str, policy: str):
    """The ``policy`` model at ``path``, loaded once per file version (modification time) and device."""
    stamp = Path(path).stat().st_mtime if Path(path).is_file() else 0.0
    return _cached_model(path, stamp, device, policy)


class CAMOSolver(Solver):
    """Greedy decoding of a fixed preference set by the checkpoint's policy (CAMO or MO-PARCO);
    deterministic (``seed`` is not used)."""

    name = "camo"

    def prepare(self) -> None:
        """Load the checkpoint (once per file version and device) before a timed solve."""
        cfg = self.config
        self._prepare_threads()
        _model(cfg.checkpoint, cfg.device, cfg.POLICY)

    def solve_residual(self, problem: Residual, *, seed: int = 0, callback: Callback | None = None):
        """A fresh plan: :meth:`solve_many`'s decoding; a re-plan: the decoder starts from the situation
        (:func:`camo.inference.decode_situation`, no retraining). With ``time_limit``: what fits in it
        (:func:`camo.anytime.anytime_decode`)."""
        cfg = self.config
        start = time.perf_counter()
        self._prepare_threads()
        left = problem.n
        starts = left if cfg.starts == 0 else min(cfg.starts, left)
        prefs = uniform_preferences(cfg.n_preferences)
        stats: dict = {"starts": starts}
        views = 8 if cfg.augment else 1
        rounds = len(start_rounds(starts)) if cfg.time_limit is not None else 1
        with tqdm(
            total=rounds * len(prefs) * views,
            desc=f"{self.name} {problem.instance.name}".strip(),
            unit="row",
            disable=not cfg.progress,
            leave=False,
        ) as bar:
            if cfg.time_limit is None:
                routes = self.decode_problem(problem, prefs, starts, bar.update)
            else:
                _, routes, _, more = anytime_decode(
                    lambda p, k: self.decode_problem(problem, p, k, bar.update),
                    prefs,
                    starts,
                    cfg.time_limit,
                    problem.objectives,
                )
                stats.update(more)
        return routes, {"seconds": time.perf_counter() - start, "augment": cfg.augment, **stats}

    def decode_problem(self, problem: Residual, prefs: np.ndarray, starts: int, on_chunk=None) -> list[list[list[int]]]:
        """The kept route sets of ``problem`` (residual ids) under ``prefs: (P, 2)`` with ``starts`` each;
        ``on_chunk(rows)`` after each decoded chunk (a progress bar)."""
        cfg = self.config
        model = _model(cfg.checkpoint, cfg.device, cfg.POLICY)
        options = self._decode_options(on_chunk)
        if problem.situation.is_start:
            self._check_unit_square(problem.instance.coords, problem.instance.name)
            return decode_instances(model, [problem.instance], prefs, starts=starts, **options)[0]
        situation = problem.situation
        self._check_unit_square(np.vstack([situation.instance.coords, situation.point]), situation.instance.name)
        whole = decode_situation(model, situation, prefs, starts=starts, **options)
        return [problem.residual_routes(r) for r in whole]

    def decode(self, instance: Instance) -> list[list[list[int]]]:
        """The kept route sets of one instance (with ``keep="best"``: one per preference, in order)."""
        return self._decode_group([instance])[0]

    def _decode_group(self, instances: Sequence[Instance]) -> list[list[list[list[int]]]]:
        """:func:`camo.inference.decode_instances` with this config, for instances of one (n, n_agents)."""
        cfg = self.config
        self._prepare_threads()
        for inst in instances:
            self._check_unit_square(inst.coords, inst.name)
        n = instances[0].n
        starts = n if cfg.starts == 0 else min(cfg.starts, n)
        return decode_instances(
            _model(cfg.checkpoint, cfg.device, cfg.POLICY),
            instances,
            uniform_preferences(cfg.n_preferences),
            starts=starts,
            **self._decode_options(),
        )

    def _decode_options(self, on_chunk=None) -> dict:
        """The config's decoding options of :func:`camo.inference.decode_instances` / ``decode_situation``."""
        cfg = self.config
        return {
            "augment": cfg.augment,
            "keep": cfg.keep,
            "max_rollouts": cfg.max_rollouts,
            "device": cfg.device,
            "bf16": cfg.bf16,
            "on_chunk": on_chunk,
        }

    def _prepare_threads(self) -> None:
        if self.config.threads:
            torch.set_num_threads(self.config.threads)

    @staticmethod
    def _check_unit_square(coords, name: str) -> None:
        low, high = float(coords.min()), float(coords.max())
        if low < -0.01 or high > 1.01:
            warnings.warn(
                f"CAMO was trained on coordinates in the unit square; {name or 'an instance'} spans "
                f"[{low:.3g}, {high:.3g}] (momtsp_env.tsplib.scale_to_unit_square rescales)",
                stacklevel=4,
            )

    def solve_many(self, instances: Sequence[Instance]) -> list[ParetoSet]:
        """Solve instances together (batched across instances that share n and n_agents); under a
        ``time_limit`` one at a time (the limit is per solve)."""
        if self.config.time_limit is not None:
            return [self.solve(inst) for inst in instances]
        groups: dict[tuple[int, int], list[int]] = {}
        for i, inst in enumerate(instances):
            groups.setdefault((inst.n, inst.n_agents), []).append(i)
        results: list[ParetoSet | None] = [None] * len(instances)
        for (n, _), members in groups.items():
            start = time.perf_counter()
            routes = self._decode_group([instances[i] for i in members])
            seconds = (time.perf_counter() - start) / len(members)
            starts = n if self.config.starts == 0 else min(self.config.starts, n)
            for i, found in zip(members, routes):
                results[i] = pareto_set(
                    instances[i], found, {"seconds": seconds, "starts": starts, "augment": self.config.augment}
                )
        return results  # type: ignore[return-value]
