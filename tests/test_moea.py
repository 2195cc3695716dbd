"""The evolutionary solvers behind the one solver interface (tiny budgets)."""

import math
import time

import numpy as np
import pytest

from momtsp_env import evaluate, normalized_hv, replay, uniform
from solvers import available_solvers, get_solver, solver_config
from solvers.stop import NO_GENERATION_CAP

MOEAS = ["nsga2", "nsga3", "moead", "mogls"]
BUDGET = {
    "nsga2": {"n_gen": 25},
    "nsga3": {"n_gen": 25},
    "moead": {"n_gen": 6},
    "mogls": {"n_iter": 300, "pop_size": 30},
}


@pytest.fixture(scope="module")
def small():
    return uniform(12, 2, seed=7, name="small")


CASES = [(name, engine) for name in MOEAS for engine in (("array", "pymoo") if name != "mogls" else (None,))]


@pytest.mark.parametrize("name,engine", CASES)
def test_solver_contract(name, engine, small):
    history = []
    options = dict(BUDGET[name], **({"engine": engine} if engine else {}))
    solver = get_solver(name, progress=False, **options)
    result = solver.solve(small, seed=3, callback=lambda gen, F: history.append((gen, np.array(F))))
    # points are replayed objective vectors, mutually non-dominated, f1 ascending
    assert len(result) == len(result.points) >= 1
    for routes, point in zip(result.routes, result.points):
        assert np.array_equal(replay(small, routes), point)
        assert np.allclose(evaluate(small, routes), point)
    pts = result.points
    assert np.all(np.diff(pts[:, 0]) > 0) and np.all(np.diff(pts[:, 1]) < 0)
    # the search improved on its initial population
    gens = [g for g, _ in history]
    assert gens == list(range(1, gens[-1] + 1))
    ref = (8.0, 7.0)
    assert normalized_hv(pts, ref) > normalized_hv(history[0][1], ref)
    # same seed, same front; another seed still feasible
    again = get_solver(name, progress=False, **options).solve(small, seed=3)
    assert np.array_equal(again.points, result.points) and again.routes == result.routes


@pytest.mark.parametrize("name,engine", CASES)
def test_time_limit_is_honoured_within_one_generation(name, engine):
    inst = uniform(40, 3, seed=2)
    budget = "n_iter" if name == "mogls" else "n_gen"
    options = {budget: 10**6, "time_limit": 0.4, **({"engine": engine} if engine else {})}
    get_solver(name, progress=False, **dict(options, time_limit=0.05)).solve(inst, seed=0)  # JIT warm-up
    stamps = []
    result = get_solver(name, progress=False, **options).solve(
        inst, seed=0, callback=lambda gen, F: stamps.append(time.perf_counter())
    )
    generation = max(np.diff(stamps)) if len(stamps) > 1 else 0.0
    assert 1 <= result.info["generations"] < 10**6
    # it stops where the next generation, as long as the last, would end past the limit
    assert 0.4 - generation - 0.05 <= result.info["seconds"] <= 0.4 + 0.05  # replay and filtering excluded


@pytest.mark.slow
def test_a_time_limited_solve_at_1000_targets_ends_within_5_percent_of_its_limit():
    # the whole solve, the replay of its front included (it took 1.12-1.18x through the AEC env)
    inst = uniform(1000, 20, seed=1)
    solver = get_solver("nsga2", time_limit=3.0, progress=False)
    solver.prepare()
    start = time.perf_counter()
    result = solver.solve(inst, seed=0)
    wall = time.perf_counter() - start
    assert result.info["generations"] > 5 and len(result) > 1
    assert 0.9 * 3.0 <= wall <= 1.05 * 3.0, f"{wall:.2f} s under a 3 s limit"


def test_registry_errors():
    assert set(MOEAS) <= set(available_solvers())
    with pytest.raises(ValueError, match=r"unknown solver 'nsga4'; valid names are \['nsga2'"):
        get_solver("nsga4")
    with pytest.raises(ValueError, match=r"nsga2 has no config field\(s\) \['pop'\]; valid fields are \[.*'pop_size'"):
        get_solver("nsga2", pop=10)
    assert solver_config("nsga2").pop_size == 100 and solver_config("nsga2").n_gen == 4000
    assert solver_config("moead").n_neighbors == 15 and solver_config("moead").prob_neighbor_mating == 0.7
    assert solver_config("mogls").pop_size == 140 and solver_config("mogls").n_iter == 10000
    assert solver_config("mogls").ls_steps == 30 and solver_config("nsga3").n_ref_dirs == 100
    with pytest.raises(ValueError, match=r"nsga2.n_gen must be in 1..inf, got 0"):
        get_solver("nsga2", n_gen=0, progress=False)
    with pytest.raises(ValueError, match=r"mogls.elite_size must be in 2..inf, got 1"):
        get_solver("mogls", elite_size=1, progress=False)
    with pytest.raises(ValueError, match="elite_size must be in 2..pop_size"):
        get_solver("mogls", elite_size=50, pop_size=20, progress=False).solve(uniform(5, 2, seed=0), seed=0)


def test_single_agent_and_many_agents():
    for n, a in [(8, 1), (6, 5)]:
        inst = uniform(n, a, seed=1)
        result = get_solver("nsga2", n_gen=10, pop_size=20, progress=False).solve(inst, seed=0)
        for routes in result.routes:
            evaluate(inst, routes)
        if a == 1:
            assert len(result) == 1 and result.points[0, 0] == result.points[0, 1]


def test_kernels_compile_before_the_progress_bar_with_a_notice(monkeypatch, capsys):
    import solvers.base as base
    import solvers.moea as moea

    monkeypatch.setattr(base, "_PREPARED", set())
    monkeypatch.setattr(moea, "WARM_NOTICE_S", 0.0)  # as slow as a first run after an install
    inst = uniform(6, 2, seed=1, name="tiny")
    solver = get_solver("nsga2", n_gen=3, pop_size=10, progress=True)
    solver.solve(inst, seed=0)
    err = capsys.readouterr().err
    assert "nsga2 (array): compiling the numba kernels (once per install" in err and "kernels ready in" in err
    assert err.index("compiling") < err.index("nsga2 tiny")  # before the bar starts
    solver.solve(inst, seed=0)
    assert "compiling" not in capsys.readouterr().err  # once per process
    get_solver("nsga2", n_gen=3, pop_size=10, progress=False).solve(inst, seed=0)
    assert base._PREPARED == {"nsga2 (array) ox+route"}  # both crossovers "auto" may run


def test_the_replay_prefilter_keeps_the_front_of_all_solutions():
    """Solver.solve replays only the solutions no other clearly beats; the front equals the one of
    replaying every solution (fresh and from a situation)."""
    from momtsp_env import Situation
    from solvers.base import Solver, pareto_set

    inst = uniform(12, 3, seed=5)
    rng = np.random.default_rng(0)

    class Random(Solver):
        def solve_residual(self, problem, *, seed, callback=None):
            out = []
            for _ in range(60):
                perm = rng.permutation(np.arange(1, problem.n + 1))
                cuts = np.sort(rng.choice(np.arange(problem.n + 1), problem.n_agents - 1))
                out.append([r.tolist() for r in np.split(perm, cuts)])
            self.last = [problem.full_routes(r) for r in out]
            return out, {}

    solver = Random(None)
    for situation in (None, Situation.of(inst, [[1, 2], [3], []])):
        got = solver.solve(inst, situation=situation)
        want = pareto_set(inst, solver.last, {}, situation)
        assert np.array_equal(got.points, want.points) and got.routes == want.routes


def test_one_stopping_object_for_every_config_and_loop():
    from solvers.moea import run_generations
    from solvers.stop import Stop, stop_of, with_stop

    assert stop_of(solver_config("nsga2", n_gen=7, time_limit=2.0, budget="paper")) == Stop(7, 2.0)
    assert stop_of(solver_config("nsga2", n_gen=7, time_limit=2.0)) == Stop(None, 2.0)  # the default: the limit alone
    assert (
        stop_of(solver_config("mogls", n_iter=9))
        == Stop(9, None)
        == stop_of(solver_config("mogls", n_iter=9, budget="paper"))
    )
    assert stop_of(solver_config("reference", time_limit=3.0)) == Stop(None, 3.0)
    assert (
        with_stop(solver_config("mogls"), Stop(2)).n_iter == 2
        and with_stop(solver_config("nsga3"), Stop(3, 1.0)).n_gen == 3
    )
    for stop in (Stop(3, 1.0), Stop(None, 1.0), Stop(5)):  # a Stop set is the Stop read back, whatever the budget
        assert stop_of(with_stop(solver_config("nsga2"), stop)) == Stop(
            stop.generations or NO_GENERATION_CAP, stop.seconds
        )
    with pytest.raises(ValueError, match="has no generations field to take 5"):
        with_stop(solver_config("reference"), Stop(5))
    for bad, message in (
        ({"generations": 0}, "generations must be an int >= 1 or None, got 0"),
        ({"generations": 2.0}, "got 2.0"),
        ({"seconds": -1.0}, "seconds must be a positive finite"),
        ({"seconds": float("inf")}, "got inf"),
    ):
        with pytest.raises(ValueError, match=message):
            Stop(**bad)

    class Counter:  # a search whose generations cost 10 ms each
        def initialize(self):
            self.done = 0

        def step(self):
            time.sleep(0.01)
            self.done += 1
            return self.done

        def front(self):
            return np.ones((1, 2))

        def candidates(self):
            return np.zeros((1, 3), dtype=np.int64), np.ones((1, 2))

    args = dict(progress=False, callback=None, desc="")
    assert run_generations(Counter(), stop=Stop(generations=5), **args)[1]["generations"] == 5
    timed = run_generations(Counter(), stop=Stop(generations=10**6, seconds=0.05), **args)[1]
    # it stops where the next 10 ms generation would end past the limit: within one generation of it, not after
    assert 3 <= timed["generations"] <= 5 and 0.04 <= timed["seconds"] <= 0.052  # 2 ms: the sleep's jitter
    assert run_generations(Counter(), stop=Stop(seconds=1e-9), **args)[1]["generations"] == 1  # the first always runs


def test_a_solver_is_named_by_its_registry_name():
    for name in ("camo", "camo-ia", "mo-parco", "camo-ls", "camo-ia-ls", "nsga2"):
        assert get_solver(name).name == name  # one class serves several names; its progress bars say which


def test_a_tiny_instance_is_the_fastest():
    """The duplicate-free mating stops once every distinct solution is seen (it tried 100 passes per
    generation: NSGA-II took 7 s at n = 1 against 0.1 s at n = 20); the count it stops at is exact."""
    import itertools

    from solvers.encoding import canonical_hashes
    from solvers.operators import distinct_solutions

    for n in range(1, 5):
        for a in range(1, 4):
            X = np.array(list(itertools.permutations(range(n + a - 1))), dtype=np.int64)
            for symmetric in (True, False):
                assert len(np.unique(canonical_hashes(X, n, symmetric))) == distinct_solutions(n, a, symmetric)
    # where it is beyond the cap it says so at once: the full count at N1000A20 took 11 s, inside the first generation
    assert distinct_solutions.__wrapped__(9, 3, True, 10**5) == math.inf  # 9! / 2 = 181,440 orders of one route
    start = time.perf_counter()
    assert distinct_solutions.__wrapped__(1000, 20, True) == math.inf
    assert time.perf_counter() - start < 0.05
    for name in ("nsga2", "nsga3"):
        solver = get_solver(name, n_gen=20, progress=False)
        solver.prepare()
        seconds = {}
        for n in (1, 3, 20):
            start = time.perf_counter()
            solver.solve(uniform(n, 2, seed=0), seed=0)
            seconds[n] = time.perf_counter() - start
        assert seconds[1] < seconds[20] and seconds[3] < seconds[20], (name, seconds)


def test_a_scaled_solve_is_keyed_as_the_paper_budget_that_computes_the_same():
    """The store keys a default ("scaled") solve by the paper-budget config it equals on the set's size: the
    paper's own up to 100 targets, 300 local-search moves at 1,000, no generation cap under a time limit; sets
    of mixed sizes keep the scaled config's own key."""
    from experiments.store import asdict_config, solve_keys
    from momtsp_env import uniform

    def shard(instances, **config):
        return solve_keys("nsga2", asdict_config(solver_config("nsga2", **config)), "S", instances)[:2]

    small, big = [uniform(50, 3, seed=s) for s in (0, 1)], [uniform(1000, 20, seed=0)]
    assert shard(small) == shard(small, budget="paper")
    assert shard(small) == shard(small, budget="paper", crossover="ox")  # "auto" is OX below 500 targets
    assert shard(big) == shard(big, budget="paper", ls_steps=300, crossover="route") != shard(big, budget="paper")
    assert shard(big, time_limit=60.0) == shard(
        big, budget="paper", ls_steps=300, n_gen=NO_GENERATION_CAP, time_limit=60.0, crossover="route"
    )
    assert shard(big, crossover="ox") == shard(big, budget="paper", ls_steps=300)  # a crossover chosen stays
    assert shard(small, time_limit=2.0) == shard(small, budget="paper", n_gen=NO_GENERATION_CAP, time_limit=2.0)
    mixed = small + big
    assert shard(mixed)[0] not in (shard(mixed, budget="paper")[0], shard(mixed, budget="paper", ls_steps=300)[0])


def test_a_scaled_budget_deepens_the_local_search_with_n_and_gives_a_time_limit_the_say(monkeypatch):
    from experiments.store import asdict_config, config_fingerprint
    from momtsp_env import uniform
    from solvers.operators import MTSPProblem
    from solvers.stop import Stop, as_paper_budget, ls_depth, stop_of

    scaled = solver_config("nsga2", n_gen=40)
    assert solver_config("nsga2").budget == "scaled" and solver_config("mogls").budget == "scaled"  # the defaults
    assert stop_of(scaled) == Stop(40, None) and [ls_depth(scaled, n) for n in (20, 100, 150, 1000)] == [
        30,
        30,
        45,
        300,
    ]
    assert ls_depth(solver_config("nsga2", budget="paper"), 1000) == 30
    assert stop_of(solver_config("nsga2", time_limit=5.0)) == Stop(None, 5.0)  # the limit alone
    assert stop_of(solver_config("nsga2", n_gen=40, time_limit=5.0, budget="paper")) == Stop(40, 5.0)  # the count caps
    assert as_paper_budget(scaled, 250) == solver_config("nsga2", n_gen=40, ls_steps=75, budget="paper", crossover="ox")
    assert as_paper_budget(scaled, 500).crossover == "route" and as_paper_budget(scaled, 499).crossover == "ox"
    assert as_paper_budget(solver_config("nsga2", budget="paper"), 1000).crossover == "ox"  # the paper's OX
    assert solver_config("nsga3").crossover == solver_config("moead").crossover == "ox"  # measured for NSGA-II only
    assert as_paper_budget(scaled, None) is scaled
    assert as_paper_budget(solver_config("nsga2", budget="paper"), 900).ls_steps == 30
    with pytest.raises(ValueError, match="budget"):
        solver_config("nsga2", budget="huge")
    paper = asdict_config(solver_config("nsga2", budget="paper"))  # the paper's budget keeps the keys cached before it
    assert config_fingerprint("nsga2", paper, None) == config_fingerprint(
        "nsga2", {k: v for k, v in paper.items() if k != "budget"}, None
    )
    depths = []
    real = MTSPProblem.local_search
    monkeypatch.setattr(
        MTSPProblem,
        "local_search",
        lambda self, X, W, ideal, scale, kind, max_steps, *a: (
            depths.append(max_steps) or real(self, X, W, ideal, scale, kind, max_steps, *a)
        ),
    )
    inst = uniform(200, 4, seed=3)
    for method, field in (("nsga2", "n_gen"), ("mogls", "n_iter")):
        depths.clear()
        front = get_solver(method, **{field: 3}, pop_size=20, progress=False).solve(inst, seed=0)
        assert front.info["generations"] == 3 and set(depths) == {60}, (method, set(depths))  # 30 x 200 / 100
