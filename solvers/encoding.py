"""Permutation-with-delimiters encoding of an MTSP solution, for pymoo's permutation operators.

A solution of n nodes and A agents is a permutation ``x`` of ``0 .. n+A-2``: values ``0..n-1`` are
the nodes ``1..n`` and values ``n .. n+A-2`` are the A-1 delimiters that cut the sequence into A
routes (route k is what lies between the (k-1)-th and k-th delimiter in sequence order). Two adjacent
delimiters, or one at either end, make an idle agent, so every route set, idle agents included, has
an encoding, and every permutation decodes to a feasible solution: no repair is ever needed.

Why this one: it is the standard "multi-chromosome as one permutation" MTSP encoding (Tang et al.
2000; Carter and Ragsdale 2006 discuss its redundancy), it lets pymoo's and our permutation
crossovers and mutations work unchanged, and an O(n) decode keeps evaluation cheap. Its redundancy
(the order of the routes and of the delimiters does not matter) is handled by a canonical hash in
duplicate elimination (:func:`canonical_hashes`).

Re-planning from a situation (:class:`momtsp_env.Residual`) changes where routes start: agent ``r``
starts at row ``starts[r]`` of the (augmented) distance matrix with ``offsets[r]`` already travelled,
and the failed robots add ``base = (their total, their longest)`` to (f1, f2). A fresh plan has every
start 0 and zero offsets and base, and the kernels then compute exactly what they computed before.

The objectives computed here are the search's internal fitness only; every reported front is
recomputed by :func:`momtsp_env.replay`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["n_var", "encode", "decode", "population_objectives", "canonical_hashes", "decode_into", "encode_into"]


def n_var(n: int, n_agents: int) -> int:
    """Length of an encoding: n nodes plus n_agents - 1 delimiters."""
    return n + n_agents - 1


def encode(routes: list[list[int]], n: int) -> np.ndarray:
    """Encode routes (node indices 1..n) as a permutation, ``(n + A - 1,)`` int64."""
    parts: list[int] = []
    for k, route in enumerate(routes):
        if k:
            parts.append(n + k - 1)
        parts.extend(int(v) - 1 for v in route)
    return np.asarray(parts, dtype=np.int64)


def decode(x: np.ndarray, n: int, n_agents: int) -> list[list[int]]:
    """Decode a permutation into the project's route format (``n_agents`` lists of nodes 1..n)."""
    routes: list[list[int]] = [[]]
    for v in np.asarray(x).tolist():
        if v >= n:
            routes.append([])
        else:
            routes[-1].append(v + 1)
    if len(routes) != n_agents:
        raise ValueError(f"encoding holds {len(routes) - 1} delimiters, {n_agents} agents need {n_agents - 1}")
    return routes


@nb.njit(cache=True)
def decode_into(x, n, R, cnt, starts):
    """Fill ``R: (A, n+2)`` with padded routes ``[starts[r], nodes..., 0]`` and ``cnt: (A,)`` sizes."""
    r = 0
    cnt[:] = 0
    R[:, 0] = starts
    for v in x:
        if v >= n:
            R[r, cnt[r] + 1] = 0
            r += 1
        else:
            cnt[r] += 1
            R[r, cnt[r]] = v + 1
    R[r, cnt[r] + 1] = 0


@nb.njit(cache=True)
def encode_into(R, cnt, n, out):
    """The inverse of :func:`decode_into`: write the encoding of depot-padded routes ``R, cnt`` to ``out``."""
    pos = 0
    for r in range(R.shape[0]):
        if r > 0:
            out[pos] = n + r - 1
            pos += 1
        for k in range(1, cnt[r] + 1):
            out[pos] = R[r, k] - 1
            pos += 1


@nb.njit(cache=True)
def population_objectives(X, dist, n, starts, offsets, base):
    """(total length, makespan) of each row of ``X: (m, n+A-1)``; returns ``(m, 2)`` float64.

    Route ``r`` starts at row ``starts[r]`` of ``dist`` with ``offsets[r]`` travelled; ``base: (2,)`` is
    the failed robots' (total, longest)."""
    m = X.shape[0]
    F = np.empty((m, 2))
    for row in range(m):
        total = base[0]
        longest = base[1]
        r = 0
        length = offsets[0]
        prev = starts[0]
        for v in X[row]:
            if v >= n:
                length += dist[prev, 0]
                total += length
                if length > longest:
                    longest = length
                r += 1
                length = offsets[r]
                prev = starts[r]
            else:
                node = v + 1
                length += dist[prev, node]
                prev = node
        length += dist[prev, 0]
        total += length
        if length > longest:
            longest = length
        F[row, 0] = total
        F[row, 1] = longest
    return F


@nb.njit(cache=True)
def _mix(h):
    # splitmix64 finaliser
    h = (h ^ (h >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    h = (h ^ (h >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return h ^ (h >> np.uint64(31))


@nb.njit(cache=True)
def canonical_hashes(X, n, symmetric):
    """A 64-bit key per row that is equal for encodings of the same solution.

    ``symmetric`` (agents interchangeable, every route starts at the depot): invariant to the order of
    the routes, to reversing a route, and to which delimiter is which; idle agents do not count.
    Otherwise (routes from robots' own positions) a route's agent and direction are part of the key.
    """
    m, length = X.shape
    keys = np.zeros(m, dtype=np.uint64)
    buf = np.empty(length, dtype=np.int64)
    for row in range(m):
        key = np.uint64(0)
        start = 0
        route = 0
        for pos in range(length + 1):
            end_of_route = pos == length or X[row, pos] >= n
            if not end_of_route:
                buf[pos] = X[row, pos]
                continue
            size = pos - start
            if size > 0:
                forward = (not symmetric) or buf[start] <= buf[pos - 1]
                h = np.uint64(1469598103934665603)
                if not symmetric:
                    h = _mix(h ^ np.uint64(route + 7919))
                for k in range(size):
                    v = buf[start + k] if forward else buf[pos - 1 - k]
                    h = _mix(h ^ np.uint64(v + 1))
                key += _mix(h + np.uint64(size))
            start = pos + 1
            route += 1
        keys[row] = key
    return keys
