"""MOGLS: multi-objective genetic local search (Jaszkiewicz 2002), as a pymoo ``Algorithm``.

pymoo has no MOGLS. Each iteration draws a random weight vector, takes the ``elite_size`` best
members of the current set (CS) on the scalarising function for those weights, recombines two
distinct random ones of them (OX), improves the child by the MTSP local search on the same weights
(``ls_steps`` improving moves at most), and adds it to CS if it beats the worst of those elites and
is no duplicate of them; CS is a queue of ``pop_size`` solutions (the oldest leaves). Every
evaluated solution also updates an archive of non-dominated solutions, which is the result.
Objectives are normalised by the archive's ranges (ideal to nadir) in the scalarising function,
as in Jaszkiewicz's MOGLS.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pymoo.core.algorithm import Algorithm
from pymoo.core.population import Population

from momtsp_env import Residual, non_dominated
from momtsp_env.scalarization import tchebycheff, weighted_sum

from .base import Callback, Solver
from .encoding import decode
from .local_search import SCALARIZATIONS, TCHEBYCHEFF, WEIGHTED_SUM
from .array_moea import first_unique
from .moea import PymooStepper, prepare_warm_start, run_generations, warm_start, warm_up
from .stop import BUDGETS, as_paper_budget, stop_of
from .operators import MTSPProblem, OrderCrossover, random_weights

__all__ = ["MOGLSConfig", "MOGLS", "MOGLSSolver"]


@dataclass
class MOGLSConfig:
    """MOGLS with the paper's population of 140, 10,000 iterations and 30 local-search steps."""

    GENERATIONS: ClassVar[str] = "n_iter"
    """the field that caps the iterations (:func:`solvers.stop.stop_of`)"""
    RANGES: ClassVar[dict] = {
        "pop_size": (2, None),
        "n_iter": (1, None),
        "ls_steps": (0, None),
        "elite_size": (2, None),
        "ls_neighbors": (1, None),
        "scalarization": ("weighted_sum", "tchebycheff", "mixed"),
        "tchebycheff_share": (0.0, 1.0),
        "time_limit": (1e-6, None),
        "budget": BUDGETS,
    }
    LATER_FIELDS: ClassVar[dict] = {"budget": "paper"}
    """fields added after results were cached, with the value that computes as before (the store's keys)"""

    pop_size: int = 140
    """size of the initial population and of the current set (the paper's 140)"""
    n_iter: int = 10000
    """iterations, one recombination + local search each (the initial population counts as the first)"""
    ls_steps: int = 30
    """improving local-search moves per iteration at most (the paper's 30)"""
    elite_size: int = 20
    """K: parents are drawn from the K best of the current set on the iteration's weights (Jaszkiewicz's 20)"""
    ls_neighbors: int = 10
    """granular local search: nearest neighbours per node a move may connect it to"""
    scalarization: str = "mixed"
    """scalarising function on normalised objectives: "weighted_sum", "tchebycheff", or "mixed" (each
    iteration draws one of the two: the weighted sum drives the local search hard on large
    instances, Tchebycheff reaches the non-convex parts of the front)"""
    tchebycheff_share: float = 0.75
    """with "mixed", the share of iterations on Tchebycheff (chosen by measurement: results/moea/tuning.md)"""
    time_limit: float | None = None
    """wall-clock limit in seconds; the run stops where the next iteration, as long as the last, would end past it"""
    budget: str = "scaled"
    """"scaled": ``ls_steps`` up to 100 targets and in proportion to n beyond (30 moves per 100 targets), and
    with a ``time_limit`` the limit alone; "paper": the fields as they are, ``n_iter`` capping any
    ``time_limit`` (the paper's tables; :data:`solvers.stop.BUDGETS`)"""
    init: str | None = None
    """warm start: the registry name of a solver whose front opens the initial population (the rest
    random), e.g. "camo"; its solve time counts toward ``time_limit``"""
    progress: bool = True
    """show a tqdm progress bar"""


class MOGLS(Algorithm):
    """Jaszkiewicz's MOGLS on :class:`solvers.operators.MTSPProblem` (see module doc)."""

    def __init__(self, config: MOGLSConfig, initial: np.ndarray | None = None, **kwargs) -> None:
        super().__init__(**kwargs)
        self.initial = initial
        if config.scalarization not in (*SCALARIZATIONS, "mixed"):
            raise ValueError(f"scalarization must be one of {[*SCALARIZATIONS, 'mixed']}, got {config.scalarization!r}")
        if not 2 <= config.elite_size <= config.pop_size:
            raise ValueError(f"elite_size must be in 2..pop_size={config.pop_size}, got {config.elite_size}")
        self.config = config
        self.mixed = config.scalarization == "mixed"
        self.archive_X: np.ndarray | None = None  # the non-dominated solutions evaluated so far, and their F
        self.archive_F: np.ndarray | None = None
        self.kind = SCALARIZATIONS.get(config.scalarization, TCHEBYCHEFF)
        self.crossover = OrderCrossover(prob=1.0)

    # -- helpers ---------------------------------------------------------------------------
    def _scale(self) -> tuple[np.ndarray, np.ndarray]:
        if self.archive_F is None:
            raise RuntimeError("MOGLS scales by its archive, which is empty before the first evaluation")
        ideal = self.archive_F.min(axis=0)
        span = self.archive_F.max(axis=0) - ideal
        return ideal, np.where(span > 1e-12, span, 1.0)

    def _g(self, F: np.ndarray, w: np.ndarray) -> np.ndarray:
        ideal, span = self._scale()
        normed = (F - ideal) / span
        return tchebycheff(normed, w) if self.kind == TCHEBYCHEFF else weighted_sum(normed, w)

    def _archive_add(self, X: np.ndarray, F: np.ndarray) -> None:
        allX = X if self.archive_X is None else np.concatenate([self.archive_X, X])
        allF = F if self.archive_F is None else np.concatenate([self.archive_F, F])
        keep = non_dominated(allF)
        self.archive_X, self.archive_F = allX[keep], allF[keep]

    # -- pymoo hooks -----------------------------------------------------------------------
    def _initialize_infill(self):
        p, rs, cfg = self.problem, self.random_state, self.config
        X = np.argsort(rs.random((cfg.pop_size, p.n_var)), axis=1).astype(np.int64)
        if self.initial is not None:
            X = first_unique(np.concatenate([self.initial, X]), p)[: cfg.pop_size]
        W = random_weights(rs, len(X))
        seeds = rs.integers(0, 2**31 - 1, size=len(X))
        X = p.local_search(X, W, np.zeros(2), np.ones(2), self.kind, cfg.ls_steps, seeds, cfg.ls_neighbors)
        return Population.new("X", X)

    def _initialize_advance(self, infills=None, **kwargs):
        self.cs_X = np.asarray(infills.get("X"), dtype=np.int64)
        self.cs_F = np.asarray(infills.get("F"), dtype=np.float64)
        self._archive_add(self.cs_X, self.cs_F)

    def _infill(self):
        p, rs, cfg = self.problem, self.random_state, self.config
        if self.mixed:
            self.kind = TCHEBYCHEFF if rs.random() < self.config.tchebycheff_share else WEIGHTED_SUM
        w = random_weights(rs, 1)[0]
        elite = np.argsort(self._g(self.cs_F, w), kind="stable")[: cfg.elite_size]
        a, b = rs.choice(elite, size=2, replace=False)
        child = self.crossover.mate(self.cs_X[a][None], self.cs_X[b][None], rs)[0]
        ideal, span = self._scale()
        child = p.local_search(
            child[None],
            w[None],
            ideal,
            span,
            self.kind,
            cfg.ls_steps,
            rs.integers(0, 2**31 - 1, size=1),
            cfg.ls_neighbors,
        )[0]
        self._weights, self._elite = w, elite
        return Population.new("X", child[None])

    def _advance(self, infills=None, **kwargs):
        x = np.asarray(infills.get("X"), dtype=np.int64)
        f = np.asarray(infills.get("F"), dtype=np.float64)
        elite_g = self._g(self.cs_F[self._elite], self._weights)
        better = self._g(f, self._weights)[0] < elite_g.max()
        fresh = self.problem.hashes(x)[0] not in set(self.problem.hashes(self.cs_X[self._elite]).tolist())
        if better and fresh:
            if len(self.cs_X) >= self.config.pop_size:  # queue: the oldest leaves
                self.cs_X, self.cs_F = self.cs_X[1:], self.cs_F[1:]
            self.cs_X = np.concatenate([self.cs_X, x])
            self.cs_F = np.concatenate([self.cs_F, f])
        self._archive_add(x, f)

    def _set_optimum(self):
        self.opt = Population.new("X", self.archive_X, "F", self.archive_F)


class MOGLSSolver(Solver):
    name = "mogls"

    def prepare(self) -> None:
        warm_up(self.name, type(self), self.config)
        prepare_warm_start(self.config.init)

    def solve_residual(self, problem: Residual, *, seed: int, callback: Callback | None = None):
        cfg = as_paper_budget(self.config, problem.n)  # the budget on this instance's size
        if cfg.progress:
            self.prepare()
        mtsp = MTSPProblem(problem)
        initial = (lambda: warm_start(problem, cfg.init, seed, self.name)) if cfg.init is not None else None
        stop = stop_of(cfg)
        X, info = run_generations(
            PymooStepper(lambda X0: MOGLS(cfg, X0), mtsp, stop, seed, initial),
            stop=stop,
            progress=cfg.progress,
            callback=callback,
            desc=f"mogls {problem.instance.name}".strip(),
        )
        return [decode(x, problem.n, problem.n_agents) for x in X], info
