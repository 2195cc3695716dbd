"""The simultaneous-move ParallelEnv: PettingZoo's tests, random play, conflicts, agreement with the AEC env."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo.test import parallel_api_test, parallel_seed_test

import momtsp_env
from momtsp_env import Instance, ParallelTchebycheffReward, check_routes, evaluate, parallel_env, replay


def play_random(env, rng, instance=None, preference=None):
    """Random legal joint actions until the end; returns per-agent reward sums and the infos seen."""
    obs, infos = env.reset(
        seed=int(rng.integers(1 << 30)),
        options={"instance": instance, "preference": preference} if instance is not None else None,
    )
    sums = {a: np.zeros(2, dtype=np.float32) for a in env.possible_agents}
    steps = 0
    while env.agents:
        actions = {}
        for agent in env.agents:
            legal = np.flatnonzero(obs[agent]["action_mask"])
            actions[agent] = int(legal[rng.integers(legal.size)]) if legal.size else 0
        obs, rewards, terms, truncs, infos = env.step(actions)
        for a, r in rewards.items():
            sums[a] += r
        steps += 1
        assert steps <= 10 * (env.unwrapped.n_nodes + env.unwrapped.n_agents), "no progress"
    return sums, infos


def test_pettingzoo_parallel_api_on_scalarised_env():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        parallel_api_test(ParallelTchebycheffReward(parallel_env(n_nodes=8, n_agents=3)), num_cycles=200)
        parallel_api_test(parallel_env(n_nodes=8, n_agents=3), num_cycles=200)


@pytest.mark.parametrize("rule", ["nearest", "lowest_index"])
def test_pettingzoo_parallel_seed_test(rule):
    # the seed test samples actions without masks: illegal ones make the agent stay
    parallel_seed_test(
        lambda: parallel_env(n_nodes=10, n_agents=3, conflict_rule=rule, illegal_action="stay"), num_cycles=50
    )


def test_momaland_has_no_parallel_api_test():
    """MOMAland 0.2.0's api_test is for AEC envs only (its parallel tests wrap its own env modules)."""
    api = pytest.importorskip("momaland.test.api_test")
    assert not hasattr(api, "parallel_api_test")


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 30),
    a=st.integers(1, 6),
    seed=st.integers(0, 10_000),
    rule=st.sampled_from(["nearest", "lowest_index"]),
)
def test_random_play_is_feasible_and_rewards_sum_to_the_objectives(n, a, seed, rule):
    rng = np.random.default_rng(seed)
    env = parallel_env(n_nodes=n, n_agents=a, conflict_rule=rule)
    sums, infos = play_random(env, rng)
    base = env.unwrapped
    routes = base.game.routes
    check_routes(routes, n, a)
    f = replay(base.instance, routes)
    assert np.array_equal(f, base.current_objectives())  # the AEC env's replay gives the same sums
    for agent in env.possible_agents:
        assert np.allclose(sums[agent], -f.astype(np.float32), rtol=1e-5, atol=1e-5)
        assert np.allclose(infos[agent]["objectives"], f.astype(np.float32))


def _two_agent_game(rule):
    inst = Instance(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.3, 0.0]]), 2)
    env = parallel_env(n_nodes=3, n_agents=2, conflict_rule=rule)
    env.reset(options={"instance": inst})
    return env


def test_conflicts_by_rule():
    env = _two_agent_game("nearest")
    env.step({"agent_0": 3, "agent_1": 1})  # agent 0 at node 3 (0.3, 0), agent 1 at node 1 (1, 0)
    obs, _, _, _, infos = env.step({"agent_0": 2, "agent_1": 2})  # node 2: agent 0 is nearer
    assert env.unwrapped.game.routes == [[3, 2], [1]] and infos["agent_1"]["moved"] is False
    env = _two_agent_game("lowest_index")
    env.step({"agent_0": 1, "agent_1": 1})
    assert env.unwrapped.game.routes == [[1], []]
    env = _two_agent_game("priority")
    env.unwrapped.set_priorities({"agent_0": 0.2, "agent_1": 0.7})
    env.step({"agent_0": 1, "agent_1": 1})
    assert env.unwrapped.game.routes == [[], [1]]
    with pytest.raises(ValueError, match="needs the agents' priorities"):
        env.step({"agent_0": 2, "agent_1": 2})


def test_everyone_finishing_early_is_refused_to_the_lowest_index():
    env = _two_agent_game("nearest")
    env.step({"agent_0": 0, "agent_1": 0})  # both want to finish with 3 nodes left: agent 0 stays
    game = env.unwrapped.game
    assert list(game.finished) == [False, True]
    with pytest.raises(ValueError, match="last active agent and 3 nodes remain"):
        env.step({"agent_0": 0})
    env.step({"agent_0": 1})
    env.step({"agent_0": 2})
    obs, rewards, terms, _, infos = env.step({"agent_0": 3})
    assert all(terms.values()) and env.agents == [] and game.routes == [[1, 2, 3], []]


def test_illegal_actions_raise_or_stay():
    env = _two_agent_game("nearest")
    env.step({"agent_0": 1, "agent_1": 2})
    with pytest.raises(ValueError, match="agent_1: action 1 is illegal: node 1 was already visited"):
        env.step({"agent_0": 3, "agent_1": 1})
    with pytest.raises(ValueError, match="agent_1: no action given"):
        env.step({"agent_0": 3})
    with pytest.raises(ValueError, match="out of range"):
        env.step({"agent_0": 9, "agent_1": 3})
    lax = parallel_env(n_nodes=3, n_agents=2, illegal_action="stay")
    lax.reset(seed=0)
    lax.step({"agent_0": 1, "agent_1": 2})
    *_, infos = lax.step({"agent_0": 1, "agent_1": 3})
    assert infos["agent_0"]["illegal_action"] and lax.unwrapped.game.routes == [[1], [2, 3]]


def test_finished_agents_stay_in_the_episode_and_get_the_team_reward():
    env = parallel_env(n_nodes=4, n_agents=2)
    obs, infos = env.reset(seed=3)
    keys = {a: set(i) for a, i in infos.items()}
    obs, rewards, _, _, infos = env.step({"agent_0": 0, "agent_1": 1})  # agent 0 stays idle at the depot
    assert {a: set(i) for a, i in infos.items()} == keys  # the same info keys as at reset
    # a finished agent has one legal action, 0, a no-op (SMAC's convention), and its info says it is finished
    assert "agent_0" in env.agents and obs["agent_0"]["action_mask"].tolist() == [1, 0, 0, 0, 0]
    assert infos["agent_0"]["finished"] and not infos["agent_1"]["finished"]
    sums = {a: rewards[a].copy() for a in rewards}
    while env.agents:
        legal = np.flatnonzero(obs["agent_1"]["action_mask"][1:]) + 1
        obs, rewards, *_ = env.step({"agent_0": 0, "agent_1": int(legal[0])})
        for a in rewards:
            sums[a] += rewards[a]
    f = evaluate(env.unwrapped.instance, env.unwrapped.game.routes)
    assert np.allclose(sums["agent_0"], -np.asarray(f, dtype=np.float32)) and env.unwrapped.game.routes[0] == []


def test_observation_layout_matches_the_aec_env():
    inst = momtsp_env.uniform(6, 2, seed=1)
    par = parallel_env(n_nodes=6, n_agents=2)
    obs, _ = par.reset(options={"instance": inst, "preference": (0.3, 0.7)})
    aec = momtsp_env.env(n_nodes=6, n_agents=2)
    aec.reset(options={"instance": inst, "preference": (0.3, 0.7)})
    for agent in aec.possible_agents:
        assert np.array_equal(obs[agent]["observation"], aec.observe(agent)["observation"])
        assert np.array_equal(obs[agent]["action_mask"], aec.observe(agent)["action_mask"])


def test_rgb_array_render_of_the_parallel_env():
    import matplotlib

    matplotlib.use("Agg")
    env = parallel_env(n_nodes=6, n_agents=2, render_mode="rgb_array")
    env.reset(seed=1)
    image = env.render()
    assert image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8
    env.close()


def test_stay_has_a_step_limit_in_both_envs():
    """A policy that keeps choosing a visited node ends its episode by truncation, in both envs."""
    par = parallel_env(n_nodes=4, n_agents=2, illegal_action="stay")
    assert par.max_steps == 4 * (4 + 2) and parallel_env(n_nodes=4, n_agents=2).max_steps is None
    par.reset(seed=0)
    par.step({"agent_0": 1, "agent_1": 2})
    steps, trunc = 1, {}
    while par.agents:
        _, _, _, trunc, infos = par.step({"agent_0": 1, "agent_1": 2})  # both visited: illegal, ignored
        steps += 1
        assert infos["agent_0"]["illegal_action"] and infos["agent_1"]["illegal_action"]
    assert steps == par.max_steps and all(trunc.values()) and not par.unwrapped.game.done

    aec = momtsp_env.env(n_nodes=4, n_agents=2, illegal_action="stay", max_steps=7)
    aec.reset(seed=0)
    aec.step(1)
    steps = 1
    for agent in aec.agent_iter():
        *_, termination, truncation, info = aec.last()
        if termination or truncation:
            aec.step(None)
            continue
        aec.step(1)  # node 1 is visited: illegal, the agent stays
        steps += 1
        assert aec.infos[agent]["illegal_action"] or not aec.agents
    assert steps == 7 and not aec.unwrapped.game.done
    with pytest.raises(ValueError, match="max_steps must be a positive integer or None, got 0"):
        momtsp_env.env(n_nodes=4, n_agents=2, max_steps=0)
    with pytest.raises(ValueError, match="illegal_action must be one of"):
        momtsp_env.env(n_nodes=4, n_agents=2, illegal_action="ignore")
