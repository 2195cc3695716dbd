"""CAMO under a wall-clock limit: as many preferences and starts as the limit allows.

The preferences are taken coarse to fine (both ends of the front, then midpoints: with any prefix
decoded, the front is covered evenly), first with one free greedy rollout each (K = 1), then, while
time is left, again with 8 POMO starts and then with the configured K; a preference keeps its best
solution over the rounds by its Tchebycheff value (CAMO's own rule, ideal point 0). Work goes in
chunks of preferences that double in size, cut to what is predicted to fit in the time left (the
seconds per rollout of the last chunk, times its rollouts). The first chunk (one preference, one
rollout) always runs, so a limit shorter than one rollout is overrun by that rollout.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from solvers.stop import Stop, StopClock

__all__ = ["coarse_to_fine", "start_rounds", "anytime_decode", "Budget"]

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


def start_rounds(starts: int) -> list[int]:
    """The rounds' K: one free rollout, then 8 starts, then ``starts`` (each once, ascending)."""
    return sorted({1, min(8, starts), starts})


class Budget:
    """Work in chunks within the seconds of a run's ``clock`` (:class:`solvers.stop.StopClock`), predicting
    each chunk's seconds from the seconds per unit of the last one run; before any has run, one unit fits."""

    def __init__(self, clock: StopClock) -> None:
        self.clock, self.rate = clock, None

    def units_left(self) -> int:
        """How many units fit in the seconds left (1 before the first chunk: a result is never empty)."""
        if self.rate is None:
            return 1
        return int(max(0.0, self.clock.seconds_left()) / max(self.rate, 1e-12))

    def run(self, work: Callable[[], object], units: int):
        """``work()``, timed: its seconds per unit predict the next chunk."""
        tic = time.perf_counter()
        out = work()
        self.rate = (time.perf_counter() - tic) / units
        return out


def anytime_decode(
    decode: Callable[[np.ndarray, int], list[Routes]],
    preferences: np.ndarray,
    starts: int,
    limit: float,
    objectives: Callable[[Routes], np.ndarray],
    extra: Callable[[list[int], list[Routes]], list[Routes]] | None = None,
) -> tuple[list[int], list[Routes], list[Routes], dict]:
    """The preferences decoded within ``limit`` seconds (indices, ascending), their route sets, the
    route sets ``extra`` made, and stats.

    Chunks double in size (1, 2, 4, ... preferences) but never beyond what is predicted to fit.

    Args:
        decode: ``decode(prefs: (p, 2), k) -> p route sets`` (one per preference, its best over k starts).
        preferences: ``(P, 2)`` normalised.
        starts: the largest K (the config's, already capped at the targets left).
        limit: wall-clock seconds.
        objectives: ``(f1, f2)`` of a route set (to compare a preference's solutions over rounds).
        extra: optional ``extra(indices, route sets) -> more route sets``, run on each chunk's decoded
            solutions inside the same budget (CAMO-LS: the local search).
    """
    clock = Stop(seconds=limit).start()
    budget = Budget(clock)
    best: dict[int, tuple[float, Routes]] = {}
    more: list[Routes] = []
    done_rounds: list[int] = []

    def chunk_work(chunk: list[int], k: int) -> None:
        found = decode(preferences[chunk], k)
        for index, routes in zip(chunk, found):
            value = float(np.max(preferences[index] * objectives(routes)))
            if index not in best or value < best[index][0]:
                best[index] = (value, routes)
        if extra is not None:
            more.extend(extra(chunk, found))

    order = coarse_to_fine(len(preferences))
    for k in start_rounds(starts):
        pos, size = 0, 1
        while pos < len(order):
            take = min(size, budget.units_left() // k)
            if take == 0 and budget.rate is not None:
                break
            chunk = order[pos : pos + max(take, 1)]
            budget.run(lambda: chunk_work(chunk, k), len(chunk) * k)
            pos, size = pos + len(chunk), 2 * size
        if pos < len(order):
            break
        done_rounds.append(k)
    kept = sorted(best)
    stats = {
        "preferences_decoded": len(kept),
        "starts_rounds_done": ",".join(map(str, done_rounds)) or "none",
        "time_limit_overrun": clock.overrun(),
    }
    return kept, [best[i][1] for i in kept], more, stats
