"""The exact solver against the stored exact fronts and against brute force."""

import itertools

import numpy as np
import pytest

from momtsp_env import Instance, evaluate, non_dominated, normalized_hv, replay, uniform
from solvers import get_solver
from solvers.exact import exact_front, partition_count


def brute_force_front(inst):
    """Every assignment of nodes to agents, every visiting order: the non-dominated (f1, f2)."""
    n, a, d = inst.n, inst.n_agents, inst.dist
    best = {}
    for size in range(n + 1):
        for subset in itertools.combinations(range(1, n + 1), size):
            costs = (
                [
                    d[0, p[0]] + sum(d[p[k], p[k + 1]] for k in range(len(p) - 1)) + d[p[-1], 0]
                    for p in itertools.permutations(subset)
                ]
                if subset
                else [0.0]
            )
            best[frozenset(subset)] = min(costs)
    points = []
    for owner in itertools.product(range(a), repeat=n):
        lengths = [best[frozenset(i + 1 for i in range(n) if owner[i] == k)] for k in range(a)]
        points.append((sum(lengths), max(lengths)))
    pts = np.array(points)
    return pts[non_dominated(pts)]


@pytest.mark.parametrize(
    "n, a, seed", [(1, 1, 0), (1, 3, 1), (4, 2, 2), (6, 3, 3), (7, 2, 4), (8, 2, 5), (6, 4, 6), (8, 3, 7)]
)
def test_exact_equals_brute_force(n, a, seed):
    inst = uniform(n, a, seed=seed)
    points, routes = exact_front(inst)
    expected = brute_force_front(inst)
    assert points.shape == expected.shape
    np.testing.assert_allclose(points, expected, rtol=0, atol=1e-12)
    for p, r in zip(points, routes):
        np.testing.assert_allclose(evaluate(inst, r), p, atol=1e-12)


def _check_reference(path, indices):
    data = np.load(path)
    a, off = int(data["n_agents"]), data["front_offsets"]
    solver = get_solver("exact")
    for i in indices:
        inst = Instance(data["coords"][i], a)
        result = solver.solve(inst, seed=0)
        expected = data["front_points"][off[i] : off[i + 1]]
        assert result.points.shape == expected.shape, i
        np.testing.assert_allclose(result.points, expected, rtol=0, atol=1e-9)
        assert abs(normalized_hv(result.points, data["ref"]) - data["hv_norm"][i]) < 1e-12
        for routes, point in zip(result.routes, result.points):
            assert np.array_equal(replay(inst, routes), point)


def test_exact_reproduces_reference_n12a3(reference_files):
    path = next((f for f in reference_files if f.name.startswith("N12A3")), None)
    if path is None:
        pytest.skip("no N12A3 reference")
    _check_reference(path, range(20))


def test_exact_reproduces_reference_n20a2_sample(reference_files):
    """Every 20th instance here (about 2 s each); ``python -m experiments.scripts.check_exact`` checks all."""
    path = next((f for f in reference_files if f.name.startswith("N20A2")), None)
    if path is None:
        pytest.skip("no N20A2 reference")
    _check_reference(path, range(0, 100, 20))


def test_exact_refuses_beyond_limits():
    assert partition_count(20, 2) == 2**19 and partition_count(3, 5) == 5 and partition_count(14, 3) == 797162
    with pytest.raises(ValueError, match="n=21 exceeds max_nodes=20"):
        get_solver("exact").solve(uniform(21, 2, seed=0))
    with pytest.raises(ValueError, match=r"n=17 with 4 agents has .* partitions, over max_partitions=5e\+07"):
        get_solver("exact").solve(uniform(17, 4, seed=0))
