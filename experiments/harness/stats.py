"""The statistics of every comparison the project prints: spread, paired tests, ranks and indicators.

Conventions of the fields the project serves, computed by the libraries that implement them (none by hand):
- per (set, method): mean, standard deviation and a 95 % bootstrap interval (``scipy.stats.bootstrap``,
  percentile method, seeded) of the per-instance normalized HV, and of the Gap to the best-known fronts;
- IGD+ and the additive epsilon to the best-known front (``moocore``), both in the space where the HV is
  taken: each objective divided by the set's reference point;
- a paired Wilcoxon signed-rank test (``scipy.stats.wilcoxon``, two-sided) of per-instance HV against a
  named baseline on the instances both solved, Holm's correction over the whole table
  (``statsmodels``), the median paired difference as the effect, printed as ``+`` (the row's HV is
  higher: better), ``-`` (lower) or ``≈`` (not significant at :data:`ALPHA` after the correction);
- the Friedman test (``scipy.stats.friedmanchisquare``) and average ranks (1 = the highest HV, ties
  averaged) over the methods of a table, on the instances every one of them solved, and the Nemenyi
  post-hoc p-values (``scikit_posthocs``) that the critical-difference diagram draws.

A comparison on fewer than :data:`MIN_PAIRED` instances gives its n and no p-value and no marker.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import moocore
import numpy as np
import scipy.stats
from statsmodels.stats.multitest import multipletests

__all__ = [
    "ALPHA",
    "MIN_PAIRED",
    "Spread",
    "Paired",
    "Ranking",
    "spread",
    "gap_spread",
    "paired_test",
    "holm",
    "mark_all",
    "ranking",
    "indicators",
    "common_names",
]

#: the significance level of every marker, after Holm's correction
ALPHA = 0.05
#: the fewest paired instances a test is made on (below: n printed, no p-value, no marker)
MIN_PAIRED = 5
#: bootstrap resamples and the seed of every interval (the same data give the same interval)
RESAMPLES = 2000
SEED = 0


@dataclass(frozen=True)
class Spread:
    """Mean, sample standard deviation and 95 % bootstrap interval of the mean of ``n`` values (std and
    interval NaN for fewer than 2)."""

    n: int
    mean: float
    std: float
    low: float
    high: float

    def cell(self, spec: str = ".4f") -> str:
        """``mean ± std`` (the mean alone for one value)."""
        if self.n == 0:
            return ""
        if not math.isfinite(self.std):
            return format(self.mean, spec)
        return f"{format(self.mean, spec)} ± {format(self.std, spec)}"


def _interval(data: tuple[np.ndarray, ...], statistic, value: float) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of ``statistic`` over the instances (paired across ``data``); a
    sample without variation gives ``(value, value)``."""
    if len(data[0]) < 2:
        return math.nan, math.nan
    if all(np.ptp(d) == 0 for d in data):
        return value, value
    res = scipy.stats.bootstrap(
        data,
        statistic,
        paired=True,
        vectorized=True,
        n_resamples=RESAMPLES,
        confidence_level=0.95,
        method="percentile",
        rng=np.random.default_rng(SEED),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def spread(values: Sequence[float]) -> Spread:
    """:class:`Spread` of ``values`` (one per instance)."""
    x = np.asarray(values, dtype=np.float64)
    if len(x) == 0:
        return Spread(0, math.nan, math.nan, math.nan, math.nan)
    mean = float(x.mean())
    std = float(x.std(ddof=1)) if len(x) > 1 else math.nan
    low, high = _interval((x,), lambda a, axis=-1: np.mean(a, axis=axis), mean)
    return Spread(len(x), mean, std, low, high)


def gap_spread(hv: Sequence[float], best_hv: Sequence[float]) -> Spread:
    """The Gap (%) of the mean HV to the mean best-known HV (the paper's Gap: ``100 (mean best - mean hv) /
    mean best``), the standard deviation of the per-instance gaps, and the bootstrap interval of the Gap
    (instances resampled, each with its best-known HV)."""
    h, b = np.asarray(hv, dtype=np.float64), np.asarray(best_hv, dtype=np.float64)
    if len(h) == 0:
        return Spread(0, math.nan, math.nan, math.nan, math.nan)
    if (b <= 0).any():
        raise ValueError(f"gap_spread needs positive best-known HVs, got {b[b <= 0][:3].tolist()}")

    def gap(a, c, axis=-1):
        return 100.0 * (np.mean(c, axis=axis) - np.mean(a, axis=axis)) / np.mean(c, axis=axis)

    value = float(gap(h, b))
    per = 100.0 * (b - h) / b
    std = float(per.std(ddof=1)) if len(h) > 1 else math.nan
    low, high = _interval((h, b), gap, value)
    return Spread(len(h), value, std, low, high)


def common_names(samples: Sequence[Mapping[str, float]]) -> list[str]:
    """The instance names every sample holds, in the first one's order."""
    if not samples:
        return []
    rest = [set(s) for s in samples[1:]]
    return [k for k in samples[0] if all(k in r for r in rest)]


@dataclass(frozen=True)
class Paired:
    """A row against a baseline on the ``n`` instances both solved: the median of (row - baseline) HV,
    the two-sided Wilcoxon p-value (None below :data:`MIN_PAIRED`), Holm's adjusted p-value over its table
    (:func:`mark_all`) and the marker."""

    method: str
    baseline: str
    set_name: str
    n: int
    median_diff: float
    mean_diff: float
    p: float | None
    p_holm: float | None = None

    @property
    def marker(self) -> str:
        """``+`` (the row's HV higher), ``-`` (lower), ``≈`` (no difference at :data:`ALPHA` after Holm),
        ``""`` (too few instances, or not yet corrected)."""
        if self.p_holm is None:
            return ""
        if self.p_holm >= ALPHA:
            return "≈"
        direction = self.median_diff if self.median_diff != 0 else self.mean_diff
        return "+" if direction > 0 else "-" if direction < 0 else "≈"

    def cell(self) -> str:
        """What a table prints: ``+ Δ=+0.0012 (p=0.003, n=20)`` (Δ the median paired HV difference, p Holm's);
        ``n=3`` alone below :data:`MIN_PAIRED`."""
        if self.p_holm is None:
            return f"n={self.n}"
        return f"{self.marker} Δ={self.median_diff:+.2g} (p={self.p_holm:.2g}, n={self.n})"


def paired_test(
    method: str, baseline: str, set_name: str, row: Mapping[str, float], base: Mapping[str, float]
) -> Paired:
    """Wilcoxon signed-rank test of ``row``'s per-instance HV (by instance name) against ``base``'s on the
    instances both hold. Identical samples (every difference zero) give p = 1."""
    names = common_names([row, base])
    a = np.array([row[k] for k in names], dtype=np.float64)
    b = np.array([base[k] for k in names], dtype=np.float64)
    d = a - b
    median = float(np.median(d)) if len(d) else math.nan
    mean = float(np.mean(d)) if len(d) else math.nan
    if len(d) < MIN_PAIRED:
        return Paired(method, baseline, set_name, len(d), median, mean, None)
    if not np.any(d):
        return Paired(method, baseline, set_name, len(d), median, mean, 1.0)
    p = float(scipy.stats.wilcoxon(a, b, alternative="two-sided").pvalue)
    return Paired(method, baseline, set_name, len(d), median, mean, p)


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (``statsmodels``' ``multipletests(method="holm")``)."""
    if not len(pvalues):
        return []
    return [float(p) for p in multipletests(np.asarray(pvalues, dtype=np.float64), method="holm")[1]]


def mark_all(tests: Sequence[Paired]) -> list[Paired]:
    """``tests`` with Holm's correction over all of them that carry a p-value (one table's)."""
    carried = [i for i, t in enumerate(tests) if t.p is not None]
    adjusted = dict(zip(carried, holm([tests[i].p for i in carried])))
    return [
        Paired(t.method, t.baseline, t.set_name, t.n, t.median_diff, t.mean_diff, t.p, adjusted.get(i))
        for i, t in enumerate(tests)
    ]


@dataclass(frozen=True)
class Ranking:
    """Average ranks (1 = the highest HV) of ``methods`` over the ``n`` instances all of them solved, the
    Friedman statistic and p-value (None with fewer than 3 methods or :data:`MIN_PAIRED` instances), and
    the Nemenyi post-hoc p-values (``methods`` x ``methods``; None where Friedman's is)."""

    methods: list[str]
    n: int
    ranks: dict[str, float]
    statistic: float | None
    p: float | None
    nemenyi: np.ndarray | None


def ranking(samples: Mapping[str, Mapping[str, float]]) -> Ranking:
    """:class:`Ranking` of the methods of ``samples`` (method -> instance name -> HV) on their common instances."""
    methods = list(samples)
    names = common_names([samples[m] for m in methods])
    if not methods or not names:
        return Ranking(methods, 0, {}, None, None, None)
    hv = np.array([[samples[m][k] for m in methods] for k in names], dtype=np.float64)  # (instances, methods)
    ranks = scipy.stats.rankdata(-hv, axis=1).mean(axis=0)
    out = {m: float(r) for m, r in zip(methods, ranks)}
    if len(methods) < 3 or len(names) < MIN_PAIRED:
        return Ranking(methods, len(names), out, None, None, None)
    if np.all(hv == hv[:, :1]):  # every method the same on every instance: nothing to tell apart
        return Ranking(methods, len(names), out, 0.0, 1.0, np.ones((len(methods), len(methods))))
    test = scipy.stats.friedmanchisquare(*hv.T)
    import scikit_posthocs

    nemenyi = scikit_posthocs.posthoc_nemenyi_friedman(hv).to_numpy(dtype=np.float64)
    return Ranking(methods, len(names), out, float(test.statistic), float(test.pvalue), nemenyi)


def indicators(points: np.ndarray, best: np.ndarray, ref: Sequence[float]) -> tuple[float, float]:
    """IGD+ and additive epsilon of ``points: (k, 2)`` to the best-known front ``best: (b, 2)``, both divided by
    the reference point ``ref`` first (the space of the normalized HV); 0 where ``points`` hold ``best``."""
    scale = np.asarray(ref, dtype=np.float64)
    p, b = np.asarray(points, dtype=np.float64) / scale, np.asarray(best, dtype=np.float64) / scale
    if len(p) == 0 or len(b) == 0:
        raise ValueError(f"indicators need non-empty fronts, got {len(p)} points and {len(b)} best-known points")
    return float(moocore.igd_plus(p, ref=b)), float(moocore.epsilon_additive(p, ref=b))
