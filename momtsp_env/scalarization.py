"""Preferences and the two scalarisations used across the project.

A preference ``lam = (lam_1, lam_2)`` weighs f1 (total length) against f2 (makespan). It must be two
finite, non-negative numbers, not both zero, and is normalised to sum 1.

- Tchebycheff: ``g(F) = max_j lam_j * |F_j - z_j|`` with ideal point ``z`` (paper eq. 1).
- Weighted sum: ``g(F) = sum_j lam_j * F_j``.

Both are to be *minimised*; both accept batches (``F: (..., 2)``, ``lam: (..., 2)``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["normalize_preference", "uniform_preferences", "tchebycheff", "weighted_sum", "pick"]


def normalize_preference(preference: object) -> np.ndarray:
    """Check a preference and return it normalised to sum 1, shape ``(2,)`` float64.

    Raises:
        ValueError: if it is not two finite numbers, has a negative entry, or is all zeros.
    """
    try:
        lam = np.asarray(preference, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"preference must be two numbers, got {preference!r}") from exc
    if lam.shape != (2,):
        raise ValueError(f"preference must be two numbers (w_total, w_makespan), got shape {lam.shape}")
    if not np.isfinite(lam).all():
        raise ValueError(f"preference must be finite, got {lam.tolist()}")
    if (lam < 0).any():
        raise ValueError(f"preference entries must be non-negative, got {lam.tolist()}")
    if lam.max() == 0:
        raise ValueError(f"preference must not be all zeros, got {lam.tolist()}")
    lam = lam / lam.max()  # first: the sum of two huge entries would overflow
    return lam / lam.sum()


def uniform_preferences(count: int = 101) -> np.ndarray:
    """``count`` evenly spaced preferences ``(i/(count-1), 1 - i/(count-1))``, shape ``(count, 2)``."""
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    w = np.linspace(0.0, 1.0, count) if count > 1 else np.array([0.5])
    return np.stack([w, 1.0 - w], axis=-1)


def tchebycheff(objectives: np.ndarray, preference: np.ndarray, ideal: np.ndarray | None = None) -> np.ndarray:
    """Tchebycheff value ``max_j lam_j |F_j - z_j|``; ``objectives: (..., 2)`` -> ``(...)``."""
    f = np.asarray(objectives, dtype=np.float64)
    z = np.zeros(2) if ideal is None else np.asarray(ideal, dtype=np.float64)
    return np.max(np.asarray(preference) * np.abs(f - z), axis=-1)


def weighted_sum(objectives: np.ndarray, preference: np.ndarray) -> np.ndarray:
    """Weighted sum ``sum_j lam_j F_j``; ``objectives: (..., 2)`` -> ``(...)``."""
    return np.sum(np.asarray(preference) * np.asarray(objectives, dtype=np.float64), axis=-1)


def pick(points: np.ndarray, preference: object) -> int:
    """Index of the front member a Tchebycheff preference picks, the project's one pick rule:
    ``min_i max_j w_j (f_ij - z_j) / r_j`` with ``z`` the front's ideal point and ``r`` its range per
    objective (1 where a range is 0); ties: the smaller weighted sum of the normalised objectives
    (an absent weight counts 1e-9), then the lower index. ``(1, 0)`` picks the shortest total,
    ``(0, 1)`` the shortest makespan. ``points: (k, 2)``."""
    w = normalize_preference(preference)
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0:
        raise ValueError(f"a front to pick from must be (k >= 1, 2) objective vectors, got shape {pts.shape}")
    ideal = pts.min(axis=0)
    span = np.where(pts.max(axis=0) > ideal, pts.max(axis=0) - ideal, 1.0)
    normed = (pts - ideal) / span
    g = np.max(normed * w, axis=1)
    return int(np.lexsort((normed @ np.where(w > 0, w, 1e-9), g))[0])
