"""The array engine of the MOEAs against pymoo's own operators, and both engines end to end."""

import numpy as np
import pytest
from pymoo.algorithms.moo.moead import MOEAD
from pymoo.algorithms.moo.nsga3 import ReferenceDirectionSurvival
from pymoo.core.population import Population
from pymoo.decomposition.tchebicheff import Tchebicheff
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
from pymoo.operators.survival.rank_and_crowding.metrics import get_crowding_function
from pymoo.problems import get_problem

from momtsp_env import normalized_hv, uniform
from solvers import get_solver
from solvers.array_moea import (
    ArrayNSGA3,
    crowding_by_front,
    moead_neighbors,
    moead_replacement,
    rank_and_crowding,
)
from solvers.moea import _ref_dirs
from solvers.operators import MTSPProblem, OrderCrossover


ZDT = get_problem("zdt1")  # any unconstrained 2-objective problem: the survivals only read F


def _objectives(rng, m, ties=True):
    F = rng.random((m, 2))
    if ties:  # repeated values and repeated points, as a converged population has
        F = np.round(F * 6) / 6
    return F


@pytest.mark.parametrize("seed", range(8))
def test_crowding_equals_pymoo_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    cd = get_crowding_function("cd")
    fronts = [_objectives(rng, int(k), ties=seed % 2 == 0) for k in rng.integers(1, 12, size=6)]
    fronts.append(np.full((4, 2), 0.5))  # zero range in both objectives
    fronts.append(np.array([[0.1, 0.9], [0.1, 0.5], [0.1, 0.2]]))  # zero range in one
    F = np.concatenate(fronts)
    starts = np.cumsum([0] + [len(f) for f in fronts])
    ours = crowding_by_front(F, starts)
    theirs = np.concatenate([cd.do(f) for f in fronts])
    assert np.array_equal(ours, theirs)


@pytest.mark.parametrize("seed", range(6))
def test_rank_and_crowding_equals_pymoo_survival(seed):
    rng = np.random.default_rng(seed)
    F = _objectives(rng, 60, ties=seed % 2 == 0)
    pop = Population.new("F", F, "index", np.arange(len(F)))
    survived = RankAndCrowding().do(ZDT, pop, n_survive=25, random_state=np.random.default_rng(seed + 100))
    rows, rank, crowding = rank_and_crowding(F, 25, np.random.default_rng(seed + 100))
    assert np.array_equal(rows, survived.get("index"))
    assert np.array_equal(rank, survived.get("rank")) and np.array_equal(crowding, survived.get("crowding"))


@pytest.mark.parametrize("seed", range(4))
def test_nsga3_survival_equals_pymoo(seed):
    rng = np.random.default_rng(seed)
    ref_dirs = _ref_dirs(12)
    theirs = ReferenceDirectionSurvival(ref_dirs)
    algo = ArrayNSGA3(MTSPProblem.of(uniform(6, 2, seed=0)), OrderCrossover(), None, ref_dirs, seed=0)
    for generation in range(3):  # the normalisation carries state across generations
        F = _objectives(rng, 30, ties=False) + generation
        X = np.arange(len(F))[:, None]
        pop = Population.new("X", X, "F", F)
        kept = theirs.do(ZDT, pop, n_survive=12, random_state=np.random.default_rng(seed))
        algo.random_state = np.random.default_rng(seed)
        algo._survive(X, F)
        assert np.array_equal(np.sort(algo.X[:, 0]), np.sort(kept.get("X")[:, 0]))
        assert np.array_equal(np.sort(algo.opt_X[:, 0]), np.sort(theirs.opt.get("X")[:, 0]))


def test_moead_neighbors_equal_pymoo():
    ref_dirs = _ref_dirs(30)
    algo = MOEAD(ref_dirs=ref_dirs, n_neighbors=7)
    algo.setup(ZDT)
    assert np.array_equal(moead_neighbors(ref_dirs, 7), algo.neighbors)


@pytest.mark.parametrize("seed", range(6))
def test_moead_replacement_equals_the_sequential_rule(seed):
    """pymoo's ParallelMOEAD replaces one offspring after the other; one vectorised step gives the same."""
    rng = np.random.default_rng(seed)
    ref_dirs = _ref_dirs(20)
    neighbors = moead_neighbors(ref_dirs, 5)
    F = _objectives(rng, 20, ties=seed % 2 == 0) + 0.2
    F_off = _objectives(rng, 20, ties=seed % 2 == 0) + 0.2
    order = rng.permutation(20)
    ideal = np.minimum(F.min(axis=0), F_off.min(axis=0))
    expected = F.copy()
    source = np.full(20, -1)
    decomposition = Tchebicheff()
    for k, sub in enumerate(order):  # pymoo's MOEAD._replace, offspring by offspring
        N = neighbors[sub]
        FV = decomposition.do(expected[N], weights=ref_dirs[N], ideal_point=ideal)
        off_FV = decomposition.do(F_off[k][None], weights=ref_dirs[N], ideal_point=ideal)
        better = N[np.where(off_FV < FV)[0]]
        expected[better] = F_off[k]
        source[better] = k
    winner = moead_replacement(F, F_off, order, neighbors, ref_dirs, ideal)
    assert np.array_equal(winner, source)


@pytest.mark.parametrize("name", ["nsga2", "nsga3", "moead"])
def test_both_engines_reach_the_exact_front(name):
    inst = uniform(8, 2, seed=11)
    exact = get_solver("exact").solve(inst, seed=0)
    ref = exact.points.max(axis=0) * 1.1
    target = normalized_hv(exact.points, ref)
    # MOEA/D keeps one solution per weight vector: this front has a point that is no subproblem's
    # Tchebycheff optimum (both engines miss it, for every seed tried: 1.45e-6 of HV)
    tol = 2e-6 if name == "moead" else 1e-12
    for engine in ("array", "pymoo"):
        found = get_solver(name, engine=engine, n_gen=60, progress=False).solve(inst, seed=1)
        assert normalized_hv(found.points, ref) == pytest.approx(target, abs=tol), engine


def test_engine_is_checked():
    with pytest.raises(ValueError, match=r"engine must be one of \['array', 'pymoo'\], got 'numba'"):
        get_solver("nsga2", engine="numba", progress=False).solve(uniform(5, 2, seed=0), seed=0)


def test_moead_offspring_come_from_their_own_subproblems_parents():
    """Without crossover and mutation a child is a copy of one of the two parents drawn for its subproblem."""
    from solvers.array_moea import ArrayMOEAD
    from solvers.operators import InversionLocalSearch

    problem = MTSPProblem.of(uniform(9, 2, seed=3))
    algo = ArrayMOEAD(
        problem,
        OrderCrossover(0.0),
        InversionLocalSearch(inversion_prob=0.0, ls_prob=0.0),
        _ref_dirs(12),
        n_neighbors=4,
        prob_neighbor_mating=1.0,
        seed=0,
    )
    algo.initialize()
    seen = {}
    parents, mutate = algo._parents, algo.mutation._do

    def spy_parents(order):
        seen["P"], seen["X"] = parents(order), algo.X.copy()
        return seen["P"]

    def spy_mutate(problem, off, random_state=None):
        seen["off"] = off.copy()
        return mutate(problem, off, random_state=random_state)

    algo._parents, algo.mutation._do = spy_parents, spy_mutate
    algo._generation()
    X = seen["X"]
    for child, (a, b) in zip(seen["off"], seen["P"]):
        assert np.array_equal(child, X[a]) or np.array_equal(child, X[b])


@pytest.mark.parametrize("seed", range(4))
def test_the_twins_sort_and_survival_equal_pymoo(seed):
    """bench_moea's all-numba twin of NSGA-II: its fronts are pymoo's, and its survivors keep every front but the
    last whole and the last front's most crowded-apart rows (the tie order is its own random stream's)."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    from experiments.scripts.nsga2_twin import _sorted_fronts, _survive

    rng = np.random.default_rng(seed)
    F = _objectives(rng, 50, ties=seed % 2 == 0)
    order, starts = _sorted_fronts(F, len(F))
    theirs = NonDominatedSorting().do(F)
    assert [sorted(order[starts[i] : starts[i + 1]]) for i in range(len(starts) - 1)] == [sorted(f) for f in theirs]
    X = np.arange(len(F))[:, None].astype(np.int64)
    kept, F_kept, cd = _survive(X, F, 20)
    rows, _, crowding = rank_and_crowding(F, 20, np.random.default_rng(seed))
    assert len(kept) == 20 and np.array_equal(F_kept, F[kept[:, 0]])
    ends = np.cumsum([len(f) for f in theirs])
    whole = {int(i) for f, end in zip(theirs, ends) if end <= 20 for i in f}
    assert whole <= set(kept[:, 0].tolist())
    assert np.array_equal(np.sort(cd), np.sort(crowding))  # the same crowding values kept (ties aside)


def test_the_twin_runs_the_default_config_deterministically():
    """bench_moea --twin runs the twin with NSGA-II's default config (its "auto" crossover resolved as the solver
    resolves it): the same seed gives the same population, of distinct solutions, and its loop takes writable arrays
    only (the instance's read-only distances had compiled a second signature of the local search in a cold cache)."""
    from numba.core import types

    from experiments.scripts.nsga2_twin import _run, nsga2_twin
    from solvers import solver_config
    from solvers.encoding import canonical_hashes

    inst = uniform(12, 2, seed=3)
    X, F = nsga2_twin(inst, solver_config("nsga2"), 5, seed=1)
    X2, F2 = nsga2_twin(inst, solver_config("nsga2"), 5, seed=1)
    assert np.array_equal(X, X2) and np.array_equal(F, F2)
    assert len(np.unique(canonical_hashes(X, inst.n, True))) == len(X) == 100
    assert not inst.dist.flags.writeable
    # a read-only argument of the twin's loop (with a cold cache) compiles the local search a second time inside it
    arrays = [t for sig in _run.signatures for t in sig if isinstance(t, types.Array)]
    assert arrays and all(t.mutable for t in arrays), _run.signatures
    with pytest.raises(ValueError, match="OX only"):
        nsga2_twin(inst, solver_config("nsga2", crossover="route"), 1, seed=1)
