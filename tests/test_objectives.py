import numpy as np
import pytest

from momtsp_env import Instance, evaluate, giant_tour, replay, replay_many, routes_from_giant_tour


@pytest.fixture
def square():
    # depot at the origin, nodes on the unit square's other corners
    return Instance([[0, 0], [1, 0], [1, 1], [0, 1]], 2)


def test_evaluate_by_hand(square):
    f1, f2 = evaluate(square, [[1, 2, 3], []])
    assert f1 == pytest.approx(4.0) and f2 == pytest.approx(4.0)
    f1, f2 = evaluate(square, [[1], [3, 2]])
    assert f1 == pytest.approx(2 + 2 + np.sqrt(2)) and f2 == pytest.approx(2 + np.sqrt(2))


@pytest.mark.parametrize(
    "routes, match",
    [
        ([[1, 2, 3]], "expected 2, got 1"),
        ([[1, 2], [3], []], "expected 2, got 3"),
        ([[1, 2], [2, 3]], r"node 2 is visited 2 times \(agents \[0, 1\]\)"),
        ([[1, 2], []], r"nodes \[3\] are not visited"),
        ([[0, 1, 2, 3], []], "node 0: the depot 0 is implicit"),
        ([[1, 2, 4], [3]], "node 4: nodes are 1..3"),
        ([[1, -1], [2, 3]], "node -1"),
        ([[1.0, 2.0, 3.0], []], "integer node indices"),
        ([[[1, 2], [3]], []], "flat list"),
        ("123", "list of 2 node lists"),
    ],
)
def test_evaluate_rejects_infeasible(square, routes, match):
    with pytest.raises(ValueError, match=match):
        evaluate(square, routes)
    with pytest.raises(ValueError, match=match):
        replay(square, routes)


def test_giant_tour_roundtrip():
    routes = [[3, 1], [], [2]]
    tour = giant_tour(routes)
    assert tour.tolist() == [0, 3, 1, 0, 0, 2, 0]
    assert routes_from_giant_tour(tour, 3) == routes
    with pytest.raises(ValueError, match="holds 3 zeros, got 4 zeros"):
        routes_from_giant_tour(tour, 2)


def test_replay_equals_evaluate_bitwise():
    rng = np.random.default_rng(5)
    for trial in range(30):
        n, a = int(rng.integers(1, 25)), int(rng.integers(1, 6))
        inst = Instance(rng.random((n + 1, 2)), a)
        owner = rng.integers(0, a, size=n)
        perm = rng.permutation(n) + 1
        routes = [[int(v) for v in perm if owner[v - 1] == k] for k in range(a)]
        assert np.array_equal(replay(inst, routes), evaluate(inst, routes))
    assert replay_many(inst, [routes, routes]).shape == (2, 2)


def test_reference_fronts_reproduced(reference_files):
    for path in reference_files:
        data = np.load(path)
        a = int(data["n_agents"])
        off = data["front_offsets"]
        for i, coords in enumerate(data["coords"]):
            inst = Instance(coords, a)
            tours = data["front_routes"][off[i] : off[i + 1]]
            expected = data["front_points"][off[i] : off[i + 1]]
            solutions = [routes_from_giant_tour(t, a) for t in tours]
            got_eval = np.array([evaluate(inst, s) for s in solutions])
            got_replay = replay_many(inst, solutions)
            np.testing.assert_allclose(got_eval, expected, rtol=0, atol=1e-9)
            assert np.array_equal(got_replay, got_eval)


def test_the_one_pick_rule_normalises_the_front():
    from momtsp_env import pick
    from solvers.base import ParetoSet

    points = np.array([[1.0, 100.0], [1.5, 60.0], [2.0, 50.0]])
    # normalised: (0, 1), (0.5, 0.2), (1, 0): (0.5, 0.5) picks the middle; raw objectives would pick the last
    assert pick(points, (0.5, 0.5)) == 1
    assert int(np.argmin(np.max(points * 0.5, axis=1))) == 2
    assert pick(points, (1, 0)) == 0 and pick(points, (0, 1)) == 2 and pick(points, (3, 0)) == 0
    assert pick(np.array([[2.0, 1.0], [2.0, 1.0]]), (0.5, 0.5)) == 0  # a tie goes to the lower index
    front = ParetoSet(routes=[[[1]], [[2]], [[3]]], points=points)
    rng = np.random.default_rng(0)
    for _ in range(50):
        pts = np.sort(rng.random((6, 2)), axis=0) * [1, -1] + [0, 1]
        w = rng.random(2)
        assert ParetoSet(routes=[[[1]]] * 6, points=pts).pick(w) == pick(pts, w)
    assert front.pick((0.5, 0.5)) == 1
    with pytest.raises(ValueError, match="negative"):
        pick(points, (-1, 2))
    with pytest.raises(ValueError, match="empty front"):
        ParetoSet(routes=[], points=np.zeros((0, 2))).pick((1, 1))
