"""The statistics of one table's rows (:class:`~experiments.harness.scores.Row`): per row its spread, its
indicators to the best-known fronts and its paired tests against the baselines it is compared with; per
instance set the Friedman test and average ranks. Every ``momtsp reproduce`` table, ``momtsp reproduce
stats`` and ``momtsp compare`` read them (:mod:`experiments.harness.stats` computes them).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from momtsp_env import REFERENCE_POINTS, normalized_hv

from experiments.harness.scores import Row
from experiments.harness.stats import (
    Paired,
    common_names,
    Ranking,
    Spread,
    gap_spread,
    indicators,
    mark_all,
    paired_test,
    ranking,
    spread,
)

__all__ = ["RowStats", "TableStats", "table_stats", "samples", "ranked_rows"]


@dataclass
class RowStats:
    """One row's statistics on ``names``, the instances it is compared on (:func:`table_stats`): HV and Gap to the
    best-known fronts (:class:`Spread`), IGD+ and additive epsilon to them (None on sets without best-known
    fronts), its tests against each baseline (Holm-corrected within each family: one baseline, one set) and its
    rank. ``common``: ``names`` are its set's common instances (else the row lacks some of them and these are
    its own: not compared, not ranked); ``own``: its numbers on all its instances where it has more than the
    common ones (shown apart)."""

    hv: Spread
    gap_best: Spread | None = None
    igd_plus: Spread | None = None
    eps_additive: Spread | None = None
    tests: dict[str, Paired] = field(default_factory=dict)
    rank: float | None = None
    names: list[str] = field(default_factory=list)
    common: bool = True
    own: RowStats | None = None

    def fields(self) -> dict:
        """The raw numbers for the csv and json files (``hv`` and the others on :attr:`names`; ``own n``, ``own
        hv``, ``own gap_to_best`` where :attr:`own` is)."""
        out = {
            "hv": self.hv.mean,
            "hv_n": self.hv.n,
            "on_common_instances": self.common,
            "hv_std": self.hv.std,
            "hv_ci_low": self.hv.low,
            "hv_ci_high": self.hv.high,
        }
        for name, s in (
            ("gap_to_best", self.gap_best),
            ("igd_plus", self.igd_plus),
            ("eps_additive", self.eps_additive),
        ):
            if s is not None:
                out[name] = s.mean
                out.update({f"{name}_std": s.std, f"{name}_ci_low": s.low, f"{name}_ci_high": s.high})
        if self.own is not None:
            out.update({"own n": self.own.hv.n, "own hv": self.own.hv.mean, "own hv_std": self.own.hv.std})
            if self.own.gap_best is not None:
                out.update({"own gap_to_best": self.own.gap_best.mean, "own gap_to_best_std": self.own.gap_best.std})
        for base, t in self.tests.items():
            out.update(
                {
                    f"vs {base}: n": t.n,
                    f"vs {base}: wins": t.wins,
                    f"vs {base}: ties": t.ties,
                    f"vs {base}: losses": t.losses,
                    f"vs {base}: mean diff": t.mean_diff,
                    f"vs {base}: mean diff ci low": t.diff_low,
                    f"vs {base}: mean diff ci high": t.diff_high,
                    f"vs {base}: p": t.p,
                    f"vs {base}: p holm": t.p_holm,
                    f"vs {base}: marker": t.marker,
                    f"vs {base}": t.cell(),
                }
            )
        if self.rank is not None:
            out["rank"] = self.rank
        return out


@dataclass
class TableStats:
    """Per (label, set) its :class:`RowStats`; per set the :class:`Ranking` of its ranked rows and the rows
    left out of it (they lack instances of the ranks' base row)."""

    rows: dict[tuple[str, str], RowStats]
    rankings: dict[str, Ranking]
    unranked: dict[str, list[str]]


def samples(rows: list[Row]) -> dict[str, dict[str, float]]:
    """``{label: {instance name: HV}}`` of measured ``rows`` (one set's)."""
    return {r.label: dict(zip(r.names, r.hv.tolist())) for r in rows if not r.status and r.n and len(r.hv)}


def ranked_rows(rows: list[Row], base_label: str | None) -> tuple[list[Row], list[Row]]:
    """Of one set's measured ``rows``, those that solved every instance of ``base_label``'s row (all of
    them where it has none), and the others."""
    measured = [r for r in rows if not r.status and r.n and len(r.hv)]
    base = next((r for r in measured if r.label == base_label), None)
    if base is None:
        return measured, []
    need = set(base.names)
    covers = [need <= set(r.names) for r in measured]
    return [r for r, c in zip(measured, covers) if c], [r for r, c in zip(measured, covers) if not c]


def _on(row: Row, names: list[str]) -> Row:
    """``row`` restricted to the instances ``names`` (in that order)."""
    at = {name: i for i, name in enumerate(row.names)}
    keep = [at[name] for name in names]
    return replace(row, entries=[row.entries[i] for i in keep], hv=row.hv[keep], names=list(names))


def _row_stats(row: Row, best: dict[str, np.ndarray], common: bool) -> RowStats:
    """HV, and on a standard set with every best-known front: Gap, IGD+ and epsilon of ``row`` to the best-known
    fronts (a scenario set's instances carry their base set's names, whose best-known fronts solve the fresh
    problem, not the re-plan)."""
    stats = RowStats(spread(row.hv), names=list(row.names), common=common)
    if row.set_name in REFERENCE_POINTS and all(name in best for name in row.names):
        ref = REFERENCE_POINTS[row.set_name]
        best_hv = [normalized_hv(best[name], ref) for name in row.names]
        ind = np.array([indicators(e.points, best[e.instance], ref) for e in row.entries])
        stats.gap_best, stats.igd_plus, stats.eps_additive = (
            gap_spread(row.hv, best_hv),
            spread(ind[:, 0]),
            spread(ind[:, 1]),
        )
    return stats


def table_stats(
    rows: list[Row],
    bests: dict[str, dict[str, np.ndarray]],
    versus: Callable[[str], tuple[str, ...]],
    rank_base: str | None,
    control: str | None = None,
) -> TableStats:
    """The statistics of one table: ``rows`` (every set's), ``bests`` (set -> instance name -> best-known
    front, empty where none), ``versus(label)`` the baselines each row is tested against (Holm's correction
    over each family: the tests against one baseline on one set; a row is not tested against itself, and a test
    pairs the instances both rows solved). A set's common instances are those of ``rank_base``'s row (every
    measured row's shared ones where it has none): every row that solved them all is compared (HV, Gap best,
    IGD+, epsilon) and ranked on them, its numbers on more instances kept apart (:attr:`RowStats.own`); a row
    that lacks some is shown on its own instances, not compared and not ranked. ``control`` (default
    ``rank_base``) is the post-hoc tests' control."""
    by_set: dict[str, list[Row]] = defaultdict(list)
    for r in rows:
        by_set[r.set_name].append(r)
    out: dict[tuple[str, str], RowStats] = {}
    tests: list[tuple[tuple[str, str], str, Paired]] = []
    rankings, unranked = {}, {}
    for set_name, set_rows in by_set.items():
        hv = samples(set_rows)
        keep, left = ranked_rows(set_rows, rank_base)
        common = sorted(common_names([hv[r.label] for r in keep]))
        best = bests.get(set_name, {})
        for r in set_rows:
            if r.label not in hv:
                continue
            covers = any(r is k for k in keep)
            stats = _row_stats(_on(r, common) if covers else r, best, covers)
            if covers and len(r.names) > len(common):
                stats.own = _row_stats(r, best, False)
            out[(r.label, set_name)] = stats
            for base in versus(r.label):
                if base != r.label and base in hv:
                    tests.append(
                        ((r.label, set_name), base, paired_test(r.label, base, set_name, hv[r.label], hv[base]))
                    )
        rankings[set_name] = ranking({r.label: hv[r.label] for r in keep}, control=control or rank_base)
        unranked[set_name] = [r.label for r in left]
        for label, rank in rankings[set_name].ranks.items():
            out[(label, set_name)].rank = rank
    for (key, base, _), marked in zip(tests, mark_all([t for _, _, t in tests])):
        out[key].tests[base] = marked
    return TableStats(out, rankings, unranked)
