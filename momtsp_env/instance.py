"""A MOMTSP instance: one depot, n nodes, a team of agents, and the distances between them.

Coordinates are ``coords: (n+1, 2)`` float64 with the depot in row 0 and nodes in rows 1..n.
Distances are Euclidean in float64 unless the instance carries its own symmetric matrix
``dist: (n+1, n+1)`` (e.g. official TSPLIB distances).
"""

from __future__ import annotations

import numbers

import numpy as np

__all__ = ["Instance", "uniform", "euclidean_matrix", "check_count", "check_size", "MAX_DIST_BYTES"]


def euclidean_matrix(coords: np.ndarray) -> np.ndarray:
    """Pairwise Euclidean distances of ``coords: (m, 2)``; returns ``(m, m)`` float64."""
    diff = coords[:, None, :] - coords[None, :, :]
    return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))


#: the largest distance matrix an instance holds: float64 ``(n+1)^2`` of 2 GiB, ``n <= 16,383`` (building it from
#: coordinates peaks at about three times that, within the 8 GiB of the project's default settings)
MAX_DIST_BYTES = 2 * 2**30


def check_size(rows: int) -> None:
    """A ``ValueError`` before anything is allocated when ``rows`` points (the depot and ``n`` targets) need a
    distance matrix above :data:`MAX_DIST_BYTES`."""
    need = rows * rows * 8
    if need > MAX_DIST_BYTES:
        most = int((MAX_DIST_BYTES // 8) ** 0.5) - 1
        raise ValueError(
            f"{rows - 1:,} targets need a {need / 2**30:,.1f} GiB distance matrix ((n+1)^2 float64 values), over "
            f"the {MAX_DIST_BYTES / 2**30:.0f} GiB an instance may hold (at most {most:,} targets): split the "
            "site into areas, or cluster nearby targets into one stop"
        )


def check_count(value: object, what: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{what} must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{what} must be >= {minimum}, got {value}")
    return int(value)


class Instance:
    """An immutable MOMTSP instance.

    Args:
        coords: ``(n+1, 2)`` positions; row 0 is the depot, rows 1..n the nodes to visit.
        n_agents: number of agents, all starting and ending at the depot (>= 1).
        name: free label, e.g. ``"N20A2#0"`` or ``"berlin52-A4"``.
        dist: optional ``(n+1, n+1)`` symmetric, non-negative distance matrix with a zero
            diagonal; Euclidean distances of ``coords`` when omitted.

    Raises:
        ValueError: naming the offending value, for a wrong shape, NaN/inf, n < 1,
            n_agents < 1, or a malformed distance matrix.
    """

    __slots__ = ("coords", "n_agents", "name", "dist")
    coords: np.ndarray
    n_agents: int
    name: str
    dist: np.ndarray

    def __init__(
        self,
        coords: np.ndarray,
        n_agents: int,
        name: str = "",
        dist: np.ndarray | None = None,
    ) -> None:
        try:
            xy = np.array(coords, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"coords must be numeric, got {coords!r:.80}") from exc
        if xy.ndim != 2 or xy.shape[1] != 2:
            raise ValueError(f"coords must have shape (n+1, 2), got shape {xy.shape}")
        if xy.shape[0] < 2:
            raise ValueError(f"an instance needs the depot and at least one node (n >= 1), got n={xy.shape[0] - 1}")
        check_size(xy.shape[0])
        bad = np.flatnonzero(~np.isfinite(xy).all(axis=1))
        if bad.size:
            raise ValueError(f"coords must be finite, row {bad[0]} is {xy[bad[0]].tolist()}")
        n_agents = check_count(n_agents, "n_agents", 1)
        if dist is None:
            with np.errstate(over="ignore"):
                matrix = euclidean_matrix(xy)
            if not np.isfinite(matrix).all():
                i, j = np.argwhere(~np.isfinite(matrix))[0]
                raise ValueError(
                    f"coords are too large: the distance between rows {i} and {j} overflows float64 "
                    f"(largest |coordinate| {np.abs(xy).max():.3g}); rescale them"
                )
            if xy.shape[0] > 1 and not (matrix.sum(axis=1) < np.inf).all():
                raise ValueError("coords are too large: tour lengths overflow float64; rescale them")
        else:
            matrix = self._check_dist(dist, xy.shape[0])
        xy.setflags(write=False)
        matrix.setflags(write=False)
        object.__setattr__(self, "coords", xy)
        object.__setattr__(self, "n_agents", n_agents)
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "dist", matrix)

    @staticmethod
    def _check_dist(dist: np.ndarray, size: int) -> np.ndarray:
        try:
            matrix = np.array(dist, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"dist must be numeric, got {dist!r:.80}") from exc
        if matrix.shape != (size, size):
            raise ValueError(f"dist must have shape ({size}, {size}) to match coords, got {matrix.shape}")
        if not np.isfinite(matrix).all():
            i, j = np.argwhere(~np.isfinite(matrix))[0]
            raise ValueError(f"dist must be finite, dist[{i}, {j}] = {matrix[i, j]}")
        if (matrix < 0).any():
            i, j = np.argwhere(matrix < 0)[0]
            raise ValueError(f"dist must be non-negative, dist[{i}, {j}] = {matrix[i, j]}")
        if np.any(np.diag(matrix) != 0):
            i = int(np.flatnonzero(np.diag(matrix))[0])
            raise ValueError(f"dist must have a zero diagonal, dist[{i}, {i}] = {matrix[i, i]}")
        if not np.array_equal(matrix, matrix.T):
            i, j = np.argwhere(matrix != matrix.T)[0]
            raise ValueError(
                f"dist must be symmetric, dist[{i}, {j}] = {matrix[i, j]} but dist[{j}, {i}] = {matrix[j, i]}"
            )
        return matrix

    def __setattr__(self, key: str, value: object) -> None:
        raise AttributeError("Instance is immutable")

    @property
    def n(self) -> int:
        """Number of nodes to visit (the depot excluded)."""
        return self.coords.shape[0] - 1

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"Instance({label}n={self.n}, n_agents={self.n_agents})"

    def __reduce__(self):
        return (Instance, (self.coords, self.n_agents, self.name, self.dist))


def uniform(n: int, n_agents: int, seed: int | np.random.Generator | None = None, name: str = "") -> Instance:
    """Draw depot and ``n`` nodes uniformly in the unit square.

    The coordinates are ``numpy.random.default_rng(seed).random((n + 1, 2))`` (depot row 0), so the
    same seed gives the same instance everywhere in the project.
    """
    n = check_count(n, "n", 1)
    rng = np.random.default_rng(seed)
    return Instance(rng.random((n + 1, 2)), n_agents, name=name)
