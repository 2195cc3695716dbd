"""The pictures of a comparison: critical-difference diagrams (Demšar 2006; drawn by ``scikit_posthocs``), the
paired HV differences against a baseline (boxes), empirical attainment function differences (López-Ibáñez, Paquete and Stützle; computed by ``moocore``, drawn in
the style of the ``eafplot`` tools) and performance profiles (Dolan and Moré).

Fronts enter in the space of the normalized HV: each objective divided by the set's reference point, so the
instances of a set are runs of one picture.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.cm
import matplotlib.collections
import matplotlib.colors
import matplotlib.patches
import matplotlib.transforms
import numpy as np

from momtsp_env.plotting import save_figure

from experiments.harness.plots import figure
from experiments.harness.stats import ALPHA, MIN_PAIRED, Ranking, tie_free_differences

__all__ = [
    "critical_difference",
    "cd_diagram",
    "attainment",
    "eaf_difference",
    "delta_boxes",
    "profile",
    "performance_profile",
]


def critical_difference(n_methods: int, n_instances: int, alpha: float = ALPHA) -> float:
    """Nemenyi's critical difference of average ranks: ``q_alpha sqrt(k (k + 1) / (6 N))``, ``q_alpha`` the
    studentized range quantile (``scipy.stats.studentized_range``) over sqrt(2)."""
    import scipy.stats

    q = scipy.stats.studentized_range.ppf(1 - alpha, n_methods, math.inf) / math.sqrt(2)
    return float(q * math.sqrt(n_methods * (n_methods + 1) / (6.0 * n_instances)))


def cd_diagram(rank: Ranking, path: Path, title: str) -> Path:
    """The critical-difference diagram of ``rank`` (its Nemenyi p-values link the rows it cannot tell apart)."""
    import pandas as pd
    import scikit_posthocs

    if rank.nemenyi is None:
        raise ValueError(
            f"{title}: no post-hoc test to draw ({len(rank.methods)} rows, {rank.n} instances; a CD "
            f"diagram needs 3 rows and {MIN_PAIRED} instances)"
        )
    sig = pd.DataFrame(rank.nemenyi, index=rank.methods, columns=rank.methods)
    fig = figure(7.5, 1.2 + 0.28 * len(rank.methods))
    ax = fig.add_subplot(1, 1, 1)
    scikit_posthocs.critical_difference_diagram(
        pd.Series(rank.ranks), sig, ax=ax, alpha=ALPHA, label_props={"fontsize": 7}
    )
    # the critical difference as a bar of its own, clear above the rank axis's numbers (not on them)
    cd = critical_difference(len(rank.methods), rank.n)
    start = min(rank.ranks.values())
    above = matplotlib.transforms.blended_transform_factory(ax.transData, ax.transAxes)
    ax.plot([start, start + cd], [1.16, 1.16], color="black", lw=1.5, transform=above, clip_on=False)
    for x in (start, start + cd):
        ax.plot([x, x], [1.14, 1.18], color="black", lw=1.0, transform=above, clip_on=False)
    ax.text(start + cd + 0.1, 1.16, f"CD = {cd:.2f}", ha="left", va="center", fontsize=7, transform=above)
    ax.set_title(
        f"{title}: average rank by HV (1 = best), n = {rank.n}; Friedman p = {rank.p:.2g}; bars join rows "
        f"Nemenyi does not separate (α = {ALPHA})",
        fontsize=8,
        pad=40,
    )
    return save_figure(fig, path)


def _stacked(fronts: Sequence[np.ndarray], ref: Sequence[float]) -> np.ndarray:
    """``(K, 3)``: every front divided by ``ref``, the third column its run (1, 2, ...)."""
    scale = np.asarray(ref, dtype=np.float64)
    return np.concatenate(
        [
            np.column_stack([np.asarray(f, dtype=np.float64) / scale, np.full(len(f), i + 1.0)])
            for i, f in enumerate(fronts)
        ]
    )


def attainment(fronts: Sequence[np.ndarray], percentile: float, ref: Sequence[float] = (1.0, 1.0)) -> np.ndarray:
    """The points of the ``percentile`` % attainment surface of the runs ``fronts`` (``moocore.eaf``), in
    the space divided by ``ref``; level 1 of one run is that run's non-dominated set."""
    import moocore

    data = _stacked(fronts, ref)
    surface = moocore.eaf(data[:, :2], data[:, 2], percentiles=[percentile])
    return surface[:, :2]


def _stairs(ax, points: np.ndarray, limit: tuple[float, float], **style) -> None:
    """An attainment surface as the staircase it bounds, from the top edge ``limit[1]`` to the right one ``limit[0]``."""
    pts = points[np.argsort(points[:, 0])]
    xs, ys = [pts[0, 0]], [limit[1]]
    for i, (px, py) in enumerate(pts):
        xs += [px, pts[i + 1, 0] if i + 1 < len(pts) else limit[0]]
        ys += [py, py]
    ax.plot(xs, ys, **style)


def eaf_difference(
    a: Sequence[np.ndarray],
    b: Sequence[np.ndarray],
    ref: Sequence[float],
    labels: tuple[str, str],
    path: Path,
    title: str,
) -> Path:
    """The EAF difference plot of the runs ``a`` and ``b`` (one front each per instance, same instances): left,
    where ``a`` attains more often than ``b`` (darker: by more); right, the reverse; both with the grand best
    and grand worst attainment surfaces of all runs (``moocore.eafdiff``, ``moocore.eaf``)."""
    import moocore

    if len(a) != len(b) or not len(a):
        raise ValueError(f"an EAF difference needs the same instances on both sides, got {len(a)} and {len(b)} fronts")
    x, y = _stacked(a, ref), _stacked(b, ref)
    rects = moocore.eafdiff(x, y, rectangles=True)
    both = np.concatenate([x[:, :2], y[:, :2]])
    low, high = both.min(axis=0), both.max(axis=0)
    pad = 0.05 * (high - low)
    limit = (float(high[0] + pad[0]), float(high[1] + pad[1]))
    union = list(a) + list(b)
    best = attainment(union, 100.0 / len(union), ref)
    worst = attainment(union, 100.0, ref)
    fig = figure(10.0, 4.4)
    for k, (sign, name) in enumerate(((1, labels[0]), (-1, labels[1]))):
        ax = fig.add_subplot(1, 2, k + 1)
        shown = rects[sign * rects[:, 4] > 0]
        boxes = [
            matplotlib.patches.Rectangle((x1, y1), min(x2, limit[0]) - x1, min(y2, limit[1]) - y1)
            for x1, y1, x2, y2 in shown[:, :4]
        ]
        shade = matplotlib.colormaps["Greys"](0.15 + 0.85 * np.abs(shown[:, 4]) / len(a))
        ax.add_collection(matplotlib.collections.PatchCollection(boxes, facecolors=shade, linewidths=0))
        _stairs(ax, best, limit, color="black", lw=0.8, ls="--", label="grand best")
        _stairs(ax, worst, limit, color="black", lw=0.8, label="grand worst")
        ax.set_xlim(low[0] - pad[0], limit[0])
        ax.set_ylim(low[1] - pad[1], limit[1])
        ax.set_xlabel("f1 / reference f1 (total length)")
        ax.set_ylabel("f2 / reference f2 (makespan)")
        ax.set_title(f"{name} attains more often", fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    key = matplotlib.cm.ScalarMappable(
        norm=matplotlib.colors.Normalize(0.0, 1.0),
        cmap=matplotlib.colors.LinearSegmentedColormap.from_list(
            "shares", matplotlib.colormaps["Greys"](np.linspace(0.15, 1.0, 64))
        ),
    )
    bar = fig.colorbar(key, ax=fig.axes, fraction=0.025, pad=0.02)
    bar.set_label("difference in the share of instances attaining there", fontsize=7)
    bar.ax.tick_params(labelsize=7)
    fig.suptitle(
        f"{title}: EAF difference over {len(a)} instances; each instance's front is one run of the EAF "
        "(the runs are instances, not seeds)",
        fontsize=9,
    )
    return save_figure(fig, path)


def delta_boxes(samples: Mapping[str, Mapping[str, float]], baseline: str, path: Path, title: str) -> Path:
    """Per method of ``samples`` (method -> instance name -> HV) but ``baseline``: the paired differences of HV
    against ``baseline`` on the instances both solved (ties 0, :func:`~experiments.harness.stats.tie_free_differences`)
    as a box with every instance's point, methods ordered by their median difference."""
    if baseline not in samples:
        raise ValueError(f"{title}: no row {baseline!r} to take the differences to")
    base = samples[baseline]
    deltas = {}
    for m, hv in samples.items():
        names = sorted(k for k in hv if k in base and m != baseline)
        if names:
            deltas[m] = tie_free_differences(np.array([hv[k] for k in names]), np.array([base[k] for k in names]))
    if not deltas:
        raise ValueError(f"{title}: no row shares an instance with {baseline!r}")
    order = sorted(deltas, key=lambda m: float(np.median(deltas[m])))
    fig = figure(7.5, 1.0 + 0.32 * len(order))
    ax = fig.add_subplot(1, 1, 1)
    ax.boxplot(
        [deltas[m] for m in order],
        orientation="horizontal",
        widths=0.6,
        showfliers=False,
        medianprops={"color": "black"},
    )
    jitter = np.random.default_rng(0)
    for i, m in enumerate(order):
        ax.scatter(deltas[m], i + 1 + jitter.uniform(-0.18, 0.18, len(deltas[m])), s=6, alpha=0.5, color=f"C{i % 10}")
    ax.axvline(0.0, color="grey", lw=0.8, ls="--")
    ax.set_yticks(range(1, len(order) + 1), [f"{m} (n={len(deltas[m])})" for m in order], fontsize=7)
    ax.set_xlabel(f"HV - {baseline}'s HV, per instance (> 0: ahead of {baseline})", fontsize=8)
    ax.set_title(f"{title}: paired HV differences against {baseline}", fontsize=9)
    ax.grid(axis="x", alpha=0.3)
    return save_figure(fig, path)


def _ratios(hv: Mapping[str, Mapping[str, float]], best_hv: Mapping[str, float]) -> np.ndarray:
    """``(methods, instances)`` performance ratios on the instances of ``best_hv`` that every method solved: a
    method's cost on an instance is ``best_hv / hv`` (1 on the best-known front; ``1 / (1 - Gap best / 100)``),
    its ratio that cost over the best method's (inf where its HV is 0)."""
    methods = list(hv)
    names = [k for k in best_hv if all(k in hv[m] for m in methods)]
    if not names:
        raise ValueError(f"no instance that every method solved: {methods}")
    h = np.array([[hv[m][k] for k in names] for m in methods], dtype=np.float64)
    with np.errstate(divide="ignore"):
        cost = np.array([best_hv[k] for k in names]) / h
    return cost / cost.min(axis=0)


def profile(
    hv: Mapping[str, Mapping[str, float]], best_hv: Mapping[str, float], taus: np.ndarray
) -> dict[str, np.ndarray]:
    """Performance profiles (Dolan and Moré) of the methods ``hv`` (method -> instance -> HV): per method and
    ``tau`` the share of instances whose ratio (:func:`_ratios`) is at most ``tau``."""
    ratio = _ratios(hv, best_hv)
    return {m: (ratio[i][:, None] <= taus[None, :]).mean(axis=0) for i, m in enumerate(hv)}


def performance_profile(
    hv: Mapping[str, Mapping[str, float]], best_hv: Mapping[str, float], path: Path, title: str
) -> Path:
    """The performance profiles of :func:`profile`, tau from 1 to past the largest finite ratio."""
    ratio = _ratios(hv, best_hv)
    finite = ratio[np.isfinite(ratio)]
    taus = np.linspace(1.0, max(float(finite.max()) * 1.02, 1.001), 800)
    curves = profile(hv, best_hv, taus)
    fig = figure(7.0, 4.2)
    ax = fig.add_axes((0.09, 0.13, 0.58, 0.78))
    for i, (m, rho) in enumerate(curves.items()):
        ax.step(taus, rho, where="post", color=f"C{i % 10}", ls="-" if i < 10 else "--", label=m, lw=1.2)
    ax.set_xlabel("τ (HV cost ratio to the best method of the instance)")
    ax.set_ylabel("share of instances within τ")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3, which="both")
    ax.set_title(f"{title}: performance profiles over {ratio.shape[1]} instances", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    return save_figure(fig, path)
