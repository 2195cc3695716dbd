"""The MOEAs' crossovers on the delimiter encoding: OX and the route exchange."""

import numpy as np
import pytest

from momtsp_env import Situation, residual_of, uniform
from solvers import get_solver
from solvers.encoding import decode
from solvers.operators import MTSPProblem, OrderCrossover, RouteExchange


def _parents(problem, m, seed):
    rs = np.random.default_rng(seed)
    return (
        np.stack([rs.permutation(problem.n_var) for _ in range(m)]),
        np.stack([rs.permutation(problem.n_var) for _ in range(m)]),
        rs,
    )


def _is_subsequence(part, whole):
    it = iter(whole)
    return all(v in it for v in part)


@pytest.mark.parametrize("n, agents", [(12, 2), (40, 5), (30, 1)])
def test_route_exchange_passes_a_whole_route(n, agents):
    problem = MTSPProblem.of(uniform(n, agents, seed=3))
    A, B, rs = _parents(problem, 60, seed=n)
    children = RouteExchange(problem, 1.0).cross(A, B, rs)
    assert children.shape == (2, 60, problem.n_var)
    for child, father in zip(children[0], B):
        assert sorted(child) == list(range(problem.n_var))  # a permutation: every target once
        routes = decode(child, n, agents)
        given = [set(r) for r in decode(father, n, agents) if r]
        # some route of the father lies whole, in its order, inside one route of the child
        assert any(
            any(_is_subsequence([v for v in r if v in g], c) and g <= set(c) for c in routes)
            for g, r in zip(given, [r for r in decode(father, n, agents) if r])
        )


def test_route_exchange_of_a_parent_with_itself_is_that_parent():
    problem = MTSPProblem.of(uniform(30, 4, seed=1))
    A, _, rs = _parents(problem, 20, seed=0)
    children = RouteExchange(problem, 1.0).cross(A, A.copy(), rs)
    for child, parent in zip(children[0], A):
        assert sorted(map(tuple, decode(child, 30, 4))) == sorted(map(tuple, decode(parent, 30, 4)))


def test_route_exchange_from_a_situation_keeps_each_robot_its_own_start():
    inst = uniform(15, 3, seed=2)
    s = Situation.of(inst, [[1, 2], [], [5]], at=[2, 0, 5])
    problem = MTSPProblem(residual_of(inst, s))
    assert not RouteExchange(problem).match  # robots start apart: routes are not interchangeable
    A, B, rs = _parents(problem, 30, seed=1)
    children = RouteExchange(problem, 1.0).cross(A, B, rs)
    assert all(sorted(c) == list(range(problem.n_var)) for c in children.reshape(-1, problem.n_var))


def test_ox_is_unchanged_by_the_shared_mating():
    """OrderCrossover.cross draws the cut points exactly as the operator did before PairCrossover (the cache)."""
    problem = MTSPProblem.of(uniform(20, 3, seed=0))
    A, B, _ = _parents(problem, 10, seed=5)
    got = OrderCrossover(1.0).mate(A, B, np.random.default_rng(7))
    from solvers.operators import _cut_points, order_crossover

    rs = np.random.default_rng(7)
    starts, ends = _cut_points(rs, *A.shape)
    want = np.concatenate([order_crossover(A, B, starts, ends), order_crossover(B, A, starts, ends)])
    np.testing.assert_array_equal(got, want)


def test_crossover_field_is_checked_and_runs():
    with pytest.raises(ValueError, match="crossover"):
        get_solver("nsga2", crossover="pmx")
    inst = uniform(20, 2, seed=0)
    a = get_solver("nsga2", n_gen=30, crossover="route", progress=False).solve(inst, seed=4)
    b = get_solver("nsga2", n_gen=30, crossover="route", progress=False).solve(inst, seed=4)
    np.testing.assert_array_equal(a.points, b.points)  # seeded
