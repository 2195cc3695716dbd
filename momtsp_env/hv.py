"""The one hypervolume module: every front in the project is scored here.

All objectives are minimised. ``hypervolume(points, ref)`` is the Lebesgue measure of the region
dominated by ``points`` and bounded by ``ref``; the volume itself is computed by moocore (the
library behind pymoo's HV). ``normalized_hv`` divides by ``prod(ref)`` (ideal point at the origin,
as PMOCO, CNH and WE-CA normalise), giving values in [0, 1] for non-negative objectives.

Documented results for edge cases:

- points on or beyond the reference point in any objective add nothing; an empty front, or one
  that no point of which dominates ``ref``, has HV 0;
- NaN or infinite values, a wrong shape, or a non-finite ``ref`` raise ``ValueError``.
"""

from __future__ import annotations

import re

from collections.abc import Iterable

import moocore

import numpy as np

__all__ = [
    "TIE_RTOL",
    "tied",
    "REFERENCE_POINTS",
    "PAPER_CONFIGS",
    "extended_reference_point",
    "clearly_dominated",
    "non_dominated",
    "pareto_front",
    "hypervolume",
    "normalized_hv",
    "mean_normalized_hv",
    "gap",
    "reference_point",
    "standard_reference_point",
]

#: The paper's HV reference points per configuration (f1 total length, f2 makespan).
REFERENCE_POINTS: dict[str, tuple[float, float]] = {
    "N20A2": (7.0, 6.0),
    "N50A3": (14.0, 11.0),
    "N100A4": (29.0, 20.0),
    "N100A6": (40.0, 21.0),
    "N150A4": (43.0, 32.0),
    "N150A6": (49.0, 29.0),
    "N200A4": (57.0, 41.0),
    "N200A6": (62.0, 37.0),
    # beyond the paper (issue 27): extended_reference_point(n, n_agents), the rule fitted to the eight above
    "N500A10": (162.0, 79.0),
    "N1000A20": (374.0, 131.0),
}
#: the configurations whose reference points the paper gives (the fit of :func:`extended_reference_point`)
PAPER_CONFIGS = ("N20A2", "N50A3", "N100A4", "N100A6", "N150A4", "N150A6", "N200A4", "N200A6")


def extended_reference_point(n: int, n_agents: int) -> tuple[float, float]:
    """The reference point of a configuration the paper does not give: per objective the power law
    ``c * n**b * n_agents**d`` fitted by least squares in log space to the paper's eight points
    (:data:`PAPER_CONFIGS`; the fit is within 20 % of each of them), rounded up to an integer as the
    paper's are. The exponents come out as n^0.78 A^0.43 for f1 and n^0.89 A^-0.15 for f2. The objectives
    of good fronts grow about as sqrt(n) (f1) and sqrt(n) / A (f2), more slowly than these points, so the
    normalized HV of every reasonable front comes closer to 1 as n grows and gaps in HV shrink with it:
    compare gaps within one configuration, not across sizes."""
    configs = np.array([[float(name[1:].split("A")[0]), float(name.split("A")[1])] for name in PAPER_CONFIGS])
    design = np.column_stack([np.ones(len(configs)), np.log(configs)])
    target = np.log(np.array([REFERENCE_POINTS[name] for name in PAPER_CONFIGS]))
    coef = np.linalg.lstsq(design, target, rcond=None)[0]  # (3, 2): log c, b, d per objective
    f1, f2 = np.ceil(np.exp(np.array([1.0, np.log(n), np.log(n_agents)]) @ coef))
    return float(f1), float(f2)


def _as_points(points: object, dims: int | None = None) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim == 1 and pts.size == 0:
        pts = pts.reshape(0, dims or 2)
    if pts.ndim != 2:
        raise ValueError(f"points must have shape (k, m), got shape {pts.shape}")
    if dims is not None and pts.shape[1] != dims:
        raise ValueError(f"points have {pts.shape[1]} objectives but the reference point has {dims}")
    if not np.isfinite(pts).all():
        row = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
        raise ValueError(f"points must be finite, row {row} is {pts[row].tolist()}")
    return pts


def _as_ref(ref: object) -> np.ndarray:
    r = np.asarray(ref, dtype=np.float64)
    if r.ndim != 1 or r.size < 2:
        raise ValueError(f"ref must be a vector of at least 2 objectives, got shape {r.shape}")
    if not np.isfinite(r).all():
        raise ValueError(f"ref must be finite, got {r.tolist()}")
    return r


#: objective values equal within this relative tolerance are ties in :func:`non_dominated` (the same
#: route summed in another order differs in the last bits)
TIE_RTOL = 1e-9


def tied(a, b, rtol: float = TIE_RTOL) -> np.ndarray:
    """``a`` and ``b`` equal within ``rtol`` (relative: ``|a - b| <= rtol max(|a|, |b|)``; an infinite sentinel
    ties with nothing): the project's one rule for "equal", of objectives here and of HVs in the statistics
    (:mod:`experiments.harness.stats`)."""
    a, b = np.asarray(a), np.asarray(b)
    with np.errstate(invalid="ignore"):  # the sentinel: inf - inf, 0 * inf
        return (np.abs(a - b) <= rtol * np.maximum(np.abs(a), np.abs(b))) & np.isfinite(a) & np.isfinite(b)


def non_dominated(points: object, rtol: float = TIE_RTOL) -> np.ndarray:
    """Indices of the non-dominated points of ``points: (k, m)``, ties kept once.

    Values within ``rtol`` (relative) of each other count as equal: of points tied in every
    objective one is kept, and a point tied in some objectives and worse in another is dominated
    (``rtol=0``: the exact rule). Sorted by the first objective ascending (then the following
    ones), so ``points[non_dominated(points)]`` is the front in plotting order.
    """
    pts = _as_points(points)
    if len(pts) == 0:
        return np.zeros(0, dtype=np.int64)
    order = np.lexsort(pts.T[::-1])
    sorted_pts = pts[order]
    if pts.shape[1] == 2:
        return order[_front_2d(sorted_pts, rtol)]
    keep: list[int] = []
    for i, p in enumerate(sorted_pts):
        not_worse = np.all((sorted_pts <= p) | tied(sorted_pts, p, rtol), axis=1)
        better = np.any((sorted_pts < p) & ~tied(sorted_pts, p, rtol), axis=1)
        duplicate = any(np.all(tied(sorted_pts[j], p, rtol)) for j in keep)
        if not np.any(not_worse & better) and not duplicate:
            keep.append(i)
    return order[np.asarray(keep, dtype=np.int64)]


def _front_2d(sorted_pts: np.ndarray, rtol: float) -> np.ndarray:
    """Positions of the front in ``sorted_pts: (k, 2)`` (sorted by f1, then f2): runs of f1 tied to
    their neighbour act as one f1 with their lowest f2 (the first such point of the run); a run's
    point is kept iff its f2 is below, and not tied with, every f2 kept before."""
    f1, f2 = sorted_pts[:, 0], sorted_pts[:, 1]
    new_run = np.ones(len(f1), dtype=bool)
    new_run[1:] = ~tied(f1[1:], f1[:-1], rtol)
    starts = np.flatnonzero(new_run)
    lowest = _run_minima(f2, starts)
    low = f2[lowest]
    before = np.minimum.accumulate(np.concatenate(([np.inf], low[:-1])))
    # clearly above an earlier run's f2: dominated by that point (vectorised); the rest in order
    maybe = lowest[(low < before) | tied(low, before, rtol)]
    keep, best = [int(maybe[0])], float(f2[maybe[0]])  # the first run is always on the front
    for i, v in zip(maybe[1:].tolist(), f2[maybe[1:]].tolist()):
        if v < best and best - v > rtol * max(abs(v), abs(best)):  # tied's rule, on Python floats (a hot loop)
            keep.append(i)
            best = v
    return np.asarray(keep, dtype=np.int64)


def _run_minima(values: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Position of the first lowest value in each run ``values[starts[r]:starts[r + 1]]``."""
    if len(starts) == len(values):  # no tied f1: every run is one point
        return starts
    run = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, len(values))))
    at_min = np.flatnonzero(values == np.minimum.reduceat(values, starts)[run])
    _, first = np.unique(run[at_min], return_index=True)
    return at_min[first]


def clearly_dominated(points: object, margin: float = 1e-7) -> np.ndarray:
    """``(k,)`` bool: the points of ``points: (k, 2)`` (non-negative) that another point beats by more than
    ``margin`` (relative) in both objectives. Objectives summed in another order differ by far less than
    ``margin``, so such a point is dominated however it is re-scored: a cheap pre-filter before an exact
    one (O(k log k))."""
    pts = _as_points(points, 2)
    if pts.shape[1] != 2:
        raise ValueError(f"clearly_dominated takes 2 objectives, got {pts.shape[1]}")
    if len(pts) < 2:
        return np.zeros(len(pts), dtype=bool)
    order = np.argsort(pts[:, 0], kind="stable")
    f1, f2 = pts[order, 0], pts[order, 1]
    lowest = np.minimum.accumulate(np.concatenate(([np.inf], f2)))  # lowest[p]: min f2 of the first p points
    better_f1 = np.searchsorted(f1, f1 * (1 - margin), side="left")  # the points with clearly smaller f1
    out = np.zeros(len(pts), dtype=bool)
    out[order] = lowest[better_f1] < f2 * (1 - margin)
    return out


def pareto_front(points: object) -> np.ndarray:
    """The non-dominated points of ``points: (k, m)``, unique, sorted by f1 ascending."""
    pts = _as_points(points)
    return pts[non_dominated(pts)]


def hypervolume(points: object, ref: object) -> float:
    """Hypervolume of ``points: (k, m)`` (minimisation) with respect to ``ref: (m,)``."""
    r = _as_ref(ref)
    pts = _as_points(points, dims=r.size)
    inside = pts[np.all(pts < r, axis=1)]
    if len(inside) == 0:
        return 0.0
    return float(moocore.hypervolume(inside, ref=r))


def normalized_hv(points: object, ref: object) -> float:
    """``hypervolume(points, ref) / prod(ref)``; ``ref`` must be positive."""
    r = _as_ref(ref)
    if (r <= 0).any():
        raise ValueError(f"normalized HV needs a positive reference point, got {r.tolist()}")
    return hypervolume(points, r) / float(np.prod(r))


def mean_normalized_hv(fronts: Iterable[object], ref: object) -> float:
    """Mean of :func:`normalized_hv` over the per-instance fronts of a dataset."""
    values = [normalized_hv(front, ref) for front in fronts]
    if not values:
        raise ValueError("mean_normalized_hv needs at least one front")
    return float(np.mean(values))


def standard_reference_point(name: str) -> tuple[float, float] | None:
    """The reference point of :data:`REFERENCE_POINTS` for the standard configuration a name starts with
    (``"N50A3"``, ``"N50A3 fail@25%"``, ``"N20A2_custom"``, ``"N100A4#7"``), else None. The one look-up of a
    set's or a run's reference point by its name."""
    match = re.match(r"N\d+A\d+", name)
    return REFERENCE_POINTS.get(match.group(0)) if match else None


def reference_point(points: object, *, round_up: bool = True) -> tuple[float, float]:
    """The paper's rule where no reference point is given: 1.1 x the largest value of each objective
    over ``points: (k, 2)`` (every method's solutions), rounded up to an integer unless ``round_up`` is False."""
    pts = _as_points(points, 2)
    if len(pts) == 0:
        raise ValueError("a reference point needs at least one point")
    ref = 1.1 * pts.max(axis=0)
    f1, f2 = np.ceil(ref) if round_up else ref
    return float(f1), float(f2)


def gap(hv: float, hv_best: float) -> float:
    """Relative HV gap in percent, ``100 * (hv_best - hv) / hv_best`` (the paper's Gap)."""
    if not np.isfinite(hv) or not np.isfinite(hv_best):
        raise ValueError(f"gap needs finite HVs, got hv={hv}, hv_best={hv_best}")
    if hv_best <= 0:
        raise ValueError(f"gap needs a positive best HV, got {hv_best}")
    return 100.0 * (hv_best - hv) / hv_best
