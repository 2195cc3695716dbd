"""The all-numba twin of the project's NSGA-II, for ``bench_moea --twin`` (issue 43): the same algorithm as
``get_solver("nsga2")``'s array engine, with its whole generation loop inside one numba function.

Not a solver of the registry: it exists to measure what the solver's Python loop and pymoo's selection and
survival functions cost on top of the kernels. It calls the same numba kernels (OX, inversion, the local search,
the objectives, the canonical hashes, the crowding distance) and does in numba what the array engine does with
pymoo's functions: Deb's non-dominated sort (O(m^2) for two objectives), the split of the last front by crowding
(random order, then a stable sort by crowding, as pymoo's ``randomized_argsort``), binary tournaments drawn from
concatenated random permutations and decided by dominance, then crowding, then a coin, and the mating loop that
drops children whose solution is already in the population or among the new children (at most 100 passes).
Its random stream is numba's, so a seed gives a different (equally distributed) run from the solver's.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from solvers.array_moea import crowding_by_front
from solvers.encoding import canonical_hashes, population_objectives
from solvers.local_search import SCALARIZATIONS, fresh_origin, kernel_array, local_search_population, neighbor_lists
from solvers.operators import inversion, order_crossover
from solvers.stop import as_paper_budget

__all__ = ["nsga2_twin"]


@nb.njit(cache=True)
def _sorted_fronts(F, n_stop):
    """Rows of ``F: (m, 2)`` grouped by non-dominated front (each front in row order), and the fronts' start
    offsets; stops once ``n_stop`` rows are ranked (pymoo's ``n_stop_if_ranked``)."""
    m = F.shape[0]
    dominated_by = np.zeros(m, dtype=np.int64)
    beats = np.zeros((m, m), dtype=np.bool_)
    for i in range(m):
        for j in range(i + 1, m):
            le_ij = F[i, 0] <= F[j, 0] and F[i, 1] <= F[j, 1]
            le_ji = F[j, 0] <= F[i, 0] and F[j, 1] <= F[i, 1]
            if le_ij and not le_ji:
                beats[i, j] = True
                dominated_by[j] += 1
            elif le_ji and not le_ij:
                beats[j, i] = True
                dominated_by[i] += 1
    order = np.empty(m, dtype=np.int64)
    starts = np.zeros(m + 1, dtype=np.int64)
    count, n_fronts = 0, 0
    current = np.flatnonzero(dominated_by == 0)
    while current.size and count < n_stop:
        starts[n_fronts] = count
        for i in current:
            order[count] = i
            count += 1
        n_fronts += 1
        nxt = np.zeros(m, dtype=np.bool_)
        for i in current:
            for j in range(m):
                if beats[i, j]:
                    dominated_by[j] -= 1
                    if dominated_by[j] == 0:
                        nxt[j] = True
        current = np.flatnonzero(nxt)
    starts[n_fronts] = count
    return order[:count], starts[: n_fronts + 1]


@nb.njit(cache=True)
def _survive(X, F, n_survive):
    """Rank-and-crowding survival: ``(X, F, crowding)`` of the ``n_survive`` kept rows."""
    order, starts = _sorted_fronts(F, n_survive)
    cd = crowding_by_front(F[order].copy(), starts)
    if order.size > n_survive:
        lo = starts[starts.size - 2]
        tail = cd[lo:]
        perm = np.random.permutation(tail.size)
        ranked = perm[np.argsort(-tail[perm], kind="mergesort")][: n_survive - lo]
        keep = np.concatenate((order[:lo], order[lo + ranked]))
        cd = np.concatenate((cd[:lo], tail[ranked]))
    else:
        keep = order
    return X[keep].copy(), F[keep].copy(), cd


@nb.njit(cache=True)
def _cuts(m, length):
    """``m`` random segments ``[start, end)``, ``0 <= start < end <= length``."""
    s = np.empty(m, dtype=np.int64)
    e = np.empty(m, dtype=np.int64)
    for k in range(m):
        a = np.random.randint(0, length + 1)
        b = np.random.randint(0, length)
        if b >= a:
            b += 1
        s[k], e[k] = min(a, b), max(a, b)
    return s, e


@nb.njit(cache=True)
def _select(F, cd, k):
    """``k`` parent pairs by binary tournaments on dominance, then crowding, then a coin; ``(k, 2)``."""
    m = F.shape[0]
    need = 2 * k * 2
    P = np.empty(need + m, dtype=np.int64)
    filled = 0
    while filled < need:
        P[filled : filled + m] = np.random.permutation(m)
        filled += m
    out = np.empty(2 * k, dtype=np.int64)
    for t in range(2 * k):
        a, b = P[2 * t], P[2 * t + 1]
        a_dom = F[a, 0] <= F[b, 0] and F[a, 1] <= F[b, 1] and (F[a, 0] < F[b, 0] or F[a, 1] < F[b, 1])
        b_dom = F[b, 0] <= F[a, 0] and F[b, 1] <= F[a, 1] and (F[b, 0] < F[a, 0] or F[b, 1] < F[a, 1])
        coin = np.random.random() < 0.5
        if a_dom:
            out[t] = a
        elif b_dom:
            out[t] = b
        elif cd[a] > cd[b]:
            out[t] = a
        elif cd[b] > cd[a]:
            out[t] = b
        else:
            out[t] = a if coin else b
    return out.reshape(k, 2)


@nb.njit(cache=True)
def _offspring(X, F, cd, dist, nbr, n, a, pop_size, cx_prob, inv_prob, ls_prob, ls_steps, kind, origin):
    """``<= pop_size`` children whose solutions are new to ``X`` and to each other (at most 100 passes)."""
    starts0, offsets0, base0 = origin
    length = X.shape[1]
    seen = set(canonical_hashes(X, n, True))
    out = np.empty((pop_size, length), dtype=np.int64)
    count = 0
    z, s = np.zeros(2), np.ones(2)
    for _ in range(100):
        need = pop_size - count
        if need <= 0:
            break
        pairs = _select(F, cd, (need + 1) // 2)
        m = pairs.shape[0]
        A, B = X[pairs[:, 0]].copy(), X[pairs[:, 1]].copy()
        cs, ce = _cuts(m, length)
        C = np.empty((2 * m, length), dtype=np.int64)
        C[:m] = order_crossover(A, B, cs, ce)
        C[m:] = order_crossover(B, A, cs, ce)
        for k in range(m):
            if np.random.random() >= cx_prob:
                C[k], C[m + k] = A[k], B[k]
        ms, me = _cuts(2 * m, length)
        inv = inversion(C, ms, me)
        for k in range(2 * m):
            if np.random.random() < inv_prob:
                C[k] = inv[k]
        rows = np.flatnonzero(np.random.random(2 * m) < ls_prob)
        if rows.size and ls_steps > 0:
            W = np.empty((rows.size, 2))
            for r in range(rows.size):
                w = np.random.random()
                W[r, 0], W[r, 1] = w, 1.0 - w
            seeds = np.random.randint(0, 2**31 - 1, rows.size).astype(np.int64)
            resume = np.random.randint(0, 2**31 - 1)
            C[rows] = local_search_population(
                C[rows].copy(), dist, nbr, n, a, W, z, s, kind, ls_steps, seeds, starts0, offsets0, base0
            )
            np.random.seed(resume)  # the local search seeds numba's stream: carry on from this run's own
        keys = canonical_hashes(C, n, True)
        for k in range(2 * m):
            if count < pop_size and keys[k] not in seen:
                seen.add(keys[k])
                out[count] = C[k]
                count += 1
    return out[:count]


@nb.njit(cache=True)
def _run(dist, nbr, n, a, pop_size, n_gen, cx_prob, inv_prob, ls_prob, ls_steps, kind, seed, origin):
    np.random.seed(seed)
    starts0, offsets0, base0 = origin
    length = n + a - 1
    X0 = np.empty((pop_size, length), dtype=np.int64)
    for k in range(pop_size):
        X0[k] = np.random.permutation(length)
    keys = canonical_hashes(X0, n, True)
    first = np.ones(pop_size, dtype=np.bool_)
    kept = set()
    for k in range(pop_size):
        if keys[k] in kept:
            first[k] = False
        kept.add(keys[k])
    X = X0[first].copy()
    F = population_objectives(X, dist, n, starts0, offsets0, base0)
    X, F, cd = _survive(X, F, pop_size)
    for _ in range(n_gen):
        off = _offspring(X, F, cd, dist, nbr, n, a, pop_size, cx_prob, inv_prob, ls_prob, ls_steps, kind, origin)
        if off.shape[0] == 0:
            continue
        F_off = population_objectives(off, dist, n, starts0, offsets0, base0)
        X, F, cd = _survive(np.concatenate((X, off)), np.concatenate((F, F_off)), pop_size)
    return X, F


def nsga2_twin(instance, config, n_gen: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Run the twin on a fresh plan of ``instance`` with the operators' settings of ``config`` (a
    :class:`solvers.moea.NSGA2Config`, as the solver runs it on this size: :func:`solvers.stop.as_paper_budget`;
    ``pop_size``, ``crossover_prob``, ``inversion_prob``, ``ls_prob``, ``ls_steps``, ``ls_neighbors``,
    ``ls_scalarization``; OX only) for ``n_gen`` generations; returns the final population's encodings
    ``(pop_size, n+A-1)`` and objectives ``(pop_size, 2)``."""
    cfg = as_paper_budget(config, instance.n)
    if cfg.crossover != "ox":
        raise ValueError(f"the twin has OX only, got crossover={cfg.crossover!r} on {instance.n} targets")
    dist = kernel_array(instance.dist, np.float64)  # writable: a read-only one compiles a second kernel signature
    n, a = instance.n, instance.n_agents
    nbr = kernel_array(neighbor_lists(dist, cfg.ls_neighbors), np.int64)
    return _run(
        dist,
        nbr,
        n,
        a,
        cfg.pop_size,
        n_gen,
        cfg.crossover_prob,
        cfg.inversion_prob,
        cfg.ls_prob,
        cfg.ls_steps,
        SCALARIZATIONS[cfg.ls_scalarization],
        seed,
        fresh_origin(a),
    )
