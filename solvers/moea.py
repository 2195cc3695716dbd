"""NSGA-II, NSGA-III and MOEA/D from pymoo, with the MTSP operators of :mod:`solvers.operators`.

The paper (CAMO, sec. V-A) fixes population sizes, iteration budgets and MOEA/D's neighbourhood;
it is silent on the variation operators, so these follow the MTSP GA literature: the delimiter
permutation encoding with order crossover (OX) and inversion mutation (Carter and Ragsdale 2006;
Singh and Baghel 2009), and, as in memetic MTSP/VRP algorithms (Lacomme et al. 2006), a bounded
first-improvement local search on a random weight vector applied to a share of the offspring.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pymoo.algorithms.moo.moead import MOEAD
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.moo.nsga3 import NSGA3
from pymoo.core.algorithm import Algorithm
from pymoo.decomposition.tchebicheff import Tchebicheff
from pymoo.operators.sampling.rnd import PermutationRandomSampling
from pymoo.operators.selection.tournament import TournamentSelection
from pymoo.util.ref_dirs import get_reference_directions
from tqdm.auto import tqdm

from momtsp_env import Instance, non_dominated

from .base import Callback, ParetoSet, Solver, pareto_set
from .encoding import decode
from .operators import (
    ArrayMating,
    CanonicalDuplicateElimination,
    InversionLocalSearch,
    MTSPProblem,
    OrderCrossover,
    dominance_crowding_tournament,
    random_tournament,
)

__all__ = ["MOEAConfig", "NSGA2Config", "NSGA3Config", "MOEADConfig", "NSGA2Solver", "NSGA3Solver", "MOEADSolver", "run_pymoo"]


@dataclass
class MOEAConfig:
    """Fields shared by the pymoo-based MOEAs."""

    n_gen: int = 4000
    """generations (MOEA/D: sweeps over all subproblems); the paper's 4,000"""
    time_limit: float | None = None
    """wall-clock limit in seconds; the run stops after the generation that crosses it"""
    crossover_prob: float = 0.9
    """probability that a mating applies OX (else the parents are copied); Deb et al.'s 0.9"""
    inversion_prob: float = 1.0
    """probability that an offspring gets an inversion (pymoo's default for permutations)"""
    ls_prob: float = 0.1
    """share of offspring improved by the local search (0.1 matched 0.2 and 0.4 in HV on N100A4 and
    reached the exact front on 6/6 N20A2 instances, at 60 % / 35 % of their time)"""
    ls_steps: int = 30
    """improving moves per local search at most (MOGLS's 30)"""
    ls_neighbors: int = 10
    """granular local search: nearest neighbours per node a move may connect it to"""
    ls_scalarization: str = "weighted_sum"
    """local-search objective for a random weight vector: "weighted_sum" or "tchebycheff\""""
    progress: bool = True
    """show a tqdm progress bar"""

    def mutation(self) -> InversionLocalSearch:
        return InversionLocalSearch(self.inversion_prob, self.ls_prob, self.ls_steps, self.ls_scalarization, self.ls_neighbors)


@dataclass
class NSGA2Config(MOEAConfig):
    """NSGA-II (Deb et al. 2002) with the paper's population of 100 and 4,000 generations."""

    pop_size: int = 100
    """population size (the paper's 100)"""


@dataclass
class NSGA3Config(MOEAConfig):
    """NSGA-III (Deb and Jain 2014): Das-Dennis reference directions, population = their number."""

    n_ref_dirs: int = 100
    """Das-Dennis reference directions for two objectives (100 = 99 partitions)"""


@dataclass
class MOEADConfig(MOEAConfig):
    """MOEA/D (Zhang and Li 2007), pymoo's, Tchebycheff decomposition."""

    n_ref_dirs: int = 100
    """weight vectors = subproblems = population size"""
    n_neighbors: int = 15
    """neighbourhood size (the paper's 15)"""
    prob_neighbor_mating: float = 0.7
    """probability of mating within the neighbourhood (the paper's 0.7)"""


def run_pymoo(
    algorithm: Algorithm,
    problem: MTSPProblem,
    *,
    n_gen: int,
    time_limit: float | None,
    seed: int,
    progress: bool,
    callback: Callback | None,
    desc: str,
) -> tuple[np.ndarray, dict]:
    """Run ``algorithm`` generation by generation; return the final candidate encodings and stats."""
    if n_gen < 1:
        raise ValueError(f"n_gen must be >= 1, got {n_gen}")
    if time_limit is not None and time_limit <= 0:
        raise ValueError(f"time_limit must be positive seconds or None, got {time_limit}")
    algorithm.setup(problem, termination=("n_gen", n_gen), seed=seed, verbose=False)
    start = time.perf_counter()
    done = 0  # completed generations (MOEA/D's next() makes one offspring; a generation is a sweep)
    with tqdm(total=n_gen, desc=desc, disable=not progress, leave=False) as bar:
        while algorithm.has_next():
            algorithm.next()
            generation = algorithm.n_iter - 1
            if generation == done:
                continue
            bar.update(generation - done)
            done = generation
            if callback is not None:
                F = np.concatenate([algorithm.opt.get("F"), algorithm.pop.get("F")])
                callback(done, F[non_dominated(F)])
            if time_limit is not None and time.perf_counter() - start > time_limit:
                break
    # the final population and pymoo's optimum (NSGA-III's is only the front's members closest to
    # each reference direction; MOGLS's is its archive): the caller keeps the non-dominated ones
    X = np.concatenate([algorithm.opt.get("X"), algorithm.pop.get("X")]).astype(np.int64)
    return X, {"generations": done, "seconds": time.perf_counter() - start}


def _ref_dirs(count: int) -> np.ndarray:
    """``count`` Das-Dennis weight vectors for two objectives, ``(count, 2)``."""
    return get_reference_directions("das-dennis", 2, n_partitions=count - 1)


class _PymooSolver(Solver):
    def _algorithm(self, problem: MTSPProblem) -> Algorithm:
        raise NotImplementedError

    def solve(self, instance: Instance, *, seed: int, callback: Callback | None = None) -> ParetoSet:
        cfg = self.config
        problem = MTSPProblem(instance)
        X, info = run_pymoo(
            self._algorithm(problem), problem, n_gen=cfg.n_gen, time_limit=cfg.time_limit, seed=seed,
            progress=cfg.progress, callback=callback, desc=f"{self.name} {instance.name}".strip(),
        )
        solutions = [decode(x, instance.n, instance.n_agents) for x in X]
        return pareto_set(instance, solutions, info)


class NSGA2Solver(_PymooSolver):
    name = "nsga2"

    def _algorithm(self, problem):
        cfg = self.config
        selection = TournamentSelection(func_comp=dominance_crowding_tournament)
        return NSGA2(
            pop_size=cfg.pop_size,
            sampling=PermutationRandomSampling(),
            mating=ArrayMating(selection, OrderCrossover(cfg.crossover_prob), cfg.mutation()),
            eliminate_duplicates=CanonicalDuplicateElimination(problem.n),
        )


class NSGA3Solver(_PymooSolver):
    name = "nsga3"

    def _algorithm(self, problem):
        cfg = self.config
        ref_dirs = _ref_dirs(cfg.n_ref_dirs)
        return NSGA3(
            ref_dirs=ref_dirs,
            pop_size=len(ref_dirs),
            sampling=PermutationRandomSampling(),
            mating=ArrayMating(
                TournamentSelection(func_comp=random_tournament), OrderCrossover(cfg.crossover_prob), cfg.mutation()
            ),
            eliminate_duplicates=CanonicalDuplicateElimination(problem.n),
        )


class MOEADSolver(_PymooSolver):
    name = "moead"

    def _algorithm(self, problem):
        cfg = self.config
        ref_dirs = _ref_dirs(cfg.n_ref_dirs)
        return MOEAD(
            ref_dirs=ref_dirs,
            n_neighbors=cfg.n_neighbors,
            prob_neighbor_mating=cfg.prob_neighbor_mating,
            decomposition=Tchebicheff(),
            sampling=PermutationRandomSampling(),
            mating=ArrayMating(None, OrderCrossover(cfg.crossover_prob), cfg.mutation()),
        )
