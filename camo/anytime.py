"""CAMO under a wall-clock limit: as many preferences and starts as the limit allows.

The preferences are taken coarse to fine (both ends of the front, then midpoints: with any prefix
decoded, the front is covered evenly), first with one free greedy rollout each (K = 1), then, while
time is left, again with 8 POMO starts and then with the configured K; a preference keeps its best
solution over the rounds by its Tchebycheff value (CAMO's own rule, ideal point 0). Work goes in
chunks of preferences that double in size; a chunk starts only if its predicted time (the seconds
per rollout of the last chunk, times its rollouts) fits in what is left. The first chunk (one
preference, one rollout) always runs, so a limit shorter than one rollout is overrun by that rollout.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

__all__ = ["coarse_to_fine", "anytime_decode"]

Routes = list[list[int]]


def coarse_to_fine(count: int) -> list[int]:
    """``0..count-1`` ordered ends first, then the midpoints of ever finer intervals."""
    if count <= 2:
        return list(range(count))
    order, seen, intervals = [0, count - 1], {0, count - 1}, [(0, count - 1)]
    while intervals:
        nxt = []
        for a, b in intervals:
            m = (a + b) // 2
            if m not in seen:
                seen.add(m)
                order.append(m)
            if m - a > 1:
                nxt.append((a, m))
            if b - m > 1:
                nxt.append((m, b))
        intervals = nxt
    return order + [i for i in range(count) if i not in seen]


def anytime_decode(decode: Callable[[np.ndarray, int], list[Routes]], preferences: np.ndarray, starts: int,
                   limit: float, objectives: Callable[[Routes], np.ndarray]) -> tuple[list[Routes], dict]:
    """Route sets of the preferences decoded within ``limit`` seconds (in preference order), and stats.

    Args:
        decode: ``decode(prefs: (p, 2), k) -> p route sets`` (one per preference, its best over k starts).
        preferences: ``(P, 2)`` normalised.
        starts: the largest K (the config's, already capped at the targets left).
        limit: wall-clock seconds.
        objectives: ``(f1, f2)`` of a route set (to compare a preference's solutions over rounds).
    """
    begin = time.perf_counter()
    order = coarse_to_fine(len(preferences))
    best: dict[int, tuple[float, Routes]] = {}
    rounds = sorted({1, min(8, starts), starts})
    rate = None  # seconds per rollout, from the last chunk
    done_rounds: list[int] = []
    stopped = False
    for k in rounds:
        pos, size = 0, 1
        while pos < len(order):
            chunk = order[pos:pos + size]
            if rate is not None and time.perf_counter() - begin + rate * len(chunk) * k > limit:
                stopped = True
                break
            tic = time.perf_counter()
            found = decode(preferences[chunk], k)
            rate = (time.perf_counter() - tic) / (len(chunk) * k)
            for index, routes in zip(chunk, found):
                value = float(np.max(preferences[index] * objectives(routes)))
                if index not in best or value < best[index][0]:
                    best[index] = (value, routes)
            pos, size = pos + len(chunk), 2 * size
        if stopped:
            break
        done_rounds.append(k)
    kept = sorted(best)
    stats = {"preferences_decoded": len(kept), "starts_rounds_done": ",".join(map(str, done_rounds)) or "none",
             "time_limit_overrun": max(0.0, time.perf_counter() - begin - limit)}
    return [best[i][1] for i in kept], stats
