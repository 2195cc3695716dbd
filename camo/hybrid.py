"""CAMO + local search (beyond the paper): ``get_solver("camo-ls")`` and ``get_solver("camo-ia-ls")``.

CAMO decodes one solution per preference (``keep="best"``); each is then improved by the MOEAs'
MTSP local search (:func:`solvers.local_search.improve`, the same numba kernels) on the scalarisations
in ``ls_scalarizations`` of that preference, with the ideal point CAMO is trained with (z* = 0) and
unscaled objectives, as CAMO's own reward. The solver returns the decoded and the improved route
sets; :func:`solvers.base.pareto_set` replays them and keeps the non-dominated ones, as for every
solver. The network and the local search are timed together. Under ``time_limit`` preferences are
decoded and searched a chunk at a time, coarse to fine, as many as fit (:mod:`camo.anytime`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from momtsp_env import Residual, uniform_preferences
from solvers.base import Callback, Solver, prepare_once, tiny_instance
from solvers.encoding import decode, encode
from solvers.local_search import SCALARIZATIONS, improve, neighbor_lists

from .anytime import anytime_decode
from .solver import CAMOSolver, CAMOSolverConfig

__all__ = ["CAMOLSConfig", "CAMOIALSConfig", "CAMOLSSolver"]


@dataclass(frozen=True)
class CAMOLSConfig(CAMOSolverConfig):
    """CAMO's inference settings plus the local search's. One free greedy rollout per preference
    (``starts = 1``) by default: with the local search after it, more starts gain no HV for more
    time; more preferences gain a little for proportionally more time (results/camo/hybrid.md)."""

    RANGES: ClassVar[dict] = {**CAMOSolverConfig.RANGES, "ls_steps": (0, None), "ls_neighbors": (1, None)}

    starts: int = 1

    ls_scalarizations: tuple[str, ...] = ("tchebycheff", "weighted_sum")
    """the scalarisations of each preference that the local search improves its solution on (one
    search each); "tchebycheff" is CAMO's own objective, "weighted_sum" drives total length harder"""
    ls_steps: int = 200
    """improving moves per search at most (the search usually stops at a local optimum before)"""
    ls_neighbors: int = 10
    """granular local search: nearest neighbours per node a move may connect it to"""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.keep != "best":
            raise ValueError(f"camo-ls improves one solution per preference: keep must be 'best', got {self.keep!r}")
        bad = [s for s in self.ls_scalarizations if s not in SCALARIZATIONS]
        if not self.ls_scalarizations or bad:
            raise ValueError(
                f"ls_scalarizations must be a non-empty subset of {list(SCALARIZATIONS)}, got {self.ls_scalarizations!r}"
            )
        if self.ls_steps < 0 or self.ls_neighbors < 1:
            raise ValueError(f"need ls_steps >= 0 and ls_neighbors >= 1, got {self.ls_steps}, {self.ls_neighbors}")


@dataclass(frozen=True)
class CAMOIALSConfig(CAMOLSConfig):
    """CAMO-IA (8 augmentations) + local search."""

    augment: bool = True


class CAMOLSSolver(Solver):
    """CAMO's per-preference solutions, each improved by the local search; ``seed`` fixes the scan order."""

    name = "camo-ls"

    def prepare(self) -> None:
        CAMOSolver(self.config).prepare()
        tiny = tiny_instance()
        prepare_once(
            "local search",
            lambda: improve(
                np.arange(tiny.n + 1)[None], tiny.dist, np.array([[0.5, 0.5]]), seeds=np.zeros(1, dtype=np.int64)
            ),
        )

    def solve_residual(self, problem: Residual, *, seed: int = 0, callback: Callback | None = None):
        cfg = self.config
        start = time.perf_counter()
        camo = CAMOSolver(cfg)
        camo.prepare()
        prefs = uniform_preferences(cfg.n_preferences)
        starts = problem.n if cfg.starts == 0 else min(cfg.starts, problem.n)
        rng = np.random.default_rng(seed)
        kinds = cfg.ls_scalarizations
        nbr = neighbor_lists(problem.dist[: problem.n + 1, : problem.n + 1], cfg.ls_neighbors)  # once per solve
        if cfg.time_limit is None:
            base, _ = camo.solve_residual(problem)  # one route set per preference, in order (with CAMO's bar)
            X = np.stack([encode(routes, problem.n) for routes in base])
            seeds = {kind: rng.integers(0, 2**31 - 1, size=len(X)) for kind in kinds}
            improved = [
                decode(x, problem.n, problem.n_agents)
                for kind in kinds
                for x in self._search(problem, X, prefs, seeds[kind], kind, nbr)
            ]
            return list(base) + improved, {"seconds": time.perf_counter() - start, "augment": cfg.augment}
        # under a limit: chunks of preferences decoded and searched at once, as many as fit
        seed_of = {kind: rng.integers(0, 2**31 - 1, size=len(prefs)) for kind in kinds}

        def search(chunk: list[int], found):
            X = np.stack([encode(routes, problem.n) for routes in found])
            return [
                decode(x, problem.n, problem.n_agents)
                for kind in kinds
                for x in self._search(problem, X, prefs[chunk], seed_of[kind][chunk], kind, nbr)
            ]

        _, base, improved, stats = anytime_decode(
            lambda p, k: camo.decode_problem(problem, p, k),
            prefs,
            starts,
            cfg.time_limit,
            problem.objectives,
            extra=search,
        )
        return list(base) + improved, {"seconds": time.perf_counter() - start, "augment": cfg.augment, **stats}

    def _search(
        self, problem: Residual, X: np.ndarray, weights: np.ndarray, seeds: np.ndarray, kind: str, nbr: np.ndarray
    ) -> np.ndarray:
        """The local search on the encodings ``X`` under each row's preference, on scalarisation ``kind``
        (``nbr``: the instance's neighbour table)."""
        return improve(
            X,
            None,
            weights,
            seeds=seeds,
            scalarization=kind,
            max_steps=self.config.ls_steps,
            neighbors=nbr,
            residual=problem,
        )
