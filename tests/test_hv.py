import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymoo.indicators.hv import HV

from momtsp_env import (
    PAPER_CONFIGS,
    REFERENCE_POINTS,
    extended_reference_point,
    gap,
    hypervolume,
    mean_normalized_hv,
    non_dominated,
    normalized_hv,
    pareto_front,
)


def brute_nondominated(points):
    keep = []
    for i, p in enumerate(points):
        dominated = any(np.all(q <= p) and np.any(q < p) for q in points)
        duplicate = any(np.array_equal(points[j], p) for j in keep)
        if not dominated and not duplicate:
            keep.append(i)
    return {tuple(points[i]) for i in keep}


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 40), st.sampled_from([2, 3]))
def test_non_dominated_matches_brute_force(seed, k, m):
    rng = np.random.default_rng(seed)
    pts = np.round(rng.random((k, m)) * 5) / 5  # coarse grid: many ties and duplicates
    got = pts[non_dominated(pts)]
    assert {tuple(p) for p in got} == brute_nondominated(pts)
    assert len(got) == len({tuple(p) for p in got})
    assert np.all(np.diff(got[:, 0]) >= 0)


def test_hv_equals_pymoo_on_random_fronts():
    rng = np.random.default_rng(0)
    for _ in range(50):
        k = int(rng.integers(1, 60))
        pts = rng.random((k, 2)) * np.array([7.0, 6.0])
        ref = np.array([7.0, 6.0])
        ours = hypervolume(pts, ref)
        theirs = HV(ref_point=ref)(pts)
        assert ours == pytest.approx(theirs, rel=1e-12, abs=1e-12)


def test_hv_by_hand_and_edge_cases():
    ref = (4.0, 4.0)
    assert hypervolume([[1, 3], [2, 2], [3, 1]], ref) == pytest.approx(3 + 2 + 1)
    assert hypervolume([[1, 3], [1, 3], [2, 3.5]], ref) == pytest.approx(3.0)  # duplicates, dominated
    assert hypervolume(np.zeros((0, 2)), ref) == 0.0
    assert hypervolume([[5, 1], [4, 0]], ref) == 0.0  # nothing dominates ref: documented 0
    assert hypervolume([[2, 2], [5, 1]], ref) == pytest.approx(4.0)  # the outside point adds nothing
    assert normalized_hv([[0, 0]], ref) == pytest.approx(1.0)
    assert mean_normalized_hv([[[2, 2]], [[0, 0]]], ref) == pytest.approx((0.25 + 1) / 2)
    assert gap(0.9, 1.0) == pytest.approx(10.0)
    assert pareto_front([[2, 2], [1, 3], [2, 2], [3, 3]]).tolist() == [[1, 3], [2, 2]]
    assert REFERENCE_POINTS["N100A4"] == (29.0, 20.0)


@pytest.mark.parametrize(
    "points, ref, match",
    [
        ([[1, np.nan]], (4, 4), "finite, row 0"),
        ([[1, 2, 3]], (4, 4), "3 objectives but the reference point has 2"),
        ([1, 2], (4, 4), r"shape \(k, m\)"),
        ([[1, 2]], (4, np.inf), "ref must be finite"),
        ([[1, 2]], 4, "ref must be a vector"),
    ],
)
def test_hv_rejects_bad_input(points, ref, match):
    with pytest.raises(ValueError, match=match):
        hypervolume(points, ref)


def test_normalized_hv_and_gap_reject_bad_input():
    with pytest.raises(ValueError, match="positive reference point"):
        normalized_hv([[1, 1]], (0, 2))
    with pytest.raises(ValueError, match="positive best HV"):
        gap(0.1, 0.0)
    with pytest.raises(ValueError, match="finite"):
        gap(np.nan, 1.0)
    with pytest.raises(ValueError, match="at least one front"):
        mean_normalized_hv([], (1, 1))


def test_stored_exact_fronts_normalized_hv(reference_files):
    for path in reference_files:
        data = np.load(path)
        off, ref = data["front_offsets"], data["ref"]
        for i in range(len(data["coords"])):
            front = data["front_points"][off[i] : off[i + 1]]
            assert len(non_dominated(front)) == len(front), "stored fronts are non-dominated"
            assert normalized_hv(front, ref) == pytest.approx(float(data["hv_norm"][i]), rel=0, abs=1e-12)


def test_the_reference_point_rule():
    from momtsp_env import reference_point

    pts = np.array([[1.0, 4.2], [2.5, 3.0]])
    assert reference_point(pts) == (3.0, 5.0)  # 1.1 x (2.5, 4.2) = (2.75, 4.62), rounded up
    assert reference_point(pts, round_up=False) == pytest.approx((2.75, 4.62))
    with pytest.raises(ValueError):
        reference_point(np.zeros((0, 2)))


def _tie_rules(points, kept, rtol):
    """The filter's definition, checked pair by pair: nothing dominates a kept point, no two kept
    points are tied in every objective, and every other point is dominated by or tied to a kept one."""

    def tied(a, b):
        return np.abs(a - b) <= rtol * np.maximum(np.abs(a), np.abs(b))

    def dominates(q, p):
        return np.all((q <= p) | tied(q, p)) and np.any((q < p) & ~tied(q, p))

    kept_pts = points[kept]
    assert not any(dominates(q, p) for p in kept_pts for q in points)
    assert not any(np.all(tied(kept_pts[i], kept_pts[j])) for i in range(len(kept)) for j in range(i))
    for i in set(range(len(points))) - set(kept.tolist()):
        assert any(dominates(q, points[i]) or np.all(tied(q, points[i])) for q in kept_pts)


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 40), st.sampled_from([2, 3]))
def test_values_a_few_bits_apart_are_ties(seed, k, m):
    rng = np.random.default_rng(seed)
    grid = np.round(rng.random((k, m)) * 5) / 5 + 1.0
    noisy = grid * (1 + rng.integers(-4, 5, size=grid.shape) * 1e-15)  # the same sums in another order
    got = non_dominated(noisy)
    _tie_rules(noisy, got, 1e-9)
    assert {tuple(p) for p in grid[got]} == brute_nondominated(grid)  # the exact grid's front, once each
    if m == 2:
        ref = (7.0, 7.0)
        assert hypervolume(noisy[got], ref) == pytest.approx(hypervolume(noisy, ref), rel=1e-12)


def test_the_reversed_tour_of_nsga2_is_no_longer_kept():
    front = np.array([[4.5258, 2.347780770877999], [4.4714, 2.3477807708779994], [5.0, 2.0]])
    assert non_dominated(front).tolist() == [1, 2]  # (4.5258, ...) ties the makespan of a shorter plan
    assert non_dominated(front, rtol=0).tolist() == [1, 0, 2]  # the exact rule kept it


def test_reference_points_beyond_the_paper_follow_its_fitted_rule():
    """Every standard set has a point; those the paper does not give are the rule's, which stays
    within 20 % of each of the paper's own and grows with n."""
    from momtsp_env.datasets import STANDARD_DATASETS

    assert set(REFERENCE_POINTS) == set(STANDARD_DATASETS)
    for name, spec in STANDARD_DATASETS.items():
        rule = extended_reference_point(spec.n, spec.n_agents)
        if name in PAPER_CONFIGS:
            assert all(abs(r / p - 1) <= 0.2 for r, p in zip(rule, REFERENCE_POINTS[name])), name
        else:
            assert REFERENCE_POINTS[name] == rule, name
    sizes = [extended_reference_point(n, 4) for n in (20, 100, 500, 1000)]
    assert all(a[0] < b[0] and a[1] < b[1] for a, b in zip(sizes, sizes[1:]))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=0, max_size=25))
def test_clearly_dominated_is_the_brute_force_rule(raw):
    from momtsp_env import clearly_dominated

    pts = np.array(raw, dtype=float).reshape(-1, 2)
    margin = 1e-7
    want = [any(np.all(q < p * (1 - margin)) for q in pts) for p in pts]
    assert clearly_dominated(pts, margin).tolist() == want
    # never a point of the exact front
    if len(pts):
        assert not clearly_dominated(pts)[non_dominated(pts)].any()


def test_one_look_up_of_a_reference_point_by_name():
    from momtsp_env import REFERENCE_POINTS, standard_reference_point

    for name in ("N50A3", "N50A3 fail@25%", "N50A3_mine", "N50A3#7"):
        assert standard_reference_point(name) == REFERENCE_POINTS["N50A3"]
    for name in ("berlin52-A4", "robot", "N21A2", "n50a3"):
        assert standard_reference_point(name) is None
