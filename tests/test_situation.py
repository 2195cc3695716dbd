"""Re-planning from a situation: the situation object, both envs from it, every solver on it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import momtsp_env as me
from momtsp_env import Failure, NewTargets, Situation, replay, situation_after, uniform
from solvers import get_solver
from solvers.exact import exact_front
from solvers.greedy import greedy_routes


def random_plan(rng: np.random.Generator, inst) -> list[list[int]]:
    order = rng.permutation(inst.n) + 1
    cuts = np.sort(rng.integers(0, inst.n + 1, size=inst.n_agents - 1))
    return [part.tolist() for part in np.split(order, cuts)]


def random_situation(seed: int, n: int, a: int, fail: bool, add: int) -> Situation:
    """A random plan driven to a random time, with a failure and new targets."""
    rng = np.random.default_rng(seed)
    inst = uniform(n, a, seed=seed)
    plan = random_plan(rng, inst)
    end = me.events.plan_end(inst, plan)
    t = float(rng.uniform(0, end))
    events = []
    if fail and a > 1:
        events.append(Failure(float(rng.uniform(0, t)), int(rng.integers(a))))
    if add:
        events.append(NewTargets(t, rng.random((add, 2))))
    return situation_after(inst, plan, events, at=t)


# -- the situation itself ------------------------------------------------------------------------
def test_a_fresh_start_is_the_plain_plan():
    inst = uniform(9, 3, seed=2)
    routes = [[1, 2, 3], [], [4, 5, 6, 7, 8, 9]]
    start = Situation.start(inst)
    assert np.array_equal(replay(inst, routes, start), replay(inst, routes))
    assert np.array_equal(start.objectives(routes), me.evaluate(inst, routes))
    residual = start.residual()
    assert residual.instance is inst and residual.dist is not None and not residual.starts.any()
    assert residual.symmetric and residual.full_routes(routes) == routes


def test_objectives_count_what_was_travelled_and_failed_robots_stay():
    inst = me.Instance(np.array([[0, 0], [1, 0], [2, 0], [0, 1], [0, 3]], dtype=float), 2)
    # robot 0 visited 1 and is halfway to 2; robot 1 visited 3 and failed there
    s = Situation.of(inst, [[1], [3]], at=[(1.5, 0.0), 3], failed=[1])
    assert np.allclose(s.travelled, [1.5, 1.0])
    routes = [[1, 2, 4], [3]]
    # robot 0: 1.5 + 0.5 (to 2) + sqrt(4 + 9) (to 4) + 3 (home); robot 1: 1.0, it does not drive home
    l0 = 1.5 + 0.5 + np.sqrt(13.0) + 3.0
    assert np.allclose(replay(inst, routes, s), [l0 + 1.0, l0])
    assert np.allclose(s.objectives(s.suffixes(routes)), replay(inst, routes, s))
    with pytest.raises(ValueError, match="robot 1 has failed and cannot move again"):
        replay(inst, [[1, 2], [3, 4]], s)
    with pytest.raises(ValueError, match=r"robot 0's route must start with its executed stops \[1\]"):
        replay(inst, [[2, 1, 4], [3]], s)
    with pytest.raises(ValueError, match="nodes \\[4\\] are not visited"):
        replay(inst, [[1, 2], [3]], s)


def test_a_failed_robot_counts_in_the_makespan():
    inst = me.Instance(np.array([[0, 0], [5, 0], [0, 0.5]], dtype=float), 2)
    s = Situation.of(inst, [[1], []], at=[1, 0], failed=[0])  # robot 0 drove 5 and failed at node 1
    f = replay(inst, [[1], [2]], s)
    assert np.allclose(f, [5.0 + 1.0, 5.0])  # f2 is the failed robot's 5, not robot 1's 1


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda i: Situation.of(i, [[1]]), "one list of visited targets per robot \\(2\\), got 1"),
        (lambda i: Situation.of(i, [[1], [1]]), "target 1 is visited twice: by robot 0 and robot 1"),
        (lambda i: Situation.of(i, [[9], []]), "executed\\[0\\] entry 0 is 9: targets are 1..4"),
        (
            lambda i: Situation.of(i, [[1], []], at=[2, 0]),
            "robot 0 is at node 2, but a robot stands on the depot or on the last",
        ),
        (lambda i: Situation.of(i, [[1], []], at=[(np.nan, 0.2), 0]), "robot 0's position must be finite"),
        (
            lambda i: Situation.of(i, [[1], []], travelled=[0.01, 0.0]),
            "robot 0 has travelled 0.01, but its executed stops",
        ),
        (
            lambda i: Situation.of(i, [[1], []], travelled=[-1.0, 0.0]),
            "robot 0's travelled distance must be finite and >= 0",
        ),
        (lambda i: Situation.of(i, [[1], []], failed=[2]), "failed robot 2 is unknown: robots are 0..1"),
        (lambda i: Situation.of(i, [[1], []], failed=[0, 0]), "robot 0 fails twice"),
        (lambda i: Situation.of(i, [[1], []], failed=[0, 1]), "every robot has failed and 3 targets remain"),
        (
            lambda i: situation_after(i, [[1, 2], [3, 4]], [Failure(0.1, 5)]),
            "event 0: robot 5 is unknown; robots are 0..1",
        ),
        (
            lambda i: situation_after(i, [[1, 2], [3, 4]], [Failure(0.1, 1), Failure(0.2, 1)]),
            "event 1: robot 1 fails twice",
        ),
        (
            lambda i: situation_after(i, [[1, 2], [3, 4]], [Failure(99.0, 0)]),
            "event 0 at time 99 is after the plan has ended",
        ),
        (
            lambda i: situation_after(i, [[1, 2], [3, 4]], [NewTargets(0.1, np.array([[0.2, np.nan]]))]),
            "event 0: new target 0 has a non-finite coordinate",
        ),
        (lambda i: situation_after(i, [[1, 2], [3, 4]], [Failure(-1.0, 0)]), "event 0 time must be >= 0"),
    ],
)
def test_bad_situations_are_refused_naming_the_entry(make, message):
    with pytest.raises(ValueError, match=message):
        make(uniform(4, 2, seed=0))


def test_a_point_needs_euclidean_distances():
    inst = uniform(4, 2, seed=0)
    rounded = me.Instance(inst.coords, 2, dist=np.round(inst.dist, 1))
    with pytest.raises(ValueError, match="not the Euclidean ones"):
        Situation.of(rounded, [[1], []], at=[(0.3, 0.3), 0], travelled=[5.0, 0.0])
    with pytest.raises(ValueError, match="new targets need Euclidean distances"):
        situation_after(rounded, [[1, 2], [3, 4]], [NewTargets(0.0, np.array([[0.5, 0.5]]))])


def test_driving_a_plan():
    inst = uniform(10, 3, seed=5)
    plan = [[1, 2, 3], [4, 5, 6, 7], [8, 9, 10]]
    lengths = me.route_lengths(inst.dist, plan)
    for t in np.linspace(0, lengths.max(), 9):
        s = me.drive(inst, plan, float(t))
        assert np.allclose(s.travelled, np.minimum(t, lengths))
        for k, route in enumerate(plan):
            arrive = np.cumsum(inst.dist[[0, *route[:-1]], route])
            assert list(s.executed[k]) == [v for v, when in zip(route, arrive) if when <= t + 1e-12]
    end = me.drive(inst, plan, float(lengths.max()))
    assert (end.node == 0).all() and end.remaining.size == 0
    front = get_solver("nsga2", n_gen=2, progress=False).solve(inst, seed=0, situation=end)
    assert len(front) == 1 and np.allclose(front.points[0], me.evaluate(inst, plan))


# -- the envs from a situation -------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(6))
def test_envs_play_from_a_situation(seed):
    s = random_situation(seed, 9, 3, fail=seed % 2 == 0, add=seed % 3)
    inst, rng = s.instance, np.random.default_rng(seed)
    start = me.objectives.objectives_from_lengths(s.travelled)  # what was travelled: the envs' objectives at reset
    # AEC: random legal play; reward sums are minus the remaining part of (f1, f2)
    env = me.raw_env(n_nodes=inst.n, n_agents=inst.n_agents)
    env.reset(options={"situation": s})
    lay = env._layout
    obs = env.observe(env.agent_selection)["observation"]
    assert np.allclose(obs[lay["length"]], s.travelled, atol=1e-6)
    assert np.allclose(obs[lay["position"]].reshape(-1, 2), s.point, atol=1e-6)
    assert np.array_equal(obs[lay["finished"]], s.failed.astype(np.float32))
    assert not env.game.finished[env.game.next_agent(-1)]
    total = np.zeros(2)
    while not env.game.done:
        mask = env.observe(env.agent_selection)["action_mask"]
        env.step(int(rng.choice(np.flatnonzero(mask))))
        total += env.rewards[env.agent_selection]
    final = env.current_objectives()
    assert np.allclose(-total, final - start, atol=1e-5)
    assert np.allclose(final, replay(inst, env.game.routes, s))
    s.suffixes(env.game.routes)  # the executed stops are kept, failed robots did not move
    # parallel: the same
    penv = me.parallel_env(n_nodes=inst.n, n_agents=inst.n_agents)
    obs, infos = penv.reset(options={"situation": s})
    assert all(infos[f"agent_{k}"]["finished"] for k in np.flatnonzero(s.failed))
    total = np.zeros(2)
    while penv.agents:
        acts = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in penv.agents}
        obs, rew, *_ = penv.step(acts)
        total += next(iter(rew.values()))
    assert np.allclose(-total, penv.current_objectives() - start, atol=1e-5)
    assert np.allclose(penv.current_objectives(), replay(inst, penv.game.routes, s))


def test_reset_refuses_a_situation_of_another_size():
    s = random_situation(0, 9, 3, fail=False, add=2)
    with pytest.raises(
        ValueError, match="options\\['situation'\\] has n=11, n_agents=3 but this env was built for n_nodes=9"
    ):
        me.raw_env(n_nodes=9, n_agents=3).reset(options={"situation": s})
    with pytest.raises(ValueError, match="must be a momtsp_env.Situation"):
        me.parallel_env(n_nodes=9, n_agents=3).reset(options={"situation": "s"})


# -- every solver on situations ------------------------------------------------------------------
FAST = {
    "nsga2": {"n_gen": 4, "pop_size": 20, "progress": False},
    "nsga3": {"n_gen": 4, "progress": False},
    "moead": {"n_gen": 4, "progress": False},
    "mogls": {"n_iter": 30, "progress": False},
    "exact": {},
    "camo": {"n_preferences": 5},
    "camo-ia": {"n_preferences": 3},
    "mo-parco": {"n_preferences": 5},
    "camo-ls": {"n_preferences": 5},
    "repair": {},
}


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), n=st.integers(3, 9), a=st.integers(1, 3), fail=st.booleans(), add=st.integers(0, 2))
def test_every_solver_replans_feasibly(seed, n, a, fail, add):
    """Every remaining target exactly once, the executed stops unchanged, failed robots never moving
    again, and the reported points are the situation's objectives of the routes."""
    s = random_situation(seed, n, a, fail, add)
    for name, cfg in FAST.items():
        front = get_solver(name, **cfg).solve(s.instance, seed=seed, situation=s)
        for routes, point in zip(front.routes, front.points):
            suffixes = s.suffixes(routes)  # raises if a prefix changed or a failed robot moved
            assert np.allclose(point, s.objectives(suffixes)), name
            assert np.allclose(point, replay(s.instance, routes, s)), name
    greedy = greedy_routes(s.instance, (0.3, 0.7), s)
    replay(s.instance, greedy, s)


def test_repair_keeps_the_plan_and_inserts_the_orphans():
    inst = me.Instance(np.array([[0, 0], [1, 0], [2, 0], [0, 1], [0, 2]], dtype=float), 2)
    s = situation_after(inst, [[1, 2], [3, 4]], [Failure(1.0, 1), NewTargets(1.0, np.array([[3.0, 0.0]]))])
    assert s.planned == ((2,), (4,)) and list(s.executed[1]) == [3]
    front = get_solver("repair").solve(s.instance, situation=s)
    # robot 0 keeps 2, then 5 (3, 0) is cheapest after it, and 4 (the failed robot's) goes where it costs least
    assert len(front) == 1
    route0 = front.routes[0][0]
    assert route0[:2] == [1, 2] and sorted(route0[2:]) == [4, 5] and front.routes[0][1] == [3]
    with pytest.raises(ValueError, match="repair needs the current plan"):
        get_solver("repair").solve(inst, situation=Situation.start(inst))


def _brute_front(s: Situation) -> np.ndarray:
    """Every assignment and order of the remaining targets to the active robots."""
    left, active = s.remaining.tolist(), s.active.tolist()
    points = []
    for labels in itertools.product(range(len(active)), repeat=len(left)):
        groups = [[v for v, lab in zip(left, labels) if lab == r] for r in range(len(active))]
        for orders in itertools.product(*[list(itertools.permutations(g)) for g in groups]):
            suffixes = [[] for _ in range(s.instance.n_agents)]
            for r, order in zip(active, orders):
                suffixes[r] = list(order)
            points.append(s.objectives(suffixes))
    points = np.array(points)
    return points[me.non_dominated(points)]


@pytest.mark.parametrize("seed", range(4))
def test_exact_replan_equals_brute_force(seed):
    s = random_situation(seed + 10, 5, 2, fail=False, add=1)
    residual = s.residual()
    points, _ = exact_front(residual)
    brute = _brute_front(s)
    assert np.allclose(np.sort(points, axis=0), np.sort(brute, axis=0))
    front = get_solver("exact").solve(s.instance, situation=s)
    assert np.allclose(front.points, brute[np.lexsort((brute[:, 1], brute[:, 0]))])
