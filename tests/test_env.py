import pickle
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo.test import api_test, render_test, seed_test

import momtsp_env
from momtsp_env import Instance, TchebycheffReward, evaluate, observation_layout, raw_env


def play_random(env, rng, selector=None):
    """Play random legal actions until the end; return per-agent reward sums (float32)."""
    sums = {a: np.zeros(2, dtype=np.float32) for a in env.possible_agents}
    base = env.unwrapped
    while not base.game.done:
        if selector is not None:
            unfinished = [a for a in base.possible_agents if not base.game.finished[base._index[a]]]
            base.select_agent(unfinished[int(rng.integers(len(unfinished)))])
        agent = env.agent_selection
        mask = env.observe(agent)["action_mask"]
        legal = np.flatnonzero(mask)
        assert legal.size > 0, "an active agent always has a legal action"
        env.step(int(legal[rng.integers(legal.size)]))
        for a, r in env.rewards.items():
            sums[a] += r
    return sums


def test_pettingzoo_api_on_scalarised_env():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(TchebycheffReward(momtsp_env.env(n_nodes=8, n_agents=3)), num_cycles=200)


def test_momaland_api_on_vector_env():
    momaland_api = pytest.importorskip("momaland.test.api_test")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        momaland_api.api_test(momtsp_env.env(n_nodes=8, n_agents=3), num_cycles=200)


@pytest.mark.parametrize("turn_rule", ["least_cost", "round_robin"])
def test_seed_test(turn_rule):
    seed_test(lambda: momtsp_env.env(n_nodes=10, n_agents=3, turn_rule=turn_rule), num_cycles=50)


def test_render_test():
    import matplotlib

    matplotlib.use("Agg")
    render_test(lambda render_mode: momtsp_env.env(n_nodes=6, n_agents=2, render_mode=render_mode))


def test_rgb_array_shows_routes():
    env = momtsp_env.env(n_nodes=6, n_agents=2, render_mode="rgb_array")
    env.reset(seed=1)
    before = env.render()
    env.step(int(np.flatnonzero(env.observe(env.agent_selection)["action_mask"])[-1]))
    after = env.render()
    assert before.shape == after.shape and before.dtype == np.uint8 and before.shape[2] == 3
    assert not np.array_equal(before, after)
    env.close()


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 30),
    agents=st.integers(1, 6),
    seed=st.integers(0, 2**31 - 1),
    turn_rule=st.sampled_from(["least_cost", "round_robin", "select"]),
)
def test_random_play_is_feasible_and_rewards_sum_to_objectives(n, agents, seed, turn_rule):
    rule = "least_cost" if turn_rule == "select" else turn_rule
    env = momtsp_env.env(n_nodes=n, n_agents=agents, turn_rule=rule)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    sums = play_random(env, rng, selector=turn_rule == "select")
    base = env.unwrapped
    assert all(env.terminations.values())
    f = evaluate(base.instance, base.game.routes)  # raises if infeasible
    assert np.array_equal(base.current_objectives(), f)
    for agent in env.possible_agents:
        np.testing.assert_allclose(sums[agent], -f, rtol=2e-5, atol=1e-5)
        assert sums[agent].dtype == np.float32


def test_turn_rules():
    inst = Instance([[0, 0], [1, 0], [2, 0], [0, 3], [0, 4]], 3)
    env = raw_env(n_nodes=4, n_agents=3, turn_rule="least_cost")
    env.reset(options={"instance": inst})
    assert env.agent_selection == "agent_0"
    env.step(2)  # agent_0 length 2 -> the tie between agents 1 and 2 goes to agent_1
    assert env.agent_selection == "agent_1"
    env.step(1)  # agent_1 length 1 -> still the smallest among (2, 1, 0): agent_2
    assert env.agent_selection == "agent_2"
    env.step(0)  # agent_2 finishes idle; least cost of (2, 1) is agent_1
    assert env.agent_selection == "agent_1"

    env = raw_env(n_nodes=4, n_agents=3, turn_rule="round_robin")
    env.reset(options={"instance": inst})
    order = []
    for action in (1, 0, 2):  # agent_0 -> 1, agent_1 finishes, agent_2 -> 2
        order.append(env.agent_selection)
        env.step(action)
    assert order == ["agent_0", "agent_1", "agent_2"] and env.agent_selection == "agent_0"


def test_masks_and_last_agent_rule():
    env = raw_env(n_nodes=3, n_agents=2)
    env.reset(seed=0)
    assert env.observe("agent_0")["action_mask"].tolist() == [1, 1, 1, 1]
    env.step(0)  # agent_0 stays idle
    mask = env.observe("agent_1")["action_mask"]
    assert mask.tolist() == [0, 1, 1, 1], "the last active agent must not finish early"
    assert env.observe("agent_0")["action_mask"].tolist() == [0, 0, 0, 0]
    with pytest.raises(ValueError, match=r"agent_1: action 0 .*last active agent and 3 nodes remain"):
        env.step(0)
    env.step(2)
    with pytest.raises(ValueError, match="agent_1: action 2 is illegal: node 2 was already visited"):
        env.step(2)
    with pytest.raises(ValueError, match="agent_1: action 7 is out of range"):
        env.step(7)
    with pytest.raises(ValueError, match="agent_1: action must be an integer"):
        env.step(1.5)
    with pytest.raises(ValueError, match="must be an integer"):
        env.step(None)
    env.step(np.int64(1))
    env.step(3)
    assert env.game.done and all(env.terminations.values())
    assert env.game.routes == [[], [2, 1, 3]]


def test_select_agent():
    env = raw_env(n_nodes=4, n_agents=3)
    env.reset(seed=2)
    env.select_agent("agent_2")
    assert env.agent_selection == "agent_2"
    env.step(0)
    with pytest.raises(ValueError, match="agent_2: it has already returned"):
        env.select_agent("agent_2")
    with pytest.raises(ValueError, match="unknown agent 'robot_1'"):
        env.select_agent("robot_1")
    wrapped = momtsp_env.env(n_nodes=4, n_agents=3)
    wrapped.reset(seed=2)
    wrapped.unwrapped.select_agent("agent_1")
    assert wrapped.agent_selection == "agent_1"


def test_observation_layout_and_contents():
    inst = Instance([[0.5, 0.5], [0.1, 0.2], [0.9, 0.8]], 2)
    env = raw_env(n_nodes=2, n_agents=2)
    env.reset(options={"instance": inst, "preference": (3, 1)})
    lay = observation_layout(2, 2)
    env.step(1)
    obs = env.observe("agent_1")["observation"]
    assert obs.dtype == np.float32 and obs.shape == (lay["preference"].stop,) == (3 * 3 + 5 * 2 + 2,)
    np.testing.assert_allclose(obs[lay["coords"]], inst.coords.ravel(), rtol=1e-6)
    assert obs[lay["visited"]].tolist() == [0, 1, 0]
    np.testing.assert_allclose(obs[lay["position"]], [0.1, 0.2, 0.5, 0.5], rtol=1e-6)
    np.testing.assert_allclose(obs[lay["length"]], [inst.dist[0, 1], 0], rtol=1e-6)
    assert obs[lay["self"]].tolist() == [0, 1]
    np.testing.assert_allclose(obs[lay["preference"]], [0.75, 0.25])
    assert env.observation_space("agent_0").contains(env.observe("agent_0"))


@pytest.mark.parametrize(
    "options, match",
    [
        ({"instance": Instance(np.zeros((4, 2)), 2)}, "n=3, n_agents=2 but this env was built for n_nodes=5"),
        ({"instance": Instance(np.zeros((6, 2)), 3)}, "n_agents=3"),
        ({"instance": np.zeros((6, 2))}, "must be a momtsp_env.Instance"),
        ({"preference": (-1, 2)}, r"non-negative, got \[-1.0, 2.0\]"),
        ({"preference": (0, 0)}, "must not be all zeros"),
        ({"preference": (1, np.nan)}, "finite"),
        ({"preference": (1, 2, 3)}, "two numbers"),
    ],
)
def test_reset_rejects_bad_options(options, match):
    env = raw_env(n_nodes=5, n_agents=2)
    with pytest.raises(ValueError, match=match):
        env.reset(options=options)


def test_reset_warns_on_unknown_option():
    env = raw_env(n_nodes=5, n_agents=2)
    with pytest.warns(UserWarning, match="unknown options"):
        env.reset(options={"instanse": None})


def test_bad_constructor_arguments():
    with pytest.raises(ValueError, match="turn_rule must be one of"):
        raw_env(turn_rule="fastest")
    with pytest.raises(ValueError, match="n_nodes must be >= 1"):
        raw_env(n_nodes=0)
    with pytest.raises(ValueError, match="render_mode must be None or one of"):
        raw_env(render_mode="ansi")


def test_reset_seed_and_pickle():
    a, b = raw_env(n_nodes=5, n_agents=2), raw_env(n_nodes=5, n_agents=2)
    a.reset(seed=9)
    b.reset(seed=9)
    assert np.array_equal(a.instance.coords, b.instance.coords) and np.array_equal(a.preference, b.preference)
    a.reset()
    assert not np.array_equal(a.instance.coords, b.instance.coords), "a later reset without a seed draws anew"
    clone = pickle.loads(pickle.dumps(raw_env(n_nodes=5, n_agents=2, turn_rule="round_robin")))
    assert clone.turn_rule == "round_robin" and clone.n_nodes == 5


@pytest.mark.parametrize("order", ["select_then_last", "last_then_select"])
def test_select_agent_in_any_call_order_keeps_reward_sums(order):
    """Each agent's sum of the rewards last() reports is -(f1, f2), whether select_agent comes before
    or after last() (after it, 499 of 666 random episodes had wrong sums before the fix)."""
    rng = np.random.default_rng(0)
    for episode in range(150):
        n, a = int(rng.integers(1, 12)), int(rng.integers(1, 5))
        env = momtsp_env.env(n_nodes=n, n_agents=a)
        env.reset(seed=episode)
        base = env.unwrapped
        sums = {name: np.zeros(2, dtype=np.float64) for name in env.possible_agents}
        for agent in env.agent_iter():
            if order == "select_then_last" and not base.game.done:
                unfinished = [x for x in base.possible_agents if not base.game.finished[base._index[x]]]
                base.select_agent(unfinished[int(rng.integers(len(unfinished)))])
                agent = env.agent_selection
            obs, reward, terminated, truncated, info = env.last()
            sums[agent] += reward
            if terminated or truncated:
                env.step(None)
                continue
            if order == "last_then_select":
                unfinished = [x for x in base.possible_agents if not base.game.finished[base._index[x]]]
                base.select_agent(unfinished[int(rng.integers(len(unfinished)))])
            legal = np.flatnonzero(base.game.action_mask(base._index[env.agent_selection]))
            env.step(int(legal[rng.integers(legal.size)]))
        f = evaluate(base.instance, base.game.routes)
        for name in env.possible_agents:
            np.testing.assert_allclose(sums[name], -np.asarray(f), rtol=1e-5, atol=1e-5)


def test_infos_carry_the_objectives_from_reset_to_the_end():
    env = momtsp_env.env(n_nodes=5, n_agents=2)
    env.reset(seed=1)
    assert np.array_equal(env.infos["agent_0"]["objectives"], np.zeros(2, dtype=np.float32))
    for agent in env.agent_iter():
        obs, _, terminated, truncated, info = env.last()
        if terminated or truncated:
            f = evaluate(env.unwrapped.instance, env.unwrapped.game.routes)
            assert info["objectives"].dtype == np.float32 and np.allclose(info["objectives"], f)
            env.step(None)
            continue
        env.step(int(np.flatnonzero(obs["action_mask"])[0]))


def test_each_agent_owns_its_reward_and_info_arrays():
    """Rewards, reward sums and infos are one array per agent: writing one agent's leaves the others'."""
    env = raw_env(n_nodes=6, n_agents=3)
    env.reset(seed=2)
    env.step(int(np.flatnonzero(env.game.action_mask(0))[1]))
    before = {
        a: (env.rewards[a].copy(), env._cumulative_rewards[a].copy(), env.infos[a]["objectives"].copy())
        for a in env.agents
    }
    assert np.any(before["agent_1"][0] != 0)
    env.rewards["agent_0"][:] = 99.0
    env._cumulative_rewards["agent_0"][:] = 99.0
    env.infos["agent_0"]["objectives"][:] = 99.0
    for a in ("agent_1", "agent_2"):
        assert np.array_equal(env.rewards[a], before[a][0])
        assert np.array_equal(env._cumulative_rewards[a], before[a][1])
        assert np.array_equal(env.infos[a]["objectives"], before[a][2])
