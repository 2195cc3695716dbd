"""A machine speed index, stored with every solve so that seconds from different machines compare.

The project's machines differ by up to 3.6x under one CPU name (the same NSGA-II run took 7.8 s on
one and 28 s on another), so the CPU name alone cannot put their seconds side by side. The index is
how fast this process runs a fixed, short numba + numpy workload (about 0.03 s), relative to the
reference machine of :data:`REFERENCE_SECONDS`: ``seconds x index`` is what a solve would have taken
there (its normalised seconds). It is timed once per process, best of three after a warm-up (which
also compiles the kernel once per install), so it sees what the process sees: a core shared with
another process halves it.
"""

from __future__ import annotations

import functools
import math
import time

import numba
import numpy as np

__all__ = ["REFERENCE_SECONDS", "speed_index", "normalised_seconds"]

#: the workload's best-of-three seconds on the reference machine: the project's 2-core AMD EPYC machine of
#: 2026-12-18, one process on an idle core
REFERENCE_SECONDS = 0.0284


@numba.njit(cache=True)
def _pair_lengths(xy: np.ndarray, rounds: int) -> float:
    total = 0.0
    n = xy.shape[0]
    for _ in range(rounds):
        for i in range(n):
            for j in range(i + 1, n):
                dx = xy[i, 0] - xy[j, 0]
                dy = xy[i, 1] - xy[j, 1]
                total += math.sqrt(dx * dx + dy * dy)
    return total


def _workload() -> float:
    """Seconds of one run: all pair distances of 400 fixed points 100 times (numba), then numpy's sort of
    200,000 numbers and a 250 x 250 matrix product."""
    rng = np.random.default_rng(0)
    xy, values, matrix = rng.random((400, 2)), rng.random(200_000), rng.random((250, 250))
    start = time.perf_counter()
    _pair_lengths(xy, 100)
    np.sort(values)
    matrix @ matrix
    return time.perf_counter() - start


@functools.lru_cache(maxsize=1)
def speed_index() -> float:
    """This process's speed relative to the reference machine (> 1: faster), measured once."""
    _workload()  # compile or load the kernel, warm the caches
    return REFERENCE_SECONDS / min(_workload() for _ in range(3))


def normalised_seconds(seconds: float, info: dict) -> float | None:
    """``seconds`` of a solve whose ``info`` recorded a speed index, as seconds on the reference machine
    (None for a solve made before the index)."""
    index = info.get("speed")
    return seconds * index if index else None
