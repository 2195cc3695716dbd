"""NSGA-II, NSGA-III and MOEA/D on plain arrays, with pymoo's own selection, survival and
decomposition functions.

pymoo's ``Algorithm`` path builds ``Population`` and ``Individual`` objects every generation and reads
and writes their attributes one by one; on this problem that bookkeeping cost more than the search
(2.5-3 ms of a 100-individual generation). Here a population is two arrays, ``X: (m, n+A-1)``
encodings and ``F: (m, 2)`` objectives, and each generation calls, on those arrays, the same pymoo
functions its ``Algorithm`` calls:

- NSGA-II (pymoo's ``RankAndCrowding``): ``NonDominatedSorting`` and ``randomized_argsort`` to split
  the last front; binary tournaments drawn by pymoo's ``random_permutations``, compared by
  dominance, then crowding (``comp_by_dom_and_crowding``). The crowding distance is pymoo's "cd"
  (``calc_crowding_distance``) computed for all fronts in one numba pass (:func:`crowding_by_front`,
  tested equal to pymoo's, bit for bit): pymoo's numpy version costs about 70 us per front, and a
  generation has 5-10 fronts, which alone was 40 % of a generation's time outside the local search.
- NSGA-III (pymoo's ``ReferenceDirectionSurvival``): ``HyperplaneNormalization``,
  ``associate_to_niches``, ``calc_niche_count``, ``niching``; random tournaments.
- MOEA/D as pymoo's ``ParallelMOEAD``: a sweep makes one offspring per subproblem from the
  population at the sweep's start (neighbourhood mating with ``prob_neighbor_mating``), updates the
  ideal point, then replaces neighbours in a random subproblem order with pymoo's ``Tchebicheff``.
  Because the ideal point is fixed during the replacements, the sequential rule ("offspring k
  replaces neighbour j if strictly better on j's weights") gives, per subproblem, the first offspring
  of the order with the smallest value below the incumbent's: one vectorised step
  (:func:`moead_replacement`, tested against the sequential loop).

Variation (OX, inversion, local search) and duplicate elimination are the kernels of
:mod:`solvers.operators`, shared with the pymoo path.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from pymoo.algorithms.moo.nsga3 import HyperplaneNormalization, associate_to_niches, calc_niche_count, niching
from pymoo.decomposition.tchebicheff import Tchebicheff
from pymoo.util.misc import random_permutations
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
from pymoo.util.randomized_argsort import randomized_argsort
from scipy.spatial.distance import cdist

from .operators import (
    InversionLocalSearch,
    MTSPProblem,
    PairCrossover,
    dominance_crowding_winners,
    mate_arrays,
    random_winners,
)

__all__ = [
    "ArrayNSGA2",
    "ArrayNSGA3",
    "ArrayMOEAD",
    "rank_and_crowding",
    "crowding_by_front",
    "moead_neighbors",
    "moead_replacement",
    "tournament",
    "first_unique",
]

_NDS = NonDominatedSorting()


def tournament(
    random_state: np.random.Generator, n_pop: int, n_select: int, n_parents: int = 2, pressure: int = 2
) -> np.ndarray:
    """Competitor indices of ``n_select * n_parents`` tournaments, ``(n_select * n_parents, pressure)``,
    drawn as pymoo's ``TournamentSelection`` draws them (concatenated random permutations)."""
    n_random = n_select * n_parents * pressure
    n_perms = -(-n_random // n_pop)
    P = random_permutations(n_perms, n_pop, random_state=random_state)[:n_random]
    return np.reshape(P, (n_select * n_parents, pressure))


@nb.njit(cache=True)
def crowding_by_front(F, starts):
    """pymoo's crowding distance ("cd", ``calc_crowding_distance`` as ``RankAndCrowding`` calls it)
    of every front: ``F: (m, M)`` rows grouped by front, front ``f`` is rows ``starts[f]:starts[f+1]``;
    returns ``(m,)``. Same arithmetic as pymoo's (stable sort per objective, +-inf at the ends,
    an objective of zero range contributes 0, sum over objectives / M), and ``inf`` for fronts of
    at most two points."""
    m, n_obj = F.shape
    cd = np.zeros(m)
    for f in range(starts.size - 1):
        lo, hi = starts[f], starts[f + 1]
        size = hi - lo
        if size <= 2:
            cd[lo:hi] = np.inf
            continue
        total = np.zeros(size)
        for j in range(n_obj):
            col = F[lo:hi, j].copy()
            order = np.argsort(col, kind="mergesort")
            v = col[order]
            norm = v[-1] - v[0]
            for pos in range(size):
                last = v[pos] - v[pos - 1] if pos > 0 else np.inf
                nxt = v[pos + 1] - v[pos] if pos < size - 1 else np.inf
                if norm == 0:
                    last = nxt = 0.0
                else:
                    last, nxt = last / norm, nxt / norm
                total[order[pos]] += last + nxt
        for k in range(size):
            cd[lo + k] = total[k] / n_obj
    return cd


def rank_and_crowding(
    F: np.ndarray, n_survive: int, random_state: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """pymoo's ``RankAndCrowding`` survival on ``F: (m, 2)``: ``(survivors, rank, crowding)``, the
    last two per survivor."""
    fronts = _NDS.do(F, n_stop_if_ranked=n_survive)
    rows = np.concatenate(fronts)
    starts = np.cumsum([0] + [len(f) for f in fronts])
    cd = crowding_by_front(np.ascontiguousarray(F[rows], dtype=np.float64), starts)
    rank = np.repeat(np.arange(len(fronts)), np.diff(starts))
    if len(rows) > n_survive:  # split the last front by crowding, ties broken at random
        lo = starts[-2]
        n_remove = len(rows) - n_survive
        keep = randomized_argsort(cd[lo:], order="descending", method="numpy", random_state=random_state)[:-n_remove]
        chosen = np.concatenate([np.arange(lo), lo + keep])
        rows, rank, cd = rows[chosen], rank[chosen], cd[chosen]
    return rows, rank, cd


def moead_neighbors(ref_dirs: np.ndarray, n_neighbors: int) -> np.ndarray:
    """pymoo's MOEA/D neighbourhoods: the ``n_neighbors`` closest weight vectors, itself included."""
    return np.argsort(cdist(ref_dirs, ref_dirs), axis=1, kind="quicksort")[:, :n_neighbors]


def moead_replacement(
    F: np.ndarray, F_off: np.ndarray, order: np.ndarray, neighbors: np.ndarray, ref_dirs: np.ndarray, ideal: np.ndarray
) -> np.ndarray:
    """Which offspring each subproblem takes after a ParallelMOEAD sweep, ``(N,)`` (-1 = keeps its own).

    ``F: (N, 2)`` the population, ``F_off: (N, 2)`` offspring ``k`` made for subproblem ``order[k]``,
    whose neighbourhood ``neighbors[order[k]]`` it may replace; equal to replacing one offspring after
    the other in ``order`` (pymoo's ``_replace``) because the ideal point does not change meanwhile.
    """
    n, k = len(F), len(order)
    decomposition = Tchebicheff()
    own = decomposition.do(F, weights=ref_dirs, ideal_point=ideal, _type="one_to_one")  # (N,)
    subs = neighbors[order]  # (K, T): the subproblems offspring k may replace
    pairs = decomposition.do(
        np.repeat(F_off, subs.shape[1], axis=0), weights=ref_dirs[subs.ravel()], ideal_point=ideal, _type="one_to_one"
    )
    values = np.full((k, n), np.inf)
    values[np.repeat(np.arange(k), subs.shape[1]), subs.ravel()] = pairs
    best = values.argmin(axis=0)  # the first of the order among equal values
    wins = values[best, np.arange(n)] < own
    return np.where(wins, best, -1)


def first_unique(X: np.ndarray, problem) -> np.ndarray:
    """The rows of ``X`` that encode a solution no earlier row encodes (``problem.hashes``), in order."""
    _, first = np.unique(problem.hashes(X), return_index=True)
    return X[np.sort(first)]


class _ArrayGA:
    """Shared state of the array algorithms: problem, operators, population ``X, F``.

    The generation loop (:func:`solvers.moea.run_generations`) calls ``initialize()`` once, then
    ``step()`` per generation (it returns the number of generations done), and reads ``front()`` and
    ``candidates()``."""

    def __init__(
        self,
        problem: MTSPProblem,
        crossover: PairCrossover,
        mutation: InversionLocalSearch,
        pop_size: int,
        seed: int,
        initial=None,
    ) -> None:
        self.problem = problem
        self.crossover = crossover
        self.mutation = mutation
        self.pop_size = pop_size
        self.random_state = np.random.default_rng(seed)
        self.initial = initial
        """optional callable giving encodings ``(k, n_var)`` that open the initial population (a warm start)"""
        self.generation = 0

    def initialize(self) -> None:
        X = self.sample(self.pop_size)
        if self.initial is not None:
            X = first_unique(np.concatenate([self.initial(), X]), self.problem)[: self.pop_size]
        self.X, self.F = X, self.problem.objectives(X)

    def _generation(self) -> None:
        """One generation: mate, evaluate and survive (the algorithm's own)."""
        raise NotImplementedError

    def step(self) -> int:
        self._generation()
        self.generation += 1
        return self.generation

    def sample(self, m: int) -> np.ndarray:
        """``m`` random encodings without duplicate solutions (pymoo's permutation sampling, then its
        initial duplicate elimination)."""
        rs = self.random_state
        X = np.argsort(rs.random((m, self.problem.n_var)), axis=1).astype(np.int64)
        return first_unique(X, self.problem)

    def front(self) -> np.ndarray:
        """Objective vectors of the current candidates, ``(k, 2)`` (the callback filters them)."""
        return self.F

    def candidates(self) -> tuple[np.ndarray, np.ndarray]:
        """Encodings the result is drawn from and their objectives (the caller keeps the non-dominated ones)."""
        return self.X, self.F


class _GenerationalGA(_ArrayGA):
    """The one generational loop of the array algorithms (pymoo's ``GeneticAlgorithm``): the initial
    population survives once; each generation mates ``pop_size`` offspring from pairs that ``_select``
    draws, and ``_survive`` keeps ``pop_size`` of parents and offspring. The two parts are the algorithm's."""

    def initialize(self) -> None:
        super().initialize()
        self._survive(self.X, self.F)

    def _generation(self) -> None:
        off = mate_arrays(
            self.problem, self.X, self._select, self.crossover, self.mutation, self.pop_size, self.random_state
        )
        if len(off):
            self._survive(np.concatenate([self.X, off]), np.concatenate([self.F, self.problem.objectives(off)]))

    def _survive(self, X: np.ndarray, F: np.ndarray) -> None:
        """Set the population ``X, F`` to the survivors of the candidates ``X, F``."""
        raise NotImplementedError

    def _select(self, k: int) -> np.ndarray:
        """``k`` pairs of parent indices into the population, ``(k, 2)``."""
        raise NotImplementedError


class ArrayNSGA2(_GenerationalGA):
    """NSGA-II (Deb et al. 2002): offspring by tournaments on rank and crowding, rank-and-crowding survival."""

    def _survive(self, X: np.ndarray, F: np.ndarray) -> None:
        keep, self.rank, self.crowding = rank_and_crowding(F, self.pop_size, self.random_state)
        self.X, self.F = X[keep], F[keep]

    def _select(self, k: int) -> np.ndarray:
        P = tournament(self.random_state, len(self.X), k)
        winners = dominance_crowding_winners(self.F, self.crowding, P, self.random_state)
        return winners.reshape(k, 2)


class ArrayNSGA3(_GenerationalGA):
    """NSGA-III (Deb and Jain 2014): random tournaments, reference-direction survival."""

    def __init__(self, problem, crossover, mutation, ref_dirs: np.ndarray, seed: int, initial=None) -> None:
        self.ref_dirs = ref_dirs
        self.norm = HyperplaneNormalization(ref_dirs.shape[1])
        super().__init__(problem, crossover, mutation, len(ref_dirs), seed, initial)

    def _survive(self, X: np.ndarray, F: np.ndarray) -> None:
        """pymoo's ``ReferenceDirectionSurvival._do`` on arrays; sets ``X, F`` and the optimum ``opt``."""
        n_survive = self.pop_size
        fronts, rank = _NDS.do(F, return_rank=True, n_stop_if_ranked=n_survive)
        self.norm.update(F, nds=fronts[0])
        ideal, nadir = self.norm.ideal_point, self.norm.nadir_point
        order = np.concatenate(fronts)
        X, F = X[order], F[order]
        sizes = np.cumsum([0] + [len(f) for f in fronts])
        fronts = [np.arange(sizes[i], sizes[i + 1]) for i in range(len(fronts))]
        niche, dist_to_niche, dist_matrix = associate_to_niches(F, self.ref_dirs, ideal, nadir)
        closest = np.unique(dist_matrix[:, np.unique(niche)].argmin(axis=0))
        opt = np.intersect1d(fronts[0], closest)
        self.opt = opt if len(opt) else fronts[0]
        self.opt_X, self.opt_F = X[self.opt], F[self.opt]
        if len(X) > n_survive:
            if len(fronts) == 1:
                until_last = np.array([], dtype=int)
                niche_count = np.zeros(len(self.ref_dirs), dtype=int)
            else:
                until_last = np.concatenate(fronts[:-1])
                niche_count = calc_niche_count(len(self.ref_dirs), niche[until_last])
            last = fronts[-1]
            chosen = niching(
                last,
                n_survive - len(until_last),
                niche_count,
                niche[last],
                dist_to_niche[last],
                random_state=self.random_state,
            )
            keep = np.concatenate([until_last, last[chosen]]).astype(int)
            X, F = X[keep], F[keep]
        self.X, self.F = X, F

    def _select(self, k: int) -> np.ndarray:
        P = tournament(self.random_state, len(self.X), k)
        return random_winners(P, self.random_state).reshape(k, 2)

    def front(self) -> np.ndarray:
        return np.concatenate([self.opt_F, self.F])

    def candidates(self) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate([self.opt_X, self.X]), np.concatenate([self.opt_F, self.F])


class ArrayMOEAD(_ArrayGA):
    """MOEA/D (Zhang and Li 2007) in pymoo's ParallelMOEAD form: one batched offspring per subproblem
    per sweep, Tchebycheff decomposition, neighbourhood replacement."""

    def __init__(
        self,
        problem,
        crossover,
        mutation,
        ref_dirs: np.ndarray,
        n_neighbors: int,
        prob_neighbor_mating: float,
        seed: int,
        initial=None,
    ) -> None:
        self.ref_dirs = ref_dirs
        self.neighbors = moead_neighbors(ref_dirs, n_neighbors)
        self.prob_neighbor_mating = prob_neighbor_mating
        super().__init__(problem, crossover, mutation, len(ref_dirs), seed, initial)

    def initialize(self) -> None:
        super().initialize()
        while len(self.X) < self.pop_size:  # one member per subproblem, even on tiny instances
            extra = self.sample(self.pop_size - len(self.X))
            self.X = np.concatenate([self.X, extra])
            self.F = np.concatenate([self.F, self.problem.objectives(extra)])
        self.ideal = self.F.min(axis=0)

    def _parents(self, order: np.ndarray) -> np.ndarray:
        """Two distinct parents per subproblem of ``order``: from its neighbourhood with probability
        ``prob_neighbor_mating``, else from the whole population (pymoo's ``NeighborhoodSelection``)."""
        rs, n = self.random_state, len(self.X)
        k = len(order)
        local = rs.random(k) < self.prob_neighbor_mating
        pick_local = np.argsort(rs.random((k, self.neighbors.shape[1])), axis=1)[:, :2]
        pick_any = np.argsort(rs.random((k, n)), axis=1)[:, :2]
        return np.where(local[:, None], np.take_along_axis(self.neighbors[order], pick_local, axis=1), pick_any)

    def _generation(self) -> None:
        rs = self.random_state
        order = rs.permutation(self.pop_size)
        P = self._parents(order)
        k = len(order)
        children = self.crossover.mate(self.X[P[:, 0]], self.X[P[:, 1]], rs).reshape(2, k, -1)  # (child, mating, L)
        off = children[rs.integers(0, 2, size=k), np.arange(k)]  # one of the two children of each mating
        off = self.mutation._do(self.problem, off, random_state=rs)
        F_off = self.problem.objectives(off)
        self.ideal = np.minimum(self.ideal, F_off.min(axis=0))
        winner = moead_replacement(self.F, F_off, order, self.neighbors, self.ref_dirs, self.ideal)
        take = winner >= 0
        self.X[take], self.F[take] = off[winner[take]], F_off[winner[take]]
