"""pymoo components for the delimiter encoding: problem, crossover, mutation + local search,
duplicate elimination and vectorised tournaments.

Each operator handles the whole population in one ``_do`` call through a numba kernel (pymoo's
own permutation operators loop over individuals in Python, which dominated the run time).
"""

from __future__ import annotations

import functools
import math

import numba as nb
import numpy as np
from pymoo.core.crossover import Crossover
from pymoo.core.duplicate import DuplicateElimination
from pymoo.core.mating import Mating
from pymoo.core.mutation import Mutation
from pymoo.core.population import Population
from pymoo.core.problem import Problem

from momtsp_env import Instance, Residual, residual_of

from .encoding import canonical_hashes, decode_into, encode_into, n_var, population_objectives
from .local_search import SCALARIZATIONS, neighbor_lists, residual_origin, search_rows

__all__ = [
    "MTSPProblem",
    "PairCrossover",
    "OrderCrossover",
    "RouteExchange",
    "CROSSOVERS",
    "InversionLocalSearch",
    "ArrayMating",
    "CanonicalDuplicateElimination",
    "order_crossover",
    "route_exchange",
    "inversion",
    "dominance_crowding_tournament",
    "dominance_crowding_winners",
    "random_tournament",
    "random_winners",
    "random_weights",
    "mate_arrays",
]


class MTSPProblem(Problem):
    """Bi-objective MOMTSP (total length, makespan) on the delimiter encoding of a residual problem
    (:class:`momtsp_env.Residual`: a fresh instance, or what a situation leaves to re-plan).

    The one place that knows where routes start: every kernel call of the MOEAs goes through its
    methods (:meth:`objectives`, :meth:`hashes`, :meth:`local_search`)."""

    def __init__(self, residual: Residual) -> None:
        self.residual = residual
        self.instance = residual.instance
        self.n = residual.n
        self.n_agents = residual.n_agents
        self.dist = np.ascontiguousarray(residual.dist)
        self.origin = residual_origin(residual)
        self.symmetric = residual.symmetric
        size = n_var(self.n, self.n_agents)
        self._neighbors: dict[int, np.ndarray] = {}
        super().__init__(n_var=size, n_obj=2, xl=0, xu=size - 1, vtype=int)

    @classmethod
    def of(cls, instance: Instance) -> MTSPProblem:
        """The problem of a fresh plan of ``instance``."""
        return cls(residual_of(instance, None))

    def neighbors(self, k: int) -> np.ndarray:
        """The ``k`` nearest neighbours of every node, ``(n+1, k)`` (computed once per k)."""
        if k not in self._neighbors:
            self._neighbors[k] = neighbor_lists(self.dist[: self.n + 1, : self.n + 1], k)
        return self._neighbors[k]

    def objectives(self, X: np.ndarray) -> np.ndarray:
        """(total length, makespan) of every row of ``X: (m, n_var)``, ``(m, 2)``: the search's fitness."""
        return population_objectives(np.ascontiguousarray(X, dtype=np.int64), self.dist, self.n, *self.origin)

    @property
    def distinct_solutions(self) -> float:
        """How many different solutions :meth:`hashes` tells apart (:func:`distinct_solutions`)."""
        return distinct_solutions(self.n, self.n_agents, self.symmetric)

    def hashes(self, X: np.ndarray) -> np.ndarray:
        """``(m,)`` keys equal for encodings of the same solution (:func:`canonical_hashes`)."""
        return canonical_hashes(np.ascontiguousarray(X, dtype=np.int64), self.n, self.symmetric)

    def local_search(
        self,
        X: np.ndarray,
        W: np.ndarray,
        ideal: np.ndarray,
        scale: np.ndarray,
        kind: int,
        max_steps: int,
        seeds: np.ndarray,
        neighbors: int,
    ) -> np.ndarray:
        """The MTSP local search (:func:`solvers.local_search.search_rows`) on every row of
        ``X: (m, n_var)`` with weights ``W: (m, 2)``; returns the improved rows."""
        return search_rows(
            X,
            self.dist,
            self.neighbors(neighbors),
            self.n,
            self.n_agents,
            W,
            ideal,
            scale,
            kind,
            max_steps,
            seeds,
            self.origin,
        )

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = self.objectives(X)


@nb.njit(cache=True)
def order_crossover(A, B, starts, ends):
    """OX (Davis 1985): child k keeps ``A[k, starts[k]:ends[k]]`` in place and fills the other
    positions, from ``ends[k]`` on and wrapping around, with the values of ``B[k]`` in ``B``'s order
    starting after ``ends[k]``. ``A, B: (m, L)`` permutations; returns ``(m, L)``."""
    m, length = A.shape
    out = np.empty_like(A)
    taken = np.zeros(length, dtype=np.bool_)
    for k in range(m):
        taken[:] = False
        s, e = starts[k], ends[k]
        for p in range(s, e):
            out[k, p] = A[k, p]
            taken[A[k, p]] = True
        pos = e % length
        for t in range(length):
            v = B[k, (e + t) % length]
            if not taken[v]:
                out[k, pos] = v
                pos = (pos + 1) % length
    return out


@nb.njit(cache=True, inline="always")
def _insertion_cost(dist, C, r, p, v):
    """The length added by putting target ``v`` between positions ``p`` and ``p + 1`` of route ``C[r]``."""
    a, b = C[r, p], C[r, p + 1]
    return dist[a, v] + dist[v, b] - dist[a, b]


@nb.njit(cache=True)
def route_exchange(A, B, n, n_agents, dist, nbr, starts, match, u):
    """A one-route selective route exchange (after Nagata and Kobayashi's SREX): child k is ``A[k]`` with
    one route of ``B[k]`` (the ``u[k]``-quantile of its non-empty routes) in place of a route of ``A[k]``
    (the one sharing most targets with it when ``match``, routes being interchangeable; else the same
    robot's), that route's targets taken out of ``A[k]``'s other routes, and the targets the replaced
    route held that ``B[k]``'s lacks put back one by one, in their order along it, where they add the
    least length beside one of their ``nbr`` nearest targets already placed (anywhere, when none is). Every
    other route of ``A[k]`` keeps its order. ``A, B: (m, L)``; ``dist`` the residual's
    (augmented) matrix, route r starting at row ``starts[r]``; returns ``(m, L)``."""
    m = A.shape[0]
    out = np.empty_like(A)
    Ra = np.empty((n_agents, n + 2), np.int64)
    Rb = np.empty((n_agents, n + 2), np.int64)
    C = np.empty((n_agents, n + 2), np.int64)
    ca = np.empty(n_agents, np.int64)
    cb = np.empty(n_agents, np.int64)
    cc = np.empty(n_agents, np.int64)
    in_b = np.zeros(n + 1, np.bool_)
    missing = np.empty(n, np.int64)
    where_r = np.full(n + 1, -1, np.int64)  # route and position of every placed target of the child
    where_p = np.zeros(n + 1, np.int64)
    for k in range(m):
        decode_into(A[k], n, Ra, ca, starts)
        decode_into(B[k], n, Rb, cb, starts)
        filled = 0
        for r in range(n_agents):
            if cb[r] > 0:
                filled += 1
        if filled == 0:
            out[k] = A[k]
            continue
        pick = min(int(u[k] * filled), filled - 1)
        rb = 0
        for r in range(n_agents):
            if cb[r] > 0:
                if pick == 0:
                    rb = r
                    break
                pick -= 1
        for p in range(1, cb[rb] + 1):
            in_b[Rb[rb, p]] = True
        ra = rb
        if match:
            most = -1
            for r in range(n_agents):
                shared = 0
                for p in range(1, ca[r] + 1):
                    if in_b[Ra[r, p]]:
                        shared += 1
                if shared > most:
                    most, ra = shared, r
        n_missing = 0
        for r in range(n_agents):
            C[r, 0] = starts[r]
            c = 0
            if r == ra:
                for p in range(1, cb[rb] + 1):
                    c += 1
                    C[r, c] = Rb[rb, p]
                for p in range(1, ca[r] + 1):
                    if not in_b[Ra[r, p]]:
                        missing[n_missing] = Ra[r, p]
                        n_missing += 1
            else:
                for p in range(1, ca[r] + 1):
                    if not in_b[Ra[r, p]]:
                        c += 1
                        C[r, c] = Ra[r, p]
            cc[r] = c
            C[r, c + 1] = 0
        for r in range(n_agents):
            for p in range(1, cc[r] + 1):
                where_r[C[r, p]], where_p[C[r, p]] = r, p
        for i in range(n_missing):
            v = missing[i]
            least, br, bp = np.inf, -1, 0
            for j in range(nbr.shape[1]):  # granular: next to one of v's nearest placed targets
                w = nbr[v, j]
                if w == 0 or where_r[w] < 0:
                    continue
                r = where_r[w]
                for p in (where_p[w] - 1, where_p[w]):
                    added = _insertion_cost(dist, C, r, p, v)
                    if added < least:
                        least, br, bp = added, r, p
            if br < 0:  # none placed yet: every position
                for r in range(n_agents):
                    for p in range(cc[r] + 1):
                        added = _insertion_cost(dist, C, r, p, v)
                        if added < least:
                            least, br, bp = added, r, p
            for q in range(cc[br] + 1, bp, -1):
                C[br, q + 1] = C[br, q]
                if q <= cc[br]:
                    where_p[C[br, q + 1]] = q + 1
            C[br, bp + 1] = v
            where_r[v], where_p[v] = br, bp + 1
            cc[br] += 1
        encode_into(C, cc, n, out[k])
        for p in range(1, cb[rb] + 1):
            in_b[Rb[rb, p]] = False
        where_r[:] = -1
    return out


@nb.njit(cache=True)
def inversion(X, starts, ends):
    """Reverse ``X[k, starts[k]:ends[k]]`` of each row (in a copy)."""
    out = X.copy()
    for k in range(X.shape[0]):
        out[k, starts[k] : ends[k]] = X[k, starts[k] : ends[k]][::-1]
    return out


def _cut_points(random_state: np.random.Generator, m: int, length: int) -> tuple[np.ndarray, np.ndarray]:
    """``m`` random segments ``[start, end)`` with ``0 <= start < end <= length``."""
    a = random_state.integers(0, length + 1, size=m)
    b = random_state.integers(0, length, size=m)
    b = np.where(b >= a, b + 1, b)  # b uniform over 0..length without a
    return np.minimum(a, b), np.maximum(a, b)


def random_weights(random_state: np.random.Generator, m: int) -> np.ndarray:
    """``m`` weight vectors uniform on the 2-simplex, ``(m, 2)``."""
    w = random_state.random(m)
    return np.stack([w, 1.0 - w], axis=1)


class PairCrossover(Crossover):
    """Two children per mating of parent rows ``A, B``; a subclass gives :meth:`cross`."""

    def __init__(self, prob: float = 0.9, **kwargs) -> None:
        super().__init__(2, 2, prob=prob, **kwargs)

    def cross(self, A: np.ndarray, B: np.ndarray, random_state: np.random.Generator) -> np.ndarray:
        """Both children of every mating of ``A, B: (m, L)`` int64 rows, ``(2, m, L)``."""
        raise NotImplementedError

    def _do(self, problem, X, *args, random_state=None, **kwargs):
        A = np.ascontiguousarray(X[0], dtype=np.int64)
        B = np.ascontiguousarray(X[1], dtype=np.int64)
        return self.cross(A, B, random_state)

    def mate(self, A: np.ndarray, B: np.ndarray, random_state: np.random.Generator) -> np.ndarray:
        """Array-level mating of parent rows ``A, B: (m, L)`` with crossover probability; ``(2m, L)``:
        rows ``0..m-1`` are ``cross(A, B)[0]``, rows ``m..2m-1`` its second child (mating ``i`` gives rows
        ``i`` and ``m + i``)."""
        children = self._do(None, np.stack([A, B]), random_state=random_state)
        keep = random_state.random(len(A)) >= self.prob.get()
        children[0, keep], children[1, keep] = A[keep], B[keep]
        return children.reshape(-1, A.shape[1])


class OrderCrossover(PairCrossover):
    """Order crossover on the delimiter permutation (OX(A, B), OX(B, A)) with the same cut points."""

    def cross(self, A, B, random_state):
        starts, ends = _cut_points(random_state, *A.shape)
        return np.stack([order_crossover(A, B, starts, ends), order_crossover(B, A, starts, ends)])


class RouteExchange(PairCrossover):
    """The one-route selective route exchange of :func:`route_exchange` (RX(A, B), RX(B, A)): whole
    routes pass from parent to child, where OX cuts the giant tour at new places."""

    def __init__(self, problem: MTSPProblem, prob: float = 0.9, neighbors: int = 10, **kwargs) -> None:
        super().__init__(prob, **kwargs)
        self.problem = problem
        self.nbr = problem.neighbors(neighbors)
        starts, offsets, _ = problem.origin
        self.match = bool(np.all(starts == starts[0]) and np.all(offsets == offsets[0]))

    def cross(self, A, B, random_state):
        p = self.problem
        starts = p.origin[0]
        u = random_state.random((2, len(A)))
        return np.stack(
            [
                route_exchange(A, B, p.n, p.n_agents, p.dist, self.nbr, starts, self.match, u[0]),
                route_exchange(B, A, p.n, p.n_agents, p.dist, self.nbr, starts, self.match, u[1]),
            ]
        )


#: the MOEAs' crossovers by config name (``MOEAConfig.crossover``): problem, probability -> operator
CROSSOVERS = {
    "ox": lambda problem, prob: OrderCrossover(prob),
    "route": lambda problem, prob: RouteExchange(problem, prob),
}


class InversionLocalSearch(Mutation):
    """Inversion mutation with probability ``inversion_prob``, then, with probability ``ls_prob``,
    the MTSP local search (``ls_steps`` improving moves at most, ``ls_neighbors`` nearest
    neighbours per node) on a random weight vector."""

    def __init__(
        self,
        inversion_prob: float = 1.0,
        ls_prob: float = 0.1,
        ls_steps: int = 30,
        scalarization: str = "weighted_sum",
        ls_neighbors: int = 10,
    ) -> None:
        super().__init__(prob=1.0)
        if scalarization not in SCALARIZATIONS:
            raise ValueError(f"scalarization must be one of {list(SCALARIZATIONS)}, got {scalarization!r}")
        self.inversion_prob = inversion_prob
        self.ls_prob = ls_prob
        self.ls_steps = ls_steps
        self.kind = SCALARIZATIONS[scalarization]
        self.ls_neighbors = ls_neighbors

    def _do(self, problem, X, *args, random_state=None, **kwargs):
        X = np.ascontiguousarray(X, dtype=np.int64)
        m, length = X.shape
        starts, ends = _cut_points(random_state, m, length)
        flip = random_state.random(m) < self.inversion_prob
        Y = np.where(flip[:, None], inversion(X, starts, ends), X)
        improve = np.flatnonzero(random_state.random(m) < self.ls_prob)
        if improve.size and self.ls_steps > 0:
            W = random_weights(random_state, improve.size)
            seeds = random_state.integers(0, 2**31 - 1, size=improve.size)
            Y[improve] = problem.local_search(
                Y[improve], W, np.zeros(2), np.ones(2), self.kind, self.ls_steps, seeds, self.ls_neighbors
            )
        return Y


@functools.lru_cache(maxsize=256)
def distinct_solutions(n: int, n_agents: int, symmetric: bool, cap: int = 10**6) -> float:
    """How many solutions of ``n`` targets and ``n_agents`` robots :func:`solvers.encoding.canonical_hashes`
    tells apart, or ``inf`` above ``cap``. ``symmetric``: routes unordered, a route and its reverse the same,
    idle robots not counted: the set partitions of the targets into at most ``n_agents`` blocks, a block of
    ``m >= 2`` in ``m! / 2`` orders; else (robots from their own positions) ordered lists per robot:
    ``(n + A - 1)! / (A - 1)!``."""
    if not symmetric:
        count = math.perm(n + n_agents - 1, n)
        return float(count) if count <= cap else math.inf
    if n >= 2 and math.factorial(min(n, 20)) // 2 > cap:
        # one route through every target alone has n! / 2 orders, fewer than all: above the cap at once (the
        # count below is O(n^2 A) big-integer sums, 11 s at N1000A20, paid in the first generation of a process)
        return math.inf
    orders = [1, 1] + [math.factorial(m) // 2 for m in range(2, n + 1)]  # a block's orders, modulo reversal
    ways = [[0] * (n_agents + 1) for _ in range(n + 1)]  # ways[i][k]: the first i targets in k blocks
    ways[0][0] = 1
    for i in range(1, n + 1):
        for k in range(1, min(i, n_agents) + 1):
            # the block holding target i has m targets: m - 1 others chosen from the i - 1 before it
            ways[i][k] = sum(math.comb(i - 1, m - 1) * orders[m] * ways[i - m][k - 1] for m in range(1, i - k + 2))
        if sum(ways[i]) > cap * math.factorial(n - i + 1):  # grows at least this fast: no need to finish
            return math.inf
    count = sum(ways[n][1:])
    return float(count) if count <= cap else math.inf


def mate_arrays(
    problem: MTSPProblem,
    X: np.ndarray,
    select,
    crossover: OrderCrossover,
    mutation: InversionLocalSearch,
    n_offsprings: int,
    random_state: np.random.Generator,
    n_max_iterations: int = 100,
) -> np.ndarray:
    """pymoo's mating loop on arrays: select parent pairs (``select(k) -> (k, 2)`` row indices of
    ``X``), cross, mutate, drop duplicates of ``X`` and of each other (same route set,
    :func:`canonical_hashes`), and repeat until ``n_offsprings`` or ``n_max_iterations`` passes.
    Returns ``(<= n_offsprings, n_var)`` encodings."""
    X = np.ascontiguousarray(X, dtype=np.int64)
    seen = problem.hashes(X)
    out: list[np.ndarray] = []
    count = 0
    every = problem.distinct_solutions  # a tiny instance has few: stop once every one is seen
    for _ in range(n_max_iterations):
        need = n_offsprings - count
        if need <= 0 or (every < math.inf and len(np.unique(seen)) >= every):
            break
        P = np.asarray(select((need + 1) // 2), dtype=np.int64)
        children = crossover.mate(X[P[:, 0]], X[P[:, 1]], random_state)
        Y = mutation._do(problem, children, random_state=random_state)
        keys = problem.hashes(Y)
        _, first = np.unique(keys, return_index=True)  # the first child of each solution
        fresh = np.sort(first)
        fresh = fresh[~np.isin(keys[fresh], seen)][:need]
        out.append(Y[fresh])
        seen = np.concatenate([seen, keys[fresh]])
        count += len(fresh)
    return np.concatenate(out) if out else np.empty((0, X.shape[1]), dtype=np.int64)


class ArrayMating(Mating):
    """pymoo's ``Mating`` through :func:`mate_arrays`: one kernel call per step for the whole batch
    instead of pymoo's per-individual population bookkeeping. Given ``parents`` (MOEA/D's
    neighbourhood mating), one pass with those parents and no duplicate check, as pymoo's MOEA/D does."""

    def do(self, problem, pop, n_offsprings, random_state=None, n_max_iterations=None, parents=None, **kwargs):
        if parents is not None:
            rows = [[ind if hasattr(ind, "X") else pop[int(ind)] for ind in pair] for pair in parents]
            A = np.stack([pair[0].X for pair in rows]).astype(np.int64)
            B = np.stack([pair[1].X for pair in rows]).astype(np.int64)
            children = self.crossover.mate(A, B, random_state)[:n_offsprings]
            return Population.new("X", self.mutation._do(problem, children, random_state=random_state))

        def select(k: int) -> np.ndarray:
            return self.selection(problem, pop, k, n_parents=2, to_pop=False, random_state=random_state, **kwargs)

        out = mate_arrays(
            problem,
            pop.get("X"),
            select,
            self.crossover,
            self.mutation,
            n_offsprings,
            random_state,
            n_max_iterations or self.n_max_iterations,
        )
        return Population.new("X", out) if len(out) else Population.empty()


class CanonicalDuplicateElimination(DuplicateElimination):
    """Duplicates are encodings of the same route set (see :func:`canonical_hashes`); O(m) hashing
    through ``problem.hashes`` (:class:`MTSPProblem`)."""

    def __init__(self, problem: MTSPProblem) -> None:
        super().__init__()
        self.problem = problem

    def _do(self, pop, other, is_duplicate):
        keys = self.problem.hashes(pop.get("X"))
        if other is None:
            _, first = np.unique(keys, return_index=True)
            dup = np.ones(len(keys), dtype=bool)
            dup[first] = False
        else:
            other_keys = self.problem.hashes(other.get("X"))
            dup = np.isin(keys, other_keys)
        is_duplicate[dup] = True
        return is_duplicate


def dominance_crowding_winners(F: np.ndarray, crowding: np.ndarray, P: np.ndarray, random_state) -> np.ndarray:
    """Winners of binary tournaments ``P: (k, 2)`` (indices into ``F: (m, 2)``, ``crowding: (m,)``):
    the dominating one, else the larger crowding distance, else a coin flip (pymoo's
    ``comp_by_dom_and_crowding``), vectorised; ``(k,)``."""
    a, b = P[:, 0], P[:, 1]
    fa, fb = F[a], F[b]
    a_dom = np.all(fa <= fb, axis=1) & np.any(fa < fb, axis=1)
    b_dom = np.all(fb <= fa, axis=1) & np.any(fb < fa, axis=1)
    coin = random_state.random(len(a)) < 0.5
    by_crowd = np.where(crowding[a] > crowding[b], a, np.where(crowding[b] > crowding[a], b, np.where(coin, a, b)))
    return np.where(a_dom, a, np.where(b_dom, b, by_crowd)).astype(int)


def random_winners(P: np.ndarray, random_state) -> np.ndarray:
    """A random winner per tournament row of ``P`` (pymoo's ``comp_by_cv_then_random`` without constraints)."""
    pick = random_state.integers(0, P.shape[1], size=P.shape[0])
    return P[np.arange(P.shape[0]), pick].astype(int)


def dominance_crowding_tournament(pop, P, random_state=None, **kwargs):
    """:func:`dominance_crowding_winners` as pymoo's ``TournamentSelection`` comparator."""
    return dominance_crowding_winners(pop.get("F"), pop.get("crowding"), P, random_state)


def random_tournament(pop, P, random_state=None, **kwargs):
    """:func:`random_winners` as pymoo's ``TournamentSelection`` comparator."""
    return random_winners(P, random_state)
