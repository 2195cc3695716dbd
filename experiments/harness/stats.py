"""The statistics of every comparison the project prints: spread, paired tests, ranks and indicators.

Conventions of the fields the project serves, computed by the libraries that implement them (none by hand):
- **equal**: two HVs within :data:`momtsp_env.TIE_RTOL` of each other (relative, :func:`momtsp_env.tied`, the
  rule the fronts use) are equal everywhere below: a paired difference within it is a tie (0), and a rank;
- per (set, method): mean, standard deviation and a 95 % interval of the mean of the per-instance normalized
  HV, and of the Gap to the best-known fronts: a percentile bootstrap (``scipy.stats.bootstrap``,
  :data:`RESAMPLES` resamples, seeded, of the values in sorted order, so the same values give the same
  interval in whatever order they come) from :data:`MIN_BOOTSTRAP` values on; below, Student's t-interval
  of a mean and no interval of the Gap (a ratio);
- IGD+ and the additive epsilon to the best-known front (``moocore``), both in the space where the HV is
  taken: each objective divided by the set's reference point;
- a paired Wilcoxon signed-rank test (``scipy.stats.wilcoxon``, two-sided, ties dropped: ``zero_method=
  "wilcox"``) of per-instance HV against a named baseline on the instances both solved, with the counts of
  wins / ties / losses, the mean paired difference and its 95 % interval (as above) as the effect; Holm's
  correction (``statsmodels``) over one family: the tests against one baseline on one set (the same family
  in every table and in ``momtsp compare``); printed as ``+`` (the row's HV is higher: better), ``-``
  (lower) or ``≈`` (not significant at :data:`ALPHA` after the correction);
- the Friedman test (``scipy.stats.friedmanchisquare``) with Iman and Davenport's F beside it, average
  ranks (1 = the highest HV, ties averaged) over the methods of a table on the instances every one of them
  solved, Holm's post-hoc test of each method against a control (the z-test of its rank difference) and
  the Nemenyi post-hoc p-values (``scikit_posthocs``) that the critical-difference diagram draws.

Below :data:`MIN_PAIRED` instances a comparison gives its n ("too few for a test"): no p-value, no marker and
no rank (the exact two-sided Wilcoxon p of 5 pairs is at least 0.0625, above :data:`ALPHA`).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import moocore
import numpy as np
import scipy.stats
from statsmodels.stats.multitest import multipletests

from momtsp_env import tied

__all__ = [
    "ALPHA",
    "MIN_PAIRED",
    "MIN_BOOTSTRAP",
    "Spread",
    "Paired",
    "Ranking",
    "spread",
    "gap_spread",
    "paired_test",
    "holm",
    "mark_all",
    "ranking",
    "snap_ties",
    "tie_free_differences",
    "indicators",
    "common_names",
]

#: the significance level of every marker, after Holm's correction
ALPHA = 0.05
#: the fewest paired instances a test (or a rank) is made on: the fewest whose exact two-sided Wilcoxon p can
#: fall below :data:`ALPHA` (6 pairs: 2 / 2^6 = 0.031; 5 pairs: 0.0625)
MIN_PAIRED = 6
#: the fewest values a bootstrap interval is taken of (below: a t-interval of a mean, none of a ratio)
MIN_BOOTSTRAP = 10
#: bootstrap resamples and the seed of every interval (the same data give the same interval)
RESAMPLES = 10_000
SEED = 0
#: what the Wilcoxon test does with a tied pair (scipy's name): drop it
ZERO_METHOD = "wilcox"


@dataclass(frozen=True)
class Spread:
    """Mean, sample standard deviation and 95 % interval of the mean of ``n`` values (std and interval NaN for
    fewer than 2; the interval a bootstrap from :data:`MIN_BOOTSTRAP` values on, Student's t below)."""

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


def _sorted(data: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    """The paired samples ``data`` in one order that does not depend on the order they came in (sorted by
    the first sample, then the next)."""
    order = np.lexsort(tuple(reversed(data)))
    return tuple(d[order] for d in data)


def _bootstrap(data: tuple[np.ndarray, ...], statistic, value: float) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of ``statistic`` over the instances (paired across ``data``, taken in
    sorted order); a sample without variation gives ``(value, value)``."""
    if all(np.ptp(d) == 0 for d in data):
        return value, value
    res = scipy.stats.bootstrap(
        _sorted(data),
        statistic,
        paired=True,
        vectorized=True,
        n_resamples=RESAMPLES,
        confidence_level=0.95,
        method="percentile",
        rng=np.random.default_rng(SEED),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _mean_interval(x: np.ndarray) -> tuple[float, float]:
    """95 % interval of the mean of ``x``: the bootstrap's from :data:`MIN_BOOTSTRAP` values, Student's t below
    (NaN for fewer than 2)."""
    mean = float(x.mean()) if len(x) else math.nan
    if len(x) < 2:
        return math.nan, math.nan
    if len(x) >= MIN_BOOTSTRAP:
        return _bootstrap((x,), lambda a, axis=-1: np.mean(a, axis=axis), mean)
    sem = float(x.std(ddof=1)) / math.sqrt(len(x))
    if sem == 0:
        return mean, mean
    low, high = scipy.stats.t.interval(0.95, len(x) - 1, loc=mean, scale=sem)
    return float(low), float(high)


def spread(values: Sequence[float]) -> Spread:
    """:class:`Spread` of ``values`` (one per instance; taken in sorted order: the same in any order, to the bit)."""
    x = np.sort(np.asarray(values, dtype=np.float64))
    if len(x) == 0:
        return Spread(0, math.nan, math.nan, math.nan, math.nan)
    std = float(x.std(ddof=1)) if len(x) > 1 else math.nan
    return Spread(len(x), float(x.mean()), std, *_mean_interval(x))


def gap_spread(hv: Sequence[float], best_hv: Sequence[float]) -> Spread:
    """The Gap (%) of the mean HV to the mean best-known HV (the paper's Gap: ``100 (mean best - mean hv) /
    mean best``), the standard deviation of the per-instance gaps, and the bootstrap interval of the Gap
    (instances resampled, each with its best-known HV; none below :data:`MIN_BOOTSTRAP` instances)."""
    h, b = _sorted((np.asarray(hv, dtype=np.float64), np.asarray(best_hv, dtype=np.float64)))
    if len(h) == 0:
        return Spread(0, math.nan, math.nan, math.nan, math.nan)
    if (b <= 0).any():
        raise ValueError(f"gap_spread needs positive best-known HVs, got {b[b <= 0][:3].tolist()}")

    def gap(a, c, axis=-1):
        return 100.0 * (np.mean(c, axis=axis) - np.mean(a, axis=axis)) / np.mean(c, axis=axis)

    value = float(gap(h, b))
    per = 100.0 * (b - h) / b
    std = float(per.std(ddof=1)) if len(h) > 1 else math.nan
    low, high = _bootstrap((h, b), gap, value) if len(h) >= MIN_BOOTSTRAP else (math.nan, math.nan)
    return Spread(len(h), value, std, low, high)


def common_names(samples: Sequence[Mapping[str, float]]) -> list[str]:
    """The instance names every sample holds, in the first one's order."""
    if not samples:
        return []
    rest = [set(s) for s in samples[1:]]
    return [k for k in samples[0] if all(k in r for r in rest)]


def tie_free_differences(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a - b`` with the pairs equal by :func:`momtsp_env.tied` set to exactly 0."""
    d = a - b
    d[tied(a, b)] = 0.0
    return d


@dataclass(frozen=True)
class Paired:
    """A row against a baseline on the ``n`` instances both solved: how many it wins, ties and loses (higher,
    equal, lower HV), the mean paired difference (row - baseline, ties 0) and its 95 % interval, the
    two-sided Wilcoxon p-value (None below :data:`MIN_PAIRED`), the direction of the signed ranks (> 0: the
    row ahead), and Holm's adjusted p-value over its family (:func:`mark_all`)."""

    method: str
    baseline: str
    set_name: str
    n: int
    wins: int
    ties: int
    losses: int
    mean_diff: float
    diff_low: float
    diff_high: float
    p: float | None
    direction: float = 0.0
    p_holm: float | None = None

    @property
    def marker(self) -> str:
        """``+`` (the row's HV higher), ``-`` (lower), ``≈`` (no difference at :data:`ALPHA` after Holm),
        ``""`` (too few instances, or not yet corrected)."""
        if self.p_holm is None:
            return ""
        if self.p_holm >= ALPHA or self.direction == 0:
            return "≈"
        return "+" if self.direction > 0 else "-"

    def cell(self) -> str:
        """What a table prints: ``+ Δ=+0.0012 [+0.0008, +0.0016] 14/3/3 (p=0.003, n=20)`` (Δ the mean paired
        HV difference and its interval, wins/ties/losses, p Holm's); ``n=5: too few for a test`` below
        :data:`MIN_PAIRED`."""
        if self.n < MIN_PAIRED:
            return f"n={self.n}: too few for a test"
        if self.p_holm is None:
            return f"n={self.n}"
        return (
            f"{self.marker} Δ={self.mean_diff:+.2g} [{self.diff_low:+.2g}, {self.diff_high:+.2g}] "
            f"{self.wins}/{self.ties}/{self.losses} (p={self.p_holm:.2g}, n={self.n})"
        )


def paired_test(
    method: str, baseline: str, set_name: str, row: Mapping[str, float], base: Mapping[str, float]
) -> Paired:
    """Wilcoxon signed-rank test of ``row``'s per-instance HV (by instance name) against ``base``'s on the
    instances both hold, ties (:func:`tie_free_differences`) dropped; every pair tied gives p = 1."""
    names = sorted(common_names([row, base]))
    a = np.array([row[k] for k in names], dtype=np.float64)
    b = np.array([base[k] for k in names], dtype=np.float64)
    d = tie_free_differences(a, b)
    wins, losses = int((d > 0).sum()), int((d < 0).sum())
    counts = dict(n=len(d), wins=wins, ties=len(d) - wins - losses, losses=losses)
    mean = float(d.mean()) if len(d) else math.nan
    low, high = _mean_interval(d)
    if len(d) < MIN_PAIRED:
        return Paired(method, baseline, set_name, **counts, mean_diff=mean, diff_low=low, diff_high=high, p=None)
    untied = d[d != 0]
    if len(untied) == 0:
        return Paired(method, baseline, set_name, **counts, mean_diff=mean, diff_low=low, diff_high=high, p=1.0)
    ranks = scipy.stats.rankdata(np.abs(untied))
    direction = float(ranks[untied > 0].sum() - ranks[untied < 0].sum())
    p = float(scipy.stats.wilcoxon(untied, zero_method=ZERO_METHOD, alternative="two-sided").pvalue)
    return Paired(
        method, baseline, set_name, **counts, mean_diff=mean, diff_low=low, diff_high=high, p=p, direction=direction
    )


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (``statsmodels``' ``multipletests(method="holm")``)."""
    if not len(pvalues):
        return []
    return [float(p) for p in multipletests(np.asarray(pvalues, dtype=np.float64), method="holm")[1]]


def mark_all(tests: Sequence[Paired]) -> list[Paired]:
    """``tests`` with Holm's correction within each family: the tests that carry a p-value against one
    baseline on one set (``(set_name, baseline)``), so a row added on another set or against another
    baseline moves no p-value of this one."""
    families: dict[tuple[str, str], list[int]] = defaultdict(list)
    for i, t in enumerate(tests):
        if t.p is not None:
            families[(t.set_name, t.baseline)].append(i)
    adjusted: dict[int, float] = {}
    for members in families.values():
        adjusted.update(zip(members, holm([tests[i].p for i in members])))
    return [replace(t, p_holm=adjusted.get(i)) for i, t in enumerate(tests)]


@dataclass(frozen=True)
class Ranking:
    """Average ranks (1 = the highest HV, ties by :func:`momtsp_env.tied` averaged) of ``methods`` over the
    ``n`` instances all of them solved (none below :data:`MIN_PAIRED`); the Friedman statistic and p-value,
    Iman and Davenport's F and p-value (None with fewer than 3 methods or :data:`MIN_PAIRED` instances); Holm's
    post-hoc p-values of each method against ``control`` (z-test of the rank difference; None without a
    control among the methods); the Nemenyi post-hoc p-values (``methods`` x ``methods``)."""

    methods: list[str]
    n: int
    ranks: dict[str, float]
    statistic: float | None
    p: float | None
    nemenyi: np.ndarray | None
    iman_davenport: float | None = None
    iman_davenport_p: float | None = None
    control: str | None = None
    holm_vs_control: dict[str, float] | None = None

    def summary(self) -> str:
        """One sentence: the omnibus tests and the post-hoc tests against the control (or why there are none)."""
        if self.n < MIN_PAIRED:
            return f"no ranks (n={self.n}: too few for a test)"
        if self.p is None:
            return "no Friedman test (fewer than 3 rows)"
        text = (
            f"Friedman χ² = {self.statistic:.1f}, p = {self.p:.2g}; Iman-Davenport F = {self.iman_davenport:.2f}, "
            f"p = {self.iman_davenport_p:.2g}"
        )
        if self.holm_vs_control:
            text += f"; Holm post-hoc against {self.control}: " + ", ".join(
                f"{m} p = {p:.2g}" for m, p in self.holm_vs_control.items()
            )
        return text


def snap_ties(values: np.ndarray) -> np.ndarray:
    """``values: (instances, methods)`` with each instance's values that are equal by :func:`momtsp_env.tied`
    (chained in sorted order) set to one value, the largest of their run."""
    out = np.array(values, dtype=np.float64)
    for row in out:
        order = np.argsort(-row, kind="stable")
        for before, now in zip(order[:-1], order[1:]):
            if tied(row[before], row[now]):
                row[now] = row[before]
    return out


def _holm_vs_control(ranks: np.ndarray, methods: list[str], control: str, n: int) -> dict[str, float]:
    """Holm-adjusted two-sided p-values of each method's average rank against ``control``'s (Demsar 2006:
    z = (R_i - R_c) / sqrt(k (k + 1) / (6 N)))."""
    k = len(methods)
    c = methods.index(control)
    others = [i for i in range(k) if i != c]
    z = (ranks[others] - ranks[c]) / math.sqrt(k * (k + 1) / (6.0 * n))
    return dict(zip([methods[i] for i in others], holm(2.0 * scipy.stats.norm.sf(np.abs(z)))))


def ranking(samples: Mapping[str, Mapping[str, float]], control: str | None = None) -> Ranking:
    """:class:`Ranking` of the methods of ``samples`` (method -> instance name -> HV) on their common instances,
    ``control`` the method the post-hoc tests hold the others against."""
    methods = list(samples)
    names = sorted(common_names([samples[m] for m in methods]))
    if not methods or len(names) < MIN_PAIRED:
        return Ranking(methods, len(names), {}, None, None, None)
    hv = snap_ties(np.array([[samples[m][k] for m in methods] for k in names], dtype=np.float64))
    ranks = scipy.stats.rankdata(-hv, axis=1).mean(axis=0)
    out = {m: float(r) for m, r in zip(methods, ranks)}
    if len(methods) < 3:
        return Ranking(methods, len(names), out, None, None, None)
    post = _holm_vs_control(ranks, methods, control, len(names)) if control in methods else None
    if np.all(hv == hv[:, :1]):  # every method the same on every instance: nothing to tell apart
        ones = np.ones((len(methods), len(methods)))
        return Ranking(methods, len(names), out, 0.0, 1.0, ones, 0.0, 1.0, control, post)
    test = scipy.stats.friedmanchisquare(*hv.T)
    n, k, chi2 = len(names), len(methods), float(test.statistic)
    denominator = n * (k - 1) - chi2
    f = (n - 1) * chi2 / denominator if denominator > 0 else math.inf
    f_p = float(scipy.stats.f.sf(f, k - 1, (k - 1) * (n - 1))) if math.isfinite(f) else 0.0
    import scikit_posthocs

    nemenyi = scikit_posthocs.posthoc_nemenyi_friedman(hv).to_numpy(dtype=np.float64)
    return Ranking(methods, n, out, chi2, float(test.pvalue), nemenyi, f, f_p, control, post)


def indicators(points: np.ndarray, best: np.ndarray, ref: Sequence[float]) -> tuple[float, float]:
    """IGD+ and additive epsilon of ``points: (k, 2)`` to the best-known front ``best: (b, 2)``, both divided by
    the reference point ``ref`` first (the space of the normalized HV); 0 where ``points`` hold ``best``."""
    scale = np.asarray(ref, dtype=np.float64)
    p, b = np.asarray(points, dtype=np.float64) / scale, np.asarray(best, dtype=np.float64) / scale
    if len(p) == 0 or len(b) == 0:
        raise ValueError(f"indicators need non-empty fronts, got {len(p)} points and {len(b)} best-known points")
    return float(moocore.igd_plus(p, ref=b)), float(moocore.epsilon_additive(p, ref=b))
