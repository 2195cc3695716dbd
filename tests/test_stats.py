"""The comparison statistics (experiments.harness.stats, .comparison) and their pictures (.stat_plots)."""

from __future__ import annotations

import math

import moocore
import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings, strategies as st

from experiments.harness.comparison import table_stats
from experiments.harness.scores import Row
from experiments.harness.stat_plots import attainment, critical_difference, profile
from experiments.harness.stats import MIN_PAIRED, gap_spread, holm, indicators, mark_all, paired_test, ranking, spread
from experiments.store import Entry

RNG = np.random.default_rng(7)
A = RNG.random(12)
B = A + RNG.normal(0.02, 0.01, 12)


def _named(values) -> dict[str, float]:
    return {f"N20A2#{i}": float(v) for i, v in enumerate(values)}


def test_wilcoxon_equals_scipy_on_fixed_data():
    t = paired_test("a", "b", "N20A2", _named(A), _named(B))
    assert t.n == 12
    assert t.p == pytest.approx(scipy.stats.wilcoxon(A, B).pvalue)
    assert t.mean_diff == pytest.approx(float(np.mean(A - B))) and t.diff_low < t.mean_diff < t.diff_high < 0
    assert (t.wins, t.ties, t.losses) == (int((A > B).sum()), 0, int((A < B).sum()))
    marked = mark_all([t])[0]
    assert marked.marker == "-" and marked.p_holm == pytest.approx(t.p)  # a's HV is lower: worse


def test_holm_equals_its_definition():
    p = [0.01, 0.04, 0.03, 0.005]
    # sorted: 0.005 x 4, 0.01 x 3, 0.03 x 2, 0.04 x 1, each raised to the running maximum
    assert holm(p) == pytest.approx([0.03, 0.06, 0.06, 0.02])


def test_friedman_and_ranks_equal_scipy():
    c = A - 0.05
    r = ranking({"a": _named(A), "b": _named(B), "c": _named(c)})
    expected = scipy.stats.friedmanchisquare(A, B, c)
    assert r.n == 12 and r.statistic == pytest.approx(expected.statistic) and r.p == pytest.approx(expected.pvalue)
    assert r.ranks == pytest.approx({"a": 2.0, "b": 1.0, "c": 3.0})  # b is best on every instance
    assert r.nemenyi.shape == (3, 3)


def test_identical_methods_and_ties_give_p_one_and_no_difference():
    t = mark_all([paired_test("a", "a2", "N20A2", _named(A), _named(A))])[0]
    assert t.p == 1.0 and t.marker == "≈"
    same = ranking({"a": _named(A), "b": _named(A), "c": _named(A)})
    assert same.p == 1.0 and same.ranks == pytest.approx({"a": 2.0, "b": 2.0, "c": 2.0})


def test_too_few_pairs_print_their_n_and_no_marker():
    few = {k: v for k, v in list(_named(A).items())[: MIN_PAIRED - 1]}
    t = mark_all([paired_test("a", "b", "N20A2", few, _named(B))])[0]
    assert t.p is None and t.p_holm is None and t.marker == ""
    assert t.cell() == f"n={MIN_PAIRED - 1}: too few for a test"
    few_ranks = ranking({"a": few, "b": _named(B), "c": _named(A)})
    assert few_ranks.p is None and few_ranks.ranks == {} and "too few" in few_ranks.summary()
    # the smallest n whose exact two-sided p can fall below 0.05: every pair a win
    for n in (MIN_PAIRED - 1, MIN_PAIRED):
        assert (scipy.stats.wilcoxon(np.arange(1.0, n + 1)).pvalue < 0.05) == (n == MIN_PAIRED)


def test_a_method_missing_some_instances_is_paired_on_the_rest():
    part = {k: v for k, v in list(_named(A).items())[:8]}
    t = paired_test("a", "b", "N20A2", part, _named(B))
    assert t.n == 8 and t.p == pytest.approx(scipy.stats.wilcoxon(A[:8], B[:8]).pvalue)


def test_spread_and_gap_intervals():
    s = spread(A)
    assert s.mean == pytest.approx(A.mean()) and s.std == pytest.approx(A.std(ddof=1))
    assert s.low < s.mean < s.high
    assert spread(A) == s  # seeded
    g = gap_spread(A, B)
    assert g.mean == pytest.approx(100 * (B.mean() - A.mean()) / B.mean())
    assert g.low < g.mean < g.high
    one = spread([0.5])
    assert one.mean == 0.5 and math.isnan(one.std) and one.cell() == "0.5000"
    assert spread([0.3, 0.3, 0.3]).low == 0.3
    with pytest.raises(ValueError, match="positive best-known"):
        gap_spread([0.1], [0.0])


def test_indicators_equal_moocore_on_fixed_fronts():
    front = np.array([[3.5, 5.5], [3.6, 4.1], [4.1, 3.2], [5.5, 1.5]])
    best = np.array([[1, 6], [2, 5], [3, 4], [4, 3], [5, 2], [6, 1]], dtype=float)
    igd, eps = indicators(front, best, (1.0, 1.0))
    assert igd == pytest.approx(moocore.igd_plus(front, ref=best)) and eps == pytest.approx(2.5)
    scaled = indicators(front * [2.0, 4.0], best * [2.0, 4.0], (2.0, 4.0))  # divided by the reference point first
    assert scaled == pytest.approx((igd, eps))
    assert indicators(best, best, (7.0, 6.0)) == pytest.approx((0.0, 0.0))


def _brute(front: np.ndarray, best: np.ndarray) -> tuple[float, float]:
    igd = np.mean([min(np.sqrt(np.sum(np.maximum(a - r, 0) ** 2)) for a in front) for r in best])
    eps = max(min(max(a - r) for a in front) for r in best)
    return float(igd), float(eps)


fronts = st.lists(st.tuples(st.floats(0.01, 1.0), st.floats(0.01, 1.0)), min_size=1, max_size=6).map(np.array)


@settings(max_examples=60, deadline=None)
@given(fronts, fronts)
def test_indicators_equal_their_definitions(front, best):
    assert indicators(front, best, (1.0, 1.0)) == pytest.approx(_brute(front, best), abs=1e-12)


def test_eaf_at_level_one_of_one_run_is_its_attained_set():
    run = np.array([[1.0, 5.0], [2.0, 3.0], [2.5, 3.5], [4.0, 1.0]])  # (2.5, 3.5) is dominated
    surface = attainment([run], 100.0)
    assert sorted(map(tuple, surface)) == [(1.0, 5.0), (2.0, 3.0), (4.0, 1.0)]


def test_performance_profile_and_critical_difference():
    hv = {"a": {"i": 0.5, "j": 0.4}, "b": {"i": 0.25, "j": 0.4}}
    rho = profile(hv, {"i": 0.5, "j": 0.5}, np.array([1.0, 1.5, 2.0]))
    assert rho["a"].tolist() == [1.0, 1.0, 1.0] and rho["b"].tolist() == [0.5, 0.5, 1.0]
    # Demšar (2006), Table 5: q_0.05 = 2.343 for 3 classifiers
    assert critical_difference(3, 10) == pytest.approx(2.343 * math.sqrt(3 * 4 / 60), rel=1e-3)


def _row(label: str, hv: np.ndarray, names: list[str] | None = None) -> Row:
    names = names or [f"N20A2#{i}" for i in range(len(hv))]
    entries = [Entry(str(i), n, i, 1.0, np.array([[3.0, 2.0]])) for i, n in enumerate(names)]
    return Row(label, "N20A2", None, entries, np.asarray(hv), names, planned=len(hv))


def test_table_stats_tests_each_row_against_its_baselines_with_holm_within_the_family():
    rows = [_row("base", A), _row("better", B), _row("same", A), _row("part", A[:3], [f"N20A2#{i}" for i in range(3)])]
    bests = {"N20A2": {f"N20A2#{i}": np.array([[2.0, 1.0]]) for i in range(12)}}
    stats = table_stats(rows, bests, lambda label: ("base",), "base")
    better = stats.rows[("better", "N20A2")]
    raw = [paired_test(r, "base", "N20A2", _named(v), _named(A)).p for r, v in (("better", B), ("same", A))]
    assert better.tests["base"].p_holm == pytest.approx(holm(raw)[0]) and better.tests["base"].marker == "+"
    assert stats.rows[("same", "N20A2")].tests["base"].marker == "≈"
    assert stats.rows[("part", "N20A2")].tests["base"].cell() == "n=3: too few for a test"
    assert "base" not in stats.rows[("base", "N20A2")].tests  # not tested against itself
    assert stats.unranked["N20A2"] == ["part"] and stats.rankings["N20A2"].ranks["better"] == 1.0
    assert better.igd_plus is not None and better.gap_best.mean > 0


def test_paper_pictures_are_drawn_only_where_the_paper_has_numbers(tmp_path):
    from experiments.harness.paper_plot import extremes_beside_paper, paper_beside_ours

    rows = [
        {"method": "CAMO", "set": "N20A2", "instances": 3, "hv": 0.23, "hv_ci_low": 0.22, "hv_ci_high": 0.24},
        {"method": "NSGA-II", "set": "N20A2", "instances": 1, "hv": 0.25, "hv_ci_low": None},
        {"method": "CAMO", "set": "N50A3", "instances": 3, "hv": 0.41, "hv_ci_low": 0.40, "hv_ci_high": 0.42},
    ]
    assert paper_beside_ours(rows, tmp_path / "none.png", "t") is None
    assert not (tmp_path / "none.png").exists()
    rows[0]["paper_hv"] = 0.24
    path = paper_beside_ours(rows, tmp_path / "t.png", "t")
    assert path == tmp_path / "t.png" and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    table3 = [{"instance": "gr21-A3", "CAMO": {"obj_sum": 3.8, "obj_max": 2.1}}]
    assert extremes_beside_paper(table3, ["CAMO"], tmp_path / "x.png") is None
    table3[0]["CAMO"].update(paper_obj_sum=3.78, paper_obj_max=2.08)
    assert extremes_beside_paper(table3, ["CAMO"], tmp_path / "x.png").read_bytes()[:4] == b"\x89PNG"


def test_float_noise_is_a_tie_everywhere():
    # the same fronts' HV by an algebraically equal route: differences of a few ulps, on every instance
    noisy = A * (1 + RNG.choice([-1, 1], 12) * 3e-15)
    t = mark_all([paired_test("a", "b", "N20A2", _named(noisy), _named(A))])[0]
    assert (t.wins, t.ties, t.losses) == (0, 12, 0) and t.p == 1.0 and t.marker == "≈" and t.mean_diff == 0.0
    r = ranking({"a": _named(noisy), "b": _named(A), "c": _named(A - 0.01)}, control="b")
    assert r.ranks == pytest.approx({"a": 1.5, "b": 1.5, "c": 3.0})
    # noise on some instances, real differences on the rest: the noise is dropped, not counted as wins
    mixed = A.copy()
    mixed[:8] = noisy[:8]
    mixed[8:] += 0.01
    t = paired_test("a", "b", "N20A2", _named(mixed), _named(A))
    assert (t.wins, t.ties, t.losses) == (4, 8, 0)
    assert t.p == pytest.approx(scipy.stats.wilcoxon(mixed[8:] - A[8:]).pvalue)


def test_holm_runs_within_one_family_a_set_and_a_baseline():
    C = A + RNG.normal(0.01, 0.01, 12)
    one = [
        paired_test("b", "base", "N20A2", _named(B), _named(A)),
        paired_test("c", "base", "N20A2", _named(C), _named(A)),
    ]
    other = [
        paired_test("b", "base", "N50A3", _named(B), _named(A)),
        paired_test("b", "c", "N20A2", _named(B), _named(C)),
    ]
    alone = mark_all(one)
    together = mark_all(one + other)
    assert [t.p_holm for t in together[:2]] == [t.p_holm for t in alone]  # other families move nothing
    assert together[2].p_holm == pytest.approx(other[0].p) and together[3].p_holm == pytest.approx(other[1].p)
    assert [t.p_holm for t in alone] == pytest.approx(holm([t.p for t in one]))


def test_intervals_do_not_depend_on_the_order_of_the_data():
    x = RNG.random(30)
    y = x + RNG.normal(0.0, 0.05, 30)
    order = RNG.permutation(30)
    assert spread(x) == spread(x[order])
    assert gap_spread(x, y + 1) == gap_spread(x[order], (y + 1)[order])
    shuffled = {f"N20A2#{i}": float(x[i]) for i in order}, {f"N20A2#{i}": float(y[i]) for i in order}
    assert paired_test("a", "b", "N20A2", _named(x), _named(y)) == paired_test("a", "b", "N20A2", *shuffled)


def test_few_values_get_a_t_interval_and_a_gap_none():
    x = np.array([0.2, 0.25, 0.22, 0.3])
    s = spread(x)
    half = scipy.stats.t.ppf(0.975, 3) * x.std(ddof=1) / 2
    assert (s.low, s.high) == pytest.approx((x.mean() - half, x.mean() + half))
    g = gap_spread(x, x + 0.1)
    assert math.isfinite(g.mean) and math.isnan(g.low) and math.isnan(g.high)


def test_iman_davenport_and_holm_against_the_control_follow_their_definitions():
    c = A + RNG.normal(0, 0.05, 12)
    r = ranking({"a": _named(A), "b": _named(B), "c": _named(c)}, control="a")
    n, k, chi2 = 12, 3, r.statistic
    f = (n - 1) * chi2 / (n * (k - 1) - chi2)
    assert r.iman_davenport == pytest.approx(f)
    assert r.iman_davenport_p == pytest.approx(scipy.stats.f.sf(f, k - 1, (k - 1) * (n - 1)))
    z = {m: (r.ranks[m] - r.ranks["a"]) / math.sqrt(k * (k + 1) / (6 * n)) for m in ("b", "c")}
    raw = [2 * scipy.stats.norm.sf(abs(z[m])) for m in ("b", "c")]
    assert list(r.holm_vs_control.values()) == pytest.approx(holm(raw))
    assert "Iman-Davenport" in r.summary() and "Holm post-hoc against a" in r.summary()


def test_delta_boxes_and_the_cd_label_clear_of_the_rank_axis(tmp_path, monkeypatch):
    from experiments.harness import stat_plots

    hv = {"a": _named(A), "b": _named(B), "c": _named(A - 0.01)}
    path = stat_plots.delta_boxes(hv, "a", tmp_path / "d.png", "t")
    assert path.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="no row 'z'"):
        stat_plots.delta_boxes(hv, "z", tmp_path / "z.png", "t")
    drawn = []
    monkeypatch.setattr(stat_plots, "save_figure", lambda fig, p: drawn.append(fig) or p)
    stat_plots.cd_diagram(ranking(hv), tmp_path / "cd.png", "t")
    (label,) = [t for ax in drawn[0].axes for t in ax.texts if t.get_text().startswith("CD = ")]
    assert label.get_position()[1] > 1.05  # above the axes, whose top edge carries the rank numbers
