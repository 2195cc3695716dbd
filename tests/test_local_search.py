"""The MTSP operators: every delta equals the full recomputation, every move keeps feasibility."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from momtsp_env import Instance, evaluate
from solvers import local_search as ls
from solvers.encoding import canonical_hashes, decode, encode, n_var, population_objectives


def random_state(seed, n, a, away=False):
    """A random instance and permutation, and its local-search state. ``away``: the routes start from
    random points (rows n+1.. of an augmented matrix, as a re-plan's) with random offsets."""
    rng = np.random.default_rng(seed)
    inst = Instance(rng.random((n + 1, 2)), a)
    x = rng.permutation(n_var(n, a)).astype(np.int64)
    starts, offsets, base = ls.fresh_origin(a)
    dist = inst.dist
    if away:
        points = rng.random((a, 2))
        coords = np.vstack([inst.coords, points])
        dist = np.sqrt(((coords[:, None] - coords[None]) ** 2).sum(-1))
        starts = np.where(rng.random(a) < 0.7, n + 1 + np.arange(a), 0).astype(np.int64)
        offsets = rng.random(a)
    return rng, (inst, dist, starts, offsets), x, ls.routes_state(x, dist, n, a, starts, offsets)


def routes_of(S):
    R, cnt = S[0], S[1]
    return [R[r, 1 : cnt[r] + 1].tolist() for r in range(len(cnt))]


def check_state(S, problem):
    """Feasible, lengths and prefix lengths and positions consistent with the routes."""
    inst, dist, starts, offsets = problem
    R, cnt, L, P, pr, pi = S
    routes = routes_of(S)
    evaluate(inst, routes)  # raises if infeasible
    for r, route in enumerate(routes):
        assert R[r, 0] == starts[r] and R[r, cnt[r] + 1] == 0
        path = [starts[r], *route, 0]
        prefix = offsets[r] + np.concatenate(([0.0], np.cumsum(dist[path[:-1], path[1:]])))
        np.testing.assert_allclose(P[r, : len(path)], prefix, atol=1e-12)
        np.testing.assert_allclose(L[r], prefix[-1], atol=1e-12)
        for k, v in enumerate(route, start=1):
            assert pr[v] == r and pi[v] == k


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    n=st.integers(2, 18),
    a=st.integers(1, 4),
    move=st.sampled_from(range(5)),
    away=st.booleans(),
)
def test_every_delta_equals_recomputation_and_keeps_feasibility(seed, n, a, move, away):
    """Fresh routes from the depot, and (``away``) routes from robots' own start rows with offsets."""
    rng, problem, x, S = random_state(seed, n, a, away)
    R, cnt, L, P = S[0], S[1], S[2], S[3]
    dist = problem[1]
    nonempty = [r for r in range(a) if cnt[r] > 0]
    if move == 0:  # two_opt
        cands = [(r, i, j) for r in range(a) for i in range(1, cnt[r]) for j in range(i + 1, cnt[r] + 1)]
        if not cands:
            return
        r, i, j = cands[rng.integers(len(cands))]
        expected = {r: ls.delta_two_opt(R, L, dist, r, i, j)}
        ls.apply_two_opt(S, dist, r, i, j)
    elif move == 1:  # or_opt
        cands = [
            (r, i, k, j, rev)
            for r in range(a)
            for k in range(1, 4)
            for i in range(1, cnt[r] - k + 2)
            for j in range(0, cnt[r] + 1)
            if not (i - 1 <= j <= i + k - 1) and cnt[r] - k >= 1
            for rev in (False, True)
        ]
        if not cands:
            return
        r, i, k, j, rev = cands[rng.integers(len(cands))]
        expected = {r: ls.delta_or_opt(R, L, dist, r, i, k, j, rev)}
        ls.apply_or_opt(S, dist, r, i, k, j, rev)
    elif move == 2:  # relocate
        cands = [
            (r1, i, r2, j)
            for r1 in nonempty
            for i in range(1, cnt[r1] + 1)
            for r2 in range(a)
            if r2 != r1
            for j in range(cnt[r2] + 1)
        ]
        if not cands:
            return
        r1, i, r2, j = cands[rng.integers(len(cands))]
        l1, l2 = ls.delta_relocate(R, L, dist, r1, i, r2, j)
        expected = {r1: l1, r2: l2}
        ls.apply_relocate(S, dist, r1, i, r2, j)
    elif move == 3:  # swap
        cands = [
            (r1, i, r2, j)
            for r1 in nonempty
            for r2 in nonempty
            if r2 != r1
            for i in range(1, cnt[r1] + 1)
            for j in range(1, cnt[r2] + 1)
        ]
        if not cands:
            return
        r1, i, r2, j = cands[rng.integers(len(cands))]
        l1, l2 = ls.delta_swap(R, L, dist, r1, i, r2, j)
        expected = {r1: l1, r2: l2}
        ls.apply_swap(S, dist, r1, i, r2, j)
    else:  # two_opt_star
        cands = [
            (r1, i, r2, j)
            for r1 in range(a)
            for r2 in range(a)
            if r2 != r1
            for i in range(cnt[r1] + 1)
            for j in range(cnt[r2] + 1)
        ]
        if not cands:
            return
        r1, i, r2, j = cands[rng.integers(len(cands))]
        l1, l2 = ls.delta_two_opt_star(R, L, P, dist, r1, i, r2, j)
        expected = {r1: l1, r2: l2}
        ls.apply_two_opt_star(S, dist, r1, i, r2, j)
    check_state(S, problem)
    for r, length in expected.items():
        assert abs(S[2][r] - length) < 1e-9, (move, r)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    n=st.integers(1, 30),
    a=st.integers(1, 5),
    kind=st.sampled_from([0, 1]),
    w0=st.floats(0, 1),
)
def test_local_search_is_feasible_and_never_worse(seed, n, a, kind, w0):
    rng, (inst, *_), x, _ = random_state(seed, n, a)
    w = np.array([w0, 1 - w0])
    nbr = ls.neighbor_lists(inst.dist, 6)
    y, steps = ls.local_search(x, inst.dist, nbr, n, a, w, np.zeros(2), np.ones(2), kind, 50, seed, *ls.fresh_origin(a))
    assert sorted(y.tolist()) == list(range(n_var(n, a)))
    fx, fy = evaluate(inst, decode(x, n, a)), evaluate(inst, decode(y, n, a))
    g = (lambda f: max(w * f)) if kind == 1 else (lambda f: float(w @ f))
    assert g(fy) <= g(fx) + 1e-9
    assert steps <= 50
    # deterministic for a seed
    y2, _ = ls.local_search(x, inst.dist, nbr, n, a, w, np.zeros(2), np.ones(2), kind, 50, seed, *ls.fresh_origin(a))
    assert np.array_equal(y, y2)


def test_local_search_improves_a_random_solution_a_lot():
    rng, (inst, *_), x, _ = random_state(3, 60, 3)
    nbr = ls.neighbor_lists(inst.dist, 10)
    y, steps = ls.local_search(
        x, inst.dist, nbr, 60, 3, np.array([1.0, 0.0]), np.zeros(2), np.ones(2), 0, 10**6, 0, *ls.fresh_origin(3)
    )
    assert steps > 50
    assert evaluate(inst, decode(y, 60, 3))[0] < 0.5 * evaluate(inst, decode(x, 60, 3))[0]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(1, 25), a=st.integers(1, 5))
def test_encoding_roundtrip_objectives_and_canonical_hash(seed, n, a):
    rng, (inst, *_), x, _ = random_state(seed, n, a)
    routes = decode(x, n, a)
    assert len(routes) == a
    np.testing.assert_allclose(
        population_objectives(x[None], inst.dist, n, *ls.fresh_origin(a))[0], evaluate(inst, routes), atol=1e-12
    )
    assert decode(encode(routes, n), n, a) == routes
    # the same route set, routes permuted and reversed, hashes the same; a different one does not
    perm = rng.permutation(a)
    shuffled = [routes[p][::-1] if rng.random() < 0.5 else routes[p] for p in perm]
    keys = canonical_hashes(np.stack([encode(routes, n), encode(shuffled, n)]), n, True)
    assert keys[0] == keys[1]
    if n >= 3:
        other = [list(r) for r in routes]
        flat = [v for r in other for v in r]
        i, j = 0, 1
        owner_i = next(k for k, r in enumerate(other) if flat[i] in r)
        owner_j = next(k for k, r in enumerate(other) if flat[j] in r)
        if owner_i != owner_j:
            other[owner_i].remove(flat[i])
            other[owner_j].append(flat[i])
            assert canonical_hashes(encode(other, n)[None], n, True)[0] != keys[0]


def test_neighbor_lists():
    inst = Instance([[0, 0], [0, 1], [0, 2], [0, 4], [0, 8]], 1)
    nbr = ls.neighbor_lists(inst.dist, 2)
    assert nbr.shape == (5, 2)
    assert nbr[1].tolist() == [2, 3] and nbr[4].tolist() == [3, 2]


def test_every_caller_reaches_the_kernel_with_one_signature():
    """The MOEAs' mutation, MOGLS and ``improve`` (a read-only broadcast weight and read-only distances included) compile the local
    search once: a second numba signature costs about 40 s."""
    from solvers import get_solver
    from solvers.local_search import improve, local_search_population
    from momtsp_env import uniform

    inst = uniform(15, 2, seed=1)
    get_solver("nsga2", n_gen=3, progress=False).solve(inst, seed=0)
    get_solver("mogls", n_iter=30, progress=False).solve(inst, seed=0)
    X = np.random.default_rng(0).permutation(16)[None]
    improve(X, inst.dist, np.broadcast_to(np.array([0.5, 0.5]), (1, 2)), seeds=np.array([0]))
    frozen = inst.dist.copy()
    frozen.flags.writeable = False  # as self-improvement's labels hand it over: read-only
    improve(X, frozen, np.array([[0.5, 0.5]]), seeds=np.array([0]))
    assert len(local_search_population.signatures) == 1, "\n".join(str(s) for s in local_search_population.signatures)


def test_a_neighbour_table_made_once_gives_the_same_search_and_a_wrong_one_is_refused():
    from momtsp_env import uniform
    from solvers.local_search import improve, neighbor_lists

    inst = uniform(30, 3, seed=4)
    X = np.random.default_rng(1).permutation(32)[None].repeat(3, axis=0)
    w = np.array([[0.2, 0.8], [0.5, 0.5], [0.9, 0.1]])
    seeds = np.array([0, 1, 2])
    table = neighbor_lists(inst.dist, 6)
    assert np.array_equal(
        improve(X, inst.dist, w, seeds=seeds, neighbors=6), improve(X, inst.dist, w, seeds=seeds, neighbors=table)
    )
    with pytest.raises(ValueError, match=r"\(n\+1, k\) = \(31, k\)"):
        improve(X, inst.dist, w, seeds=seeds, neighbors=table[:-1])
