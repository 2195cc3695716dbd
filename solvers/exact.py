"""Exact Pareto fronts of small MOMTSP instances.

1. Held-Karp dynamic programming gives the optimal closed-tour cost ``c(S)`` (depot, the nodes of
   ``S`` in the best order, depot) of every node subset ``S`` (``c(empty) = 0``), with parent
   pointers to rebuild the tour.
2. Every partition of the nodes into at most ``n_agents`` blocks (restricted growth strings: each
   partition once; fewer blocks = idle agents) has ``f1 = sum c(block)``, ``f2 = max c(block)``;
   a streaming Pareto archive keeps the non-dominated ones, with one optimal route set per point.

Re-planning (:class:`momtsp_env.Residual`): a robot starts from its own position with its travelled
offset, so the DP runs once per robot from its start row (``c_r(S)`` = offset + the best path start
-> S -> depot, ``c_r(empty)`` = offset + start -> depot), blocks belong to robots (every assignment of
nodes to robots, ``A^n`` of them, instead of partitions), and the failed robots' part enters (f1, f2).

Cost: the DP holds ``2^n * n`` float64 (n = 20: 168 MB) and takes O(2^n n^2) steps; the
enumeration visits ``sum_{k <= A} S(n, k)`` partitions (Stirling numbers of the second kind:
n = 20, A = 2: 5.2e5; n = 14, A = 3: 8.0e5; n = 16, A = 4: 1.7e8). Instances beyond
``ExactConfig.max_nodes`` or ``max_partitions`` are refused with a ``ValueError`` naming the limit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from momtsp_env import Instance, Residual, residual_of

from .base import Callback, Solver, prepare_once, tiny_instance

__all__ = ["ExactConfig", "ExactSolver", "subset_tour_costs", "partition_count", "exact_front"]


@dataclass
class ExactConfig:
    """Limits of the exact solver (it has no tunable search parameters)."""

    RANGES: ClassVar[dict] = {"max_nodes": (1, 25), "max_partitions": (1, None)}

    max_nodes: int = 20
    """refuse larger instances: the subset DP needs 2^n * n * 9 bytes (n = 20: 189 MB)"""
    max_partitions: float = 5e7
    """refuse instances with more partitions into <= n_agents blocks than this (about 10 s)"""
    progress: bool = True
    """kept for the common interface; the exact solver shows no bar"""


@nb.njit(cache=True)
def _held_karp(dist, n, start):
    size = 1 << n
    dp = np.full((size, n), np.inf)
    parent = np.full((size, n), -1, dtype=np.int8)
    for j in range(n):
        dp[1 << j, j] = dist[start, j + 1]
    for mask in range(1, size):
        for j in range(n):
            cur = dp[mask, j]
            if cur == np.inf or not (mask >> j) & 1:
                continue
            for k in range(n):
                if (mask >> k) & 1:
                    continue
                nxt = mask | (1 << k)
                cand = cur + dist[j + 1, k + 1]
                if cand < dp[nxt, k]:
                    dp[nxt, k] = cand
                    parent[nxt, k] = j
    cost = np.zeros(size)
    cost[0] = dist[start, 0]
    last = np.full(size, -1, dtype=np.int8)
    for mask in range(1, size):
        best = np.inf
        for j in range(n):
            if (mask >> j) & 1:
                c = dp[mask, j] + dist[j + 1, 0]
                if c < best:
                    best = c
                    last[mask] = j
        cost[mask] = best
    return cost, last, parent


def subset_tour_costs(dist: np.ndarray, n: int, start: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Optimal cost of start -> every subset -> depot (bit k = node k+1; a closed tour for start 0),
    ``(2^n,)``, and the DP's back-pointers ``(last (2^n,), parent (2^n, n))`` for :func:`_tour`;
    ``dist``: the (augmented) matrix whose rows 0..n are the depot and the nodes."""
    return _held_karp(np.ascontiguousarray(dist), n, start)


def _tour(mask: int, last: np.ndarray, parent: np.ndarray) -> list[int]:
    nodes = []
    j = int(last[mask])
    while mask:
        nodes.append(j + 1)
        prev = int(parent[mask, j])
        mask &= ~(1 << j)
        j = prev
    return nodes[::-1]


@nb.njit(cache=True)
def _partitions_front(cost, n, a, labelled, base):
    """Non-dominated (f1, f2) over partitions into <= a blocks; returns points and block masks.

    ``cost: (a, 2^n)``, block ``b``'s cost is ``cost[b, mask]``; ``base``: (total, longest) added to
    (f1, f2). Unlabelled (interchangeable agents): partitions are restricted growth strings ``label``
    (``label[0] = 0``, ``label[i] <= max(label[:i]) + 1``, labels < a); labelled: every ``label`` in
    ``0..a-1`` per node. Visited in lexicographic order; equal points keep the first.
    """
    pts = np.empty((64, 2))
    blocks = np.zeros((64, a), dtype=np.int64)
    count = 0
    label = np.zeros(n, dtype=np.int64)
    top = np.zeros(n, dtype=np.int64)  # top[i] = max(label[:i+1])
    masks = np.zeros(a, dtype=np.int64)
    while True:
        masks[:] = 0
        for k in range(n):
            masks[label[k]] |= 1 << k
        f1 = base[0]
        f2 = base[1]
        for b in range(a):
            c = cost[b, masks[b]]
            f1 += c
            if c > f2:
                f2 = c
        pts, blocks, count = _archive_add(pts, blocks, count, f1, f2, masks)
        if not _next_label(label, top, n, a, labelled):
            break
    return pts[:count], blocks[:count]


@nb.njit(cache=True)
def _archive_add(pts, blocks, count, f1, f2, masks):
    """``(pts, blocks, count)`` with the point ``(f1, f2)`` of the partition ``masks`` added to the
    non-dominated archive of its first ``count`` rows (unless a row weakly dominates it; the rows it
    dominates dropped; the arrays doubled when full)."""
    for p in range(count):
        if pts[p, 0] <= f1 and pts[p, 1] <= f2:
            return pts, blocks, count
    keep = 0
    for p in range(count):
        if not (f1 <= pts[p, 0] and f2 <= pts[p, 1]):
            pts[keep] = pts[p]
            blocks[keep] = blocks[p]
            keep += 1
    count = keep
    if count == len(pts):
        grown_pts = np.empty((2 * len(pts), 2))
        grown_blocks = np.zeros((2 * len(pts), blocks.shape[1]), dtype=np.int64)
        grown_pts[:count] = pts[:count]
        grown_blocks[:count] = blocks[:count]
        pts, blocks = grown_pts, grown_blocks
    pts[count, 0] = f1
    pts[count, 1] = f2
    blocks[count] = masks
    return pts, blocks, count + 1


@nb.njit(cache=True)
def _next_label(label, top, n, a, labelled):
    """Advance ``label`` (and ``top[i] = max(label[:i+1])``) to the next label string in lexicographic order:
    bump the rightmost label that can grow, zero the rest; False when ``label`` was the last."""
    first = 0 if labelled else 1
    i = n - 1
    while i >= first and label[i] >= (a - 1 if labelled else min(top[i - 1] + 1, a - 1)):
        i -= 1
    if i < first:
        return False
    label[i] += 1
    top[i] = label[i] if i == 0 else max(top[i - 1], label[i])
    for j in range(i + 1, n):
        label[j] = 0
        top[j] = top[j - 1]
    return True


def partition_count(n: int, n_agents: int, labelled: bool = False) -> int:
    """Partitions of n labelled nodes into at most n_agents blocks (sum of Stirling numbers), or with
    ``labelled`` blocks (robots that differ) every assignment, ``n_agents ** n``."""
    if labelled:
        return n_agents**n
    row = [1] + [0] * n_agents  # S(0, k)
    for m in range(1, n + 1):
        row = [0] + [k * row[k] + row[k - 1] for k in range(1, n_agents + 1)]
    return sum(row[1:]) if n else 1


def exact_front(
    problem: Instance | Residual, max_nodes: int = 20, max_partitions: float = 5e7
) -> tuple[np.ndarray, list]:
    """The exact front ``(k, 2)`` (f1 ascending) and one optimal route set per point, of an instance
    or a residual problem (its internal (f1, f2); reported objectives come from replay)."""
    residual = problem if isinstance(problem, Residual) else residual_of(problem, None)
    n, a = residual.n, residual.n_agents
    labelled = not residual.symmetric
    if n > max_nodes:
        raise ValueError(f"exact solver: n={n} exceeds max_nodes={max_nodes} (its subset DP needs 2^n*n*9 bytes)")
    count = partition_count(n, a, labelled)
    if count > max_partitions:
        what = "assignments to robots" if labelled else "partitions"
        raise ValueError(
            f"exact solver: n={n} with {a} agents has {count:.3g} {what}, over max_partitions={max_partitions:.3g}"
        )
    tables = {}
    for start in dict.fromkeys(residual.starts.tolist()):
        tables[start] = subset_tour_costs(residual.dist, n, start)
    cost = np.stack([tables[int(s)][0] + residual.offsets[r] for r, s in enumerate(residual.starts)])
    pts, blocks = _partitions_front(cost, n, a, labelled, np.ascontiguousarray(residual.base, dtype=np.float64))
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    routes = []
    for i in order:
        routes.append(
            [_tour(int(m), *tables[int(residual.starts[r])][1:]) if m else [] for r, m in enumerate(blocks[i])]
        )
    return pts[order], routes


class ExactSolver(Solver):
    name = "exact"

    def prepare(self) -> None:
        prepare_once("exact", lambda: exact_front(tiny_instance()))

    def solve_residual(self, problem: Residual, *, seed: int = 0, callback: Callback | None = None):
        """The exact front (``seed`` is unused: the result is deterministic)."""
        cfg = self.config
        start = time.perf_counter()
        points, routes = exact_front(problem, cfg.max_nodes, cfg.max_partitions)
        if callback is not None:
            callback(1, points)
        return routes, {"seconds": time.perf_counter() - start}
