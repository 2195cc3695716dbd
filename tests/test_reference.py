"""The PyVRP epsilon-constraint reference solver and its tour split."""

import builtins
import itertools

import numpy as np
import pytest

from momtsp_env import evaluate, normalized_hv, replay, uniform
from solvers import get_solver
from solvers.exact import exact_front
from solvers.reference import split_tour


def test_split_is_optimal():
    inst = uniform(7, 3, seed=4)
    tour = [3, 1, 7, 5, 2, 6, 4]
    for eps in (1.2, 1.6, 2.5, 10.0):
        best = None
        for k in range(1, 4):
            for cuts in itertools.combinations(range(1, 7), k - 1):
                bounds = [0, *cuts, 7]
                routes = [tour[bounds[i] : bounds[i + 1]] for i in range(k)] + [[] for _ in range(3 - k)]
                f1, f2 = evaluate(inst, routes)
                if f2 <= eps and (best is None or f1 < best):
                    best = f1
        got = split_tour(inst, tour, eps)
        if best is None:
            assert got is None
        else:
            assert got is not None and abs(evaluate(inst, got)[0] - best) < 1e-12
            assert evaluate(inst, got)[1] <= eps + 1e-12


def test_reference_front_close_to_exact():
    pytest.importorskip("pyvrp")
    inst = uniform(10, 2, seed=2)
    result = get_solver("reference", time_per_solve=0.2, n_eps=10, bisection_steps=4, progress=False).solve(
        inst, seed=0
    )
    for routes, point in zip(result.routes, result.points):
        assert np.array_equal(replay(inst, routes), point)
    assert np.all(np.diff(result.points[:, 0]) > 0) and np.all(np.diff(result.points[:, 1]) < 0)
    exact, _ = exact_front(inst)
    ref = (8.0, 7.0)
    assert normalized_hv(result.points, ref) >= 0.99 * normalized_hv(exact, ref)


def test_reference_without_pyvrp_says_how_to_install(monkeypatch):
    real_import = builtins.__import__

    def no_pyvrp(name, *args, **kwargs):
        if name == "pyvrp" or name.startswith("pyvrp."):
            raise ImportError("No module named 'pyvrp'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyvrp)
    with pytest.raises(ImportError, match=r"needs PyVRP: pip install 'momtsp\[reference\]'"):
        get_solver("reference", progress=False).solve(uniform(5, 2, seed=0), seed=0)


def test_reference_keeps_its_time_limit():
    """Each PyVRP solve gets at most what is left of ``time_limit`` (the first two solves alone would
    take 2 x time_per_solve = 4 s), and the sweep still returns a feasible front."""
    pytest.importorskip("pyvrp")
    inst = uniform(150, 4, seed=3)
    solver = get_solver("reference", time_limit=1.0, progress=False)
    solver.prepare()
    result = solver.solve(inst, seed=0)
    assert result.info["seconds"] < 2.0
    assert len(result.points) >= 1
    for routes, point in zip(result.routes, result.points):
        assert np.array_equal(replay(inst, routes), point)


def test_the_time_limit_holds_at_any_scale_of_coordinates():
    """At coordinates of 1e9 float rounding made the polishing local search's moves look improving, and it
    cycled up to its 10**6 moves: 7.45 s under time_limit=3 here (48.7 s in the issue), 199 s without one."""
    pytest.importorskip("pyvrp")
    from momtsp_env import Instance
    from solvers.local_search import local_search, neighbor_lists, fresh_origin, WEIGHTED_SUM
    from solvers.encoding import encode

    inst = Instance(np.random.default_rng(1).random((9, 2)) * 1e9, 2)
    solver = get_solver(
        "reference", n_eps=3, time_per_solve=0.2, bisection_steps=2, n_polish=10, time_limit=3, progress=False
    )
    solver.prepare()
    result = solver.solve(inst, seed=0)
    assert result.info["seconds"] <= 1.1 * 3 + 0.2
    x = encode([[1, 2, 3, 4], [5, 6, 7, 8]], 8)
    _, moves = local_search(
        x,
        inst.dist,
        neighbor_lists(inst.dist, 8),
        8,
        2,
        np.array([0.01, 0.99]),
        np.zeros(2),
        np.ones(2),
        WEIGHTED_SUM,
        10**6,
        0,
        *fresh_origin(2),
    )
    assert moves < 100  # a local optimum of 8 targets, not rounding noise
