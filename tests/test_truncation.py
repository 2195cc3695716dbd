"""A truncated episode is charged for the plan it left unfinished (#41 item 1): doing nothing under
``illegal_action="stay"`` must never beat a legal play, in both envs and through the scalar wrappers."""

from __future__ import annotations

import numpy as np
import pytest

import momtsp_env
from momtsp_env.game import MomtspGame
from momtsp_env.wrappers import ParallelTchebycheffReward, TchebycheffReward


def _random_parallel_play(env, rng) -> tuple[np.ndarray, float | None]:
    """Random legal joint actions to the end; returns the vector return of agent_0 (and the scalar one for a
    wrapped env)."""
    base = env.unwrapped
    total, scalar = np.zeros(2), 0.0
    while env.agents:
        masks = base._masks()
        actions = {a: int(rng.choice(np.flatnonzero(masks[base._index[a]]))) for a in env.agents}
        _, rewards, *_ = env.step(actions)
        value = rewards["agent_0"]
        if np.ndim(value):
            total += value
        else:
            scalar += value
    return total, scalar


def _nothing_parallel(env) -> tuple[np.ndarray, float, dict]:
    total, scalar, info = np.zeros(2), 0.0, {}
    while env.agents:
        _, rewards, _, trunc, infos = env.step({a: env.unwrapped.n_nodes + 1 for a in env.agents})  # out of range
        value = rewards["agent_0"]
        if np.ndim(value):
            total += value
        else:
            scalar += value
        info = infos["agent_0"]
    assert all(trunc.values())
    return total, scalar, info


@pytest.mark.parametrize("seed", [0, 3, 7])
def test_doing_nothing_in_the_parallel_env_never_beats_a_legal_play(seed):
    rng = np.random.default_rng(seed)
    env = momtsp_env.parallel_env(n_nodes=10, n_agents=3, illegal_action="stay")
    env.reset(seed=seed)
    nothing, _, info = _nothing_parallel(env)
    np.testing.assert_allclose(nothing, -info["completion_bound"], rtol=1e-5)
    np.testing.assert_allclose(env.unwrapped.charged_objectives(), info["completion_bound"], rtol=1e-6)
    for _ in range(30):
        env.reset(seed=seed)
        legal, _ = _random_parallel_play(env, rng)
        assert (legal >= nothing).all(), (legal, nothing)  # every objective: a legal play is never worse
    wrapped = ParallelTchebycheffReward(
        momtsp_env.parallel_env(n_nodes=10, n_agents=3, illegal_action="stay"), weights=(0.5, 0.5)
    )
    wrapped.reset(seed=seed)
    _, scalar_nothing, _ = _nothing_parallel(wrapped)
    for _ in range(30):
        wrapped.reset(seed=seed)
        _, scalar = _random_parallel_play(wrapped, rng)
        assert scalar > scalar_nothing
    assert scalar_nothing < 0  # the probe returned 0.0


def _aec_play(env, rng, legal: bool) -> tuple[np.ndarray, float, dict]:
    base = env.unwrapped
    vector, scalar, info = np.zeros(2), 0.0, {}
    for agent in env.agent_iter():
        _, reward, terminated, truncated, info = env.last()
        if agent == "agent_0":
            if np.ndim(reward):
                vector += reward
            else:
                scalar += reward
        if terminated or truncated:
            env.step(None)
            continue
        if legal:
            env.step(int(rng.choice(np.flatnonzero(base.game.action_mask(base._index[agent])))))
        else:
            env.step(base.n_nodes + 1)
    return vector, scalar, info


@pytest.mark.parametrize("seed", [1, 4])
def test_doing_nothing_in_the_aec_env_never_beats_a_legal_play(seed):
    rng = np.random.default_rng(seed)
    env = momtsp_env.env(n_nodes=8, n_agents=2, illegal_action="stay")
    env.reset(seed=seed)
    nothing, _, info = _aec_play(env, rng, legal=False)
    np.testing.assert_allclose(nothing, -info["completion_bound"], rtol=1e-5)
    for _ in range(20):
        env.reset(seed=seed)
        legal, _, _ = _aec_play(env, rng, legal=True)
        assert (legal >= nothing).all()
    wrapped = TchebycheffReward(momtsp_env.env(n_nodes=8, n_agents=2, illegal_action="stay"), weights=(0.3, 0.7))
    wrapped.reset(seed=seed)
    _, scalar_nothing, _ = _aec_play(wrapped, rng, legal=False)
    for _ in range(20):
        wrapped.reset(seed=seed)
        _, scalar, _ = _aec_play(wrapped, rng, legal=True)
        assert scalar > scalar_nothing


def _random_moves(game: MomtspGame, rng, count: int) -> list[tuple[int, int]]:
    """Up to ``count`` random legal moves applied to ``game``; returns them."""
    moves = []
    while len(moves) < count and not game.done:
        agent = int(rng.choice(np.flatnonzero(~game.finished)))
        legal = np.flatnonzero(game.action_mask(agent))
        if legal.size:
            action = int(rng.choice(legal))
            game.apply(agent, action)
            moves.append((agent, action))
    return moves


def test_the_completion_bound_dominates_every_completion_from_any_state():
    rng = np.random.default_rng(0)
    for trial in range(40):
        n, a = int(rng.integers(1, 9)), int(rng.integers(1, 4))
        inst = momtsp_env.uniform(n, a, seed=trial)
        game = MomtspGame(inst)
        prefix = _random_moves(game, rng, int(rng.integers(0, n + a)))
        bound = game.completion_bound()
        for _ in range(10):  # random legal completions of that state
            again = MomtspGame(inst)
            for agent, action in prefix:
                again.apply(agent, action)
            _random_moves(again, rng, 10 * (n + a))
            assert again.done and (again.objectives() <= bound + 1e-9).all(), (again.objectives(), bound)
        if game.done:
            np.testing.assert_array_equal(bound, game.objectives())


@pytest.mark.parametrize("make", [momtsp_env.env, momtsp_env.parallel_env], ids=["aec", "parallel"])
@pytest.mark.parametrize("bounded", [False, True])
def test_both_envs_have_space_dicts_and_a_global_state_without_the_self_one_hot(make, bounded):
    env = make(n_nodes=6, n_agents=3, bounded=bounded)
    base = env.unwrapped
    with pytest.raises(ValueError, match="state\\(\\) before reset\\(\\)"):
        base.state()
    env.reset(seed=2)
    assert set(base.observation_spaces) == set(base.action_spaces) == set(base.possible_agents)
    assert all(base.observation_spaces[a] is base.observation_space(a) for a in base.possible_agents)
    state = base.state()
    assert state.shape == base.state_space.shape == (3 * 7 + 4 * 3 + 2,) and state.dtype == np.float32
    assert base.state_space.contains(state)
    lay = base._layout
    for agent in base.possible_agents:
        obs = env.observe(agent) if make is momtsp_env.env else base._observations()[agent]
        vector = obs["observation"]
        own = vector[lay["self"]]
        assert own.sum() == 1 and own[base._index[agent]] == 1  # the observation carries its one-hot, the state none
        np.testing.assert_array_equal(np.delete(vector, np.arange(lay["self"].start, lay["self"].stop)), state)


@pytest.mark.parametrize("env_name", ["aec least_cost", "aec round_robin", "parallel"])
@pytest.mark.parametrize(("n", "agents"), [(20, 2), (50, 3)])
def test_doing_nothing_loses_to_random_legal_play_discounted_or_not(env_name, n, agents):
    """Always-illegal play under "stay" against random legal play, agent 0's return with gamma 0.99 (the
    MARL libraries' default) and 1, on every instance: the fines are charged when they are incurred, so
    the discount cannot hide them (before: the whole charge came at the truncating step, 4 (n + A) steps
    on, and doing nothing won at N50A3 under least_cost and in the parallel env)."""
    from experiments.scripts.stay_returns import GAMMAS, returns

    for seed in range(3):
        illegal = returns(n, agents, env_name, "illegal", seed)
        legal = returns(n, agents, env_name, "random", seed)
        for gamma in GAMMAS:
            assert illegal[gamma] < legal[gamma], (seed, gamma, illegal, legal)


def test_an_illegal_action_is_charged_the_longest_distance_when_it_is_made():
    env = momtsp_env.parallel_env(n_nodes=6, n_agents=2, illegal_action="stay")
    obs, infos = env.reset(seed=3)
    far = float(env.unwrapped.game.dist.max())
    assert set(infos["agent_0"]) >= {"completion_bound"}
    _, rewards, *_ = env.step({"agent_0": 99, "agent_1": 99})
    np.testing.assert_allclose(rewards["agent_0"], [-2 * far, -2 * far], rtol=1e-6)
    aec = momtsp_env.env(n_nodes=6, n_agents=2, illegal_action="stay")
    aec.reset(seed=3)
    assert "completion_bound" in aec.infos["agent_0"]
    aec.step(99)
    np.testing.assert_allclose(aec.rewards["agent_0"], [-far, -far], rtol=1e-6)
    np.testing.assert_allclose(aec.unwrapped.charged_objectives(), [far, far])


@pytest.mark.parametrize("make", [momtsp_env.env, momtsp_env.parallel_env])
def test_state_fields_are_the_observations_but_self_and_state_before_reset_is_one_error(make):
    env = make(n_nodes=6, n_agents=3)
    with pytest.raises(ValueError, match=r"state\(\) before reset\(\): call reset\(\) first"):
        env.state()
    env.reset(seed=1)
    obs_layout, layout = momtsp_env.observation_layout(6, 3), momtsp_env.state_layout(6, 3)
    assert list(layout) == [k for k in obs_layout if k != "self"]
    state = env.state()
    assert state.shape == env.unwrapped.state_space.shape == (max(s.stop for s in layout.values()),)
    obs = env.observe("agent_1") if make is momtsp_env.env else env.unwrapped._observations()["agent_1"]
    vector = obs["observation"]
    for name, part in layout.items():
        np.testing.assert_array_equal(state[part], vector[obs_layout[name]], err_msg=name)


def test_the_parallel_env_declares_reward_spaces_and_momaland_converts_it():
    import gymnasium

    env = momtsp_env.parallel_env(n_nodes=5, n_agents=2)
    assert set(env.reward_spaces) == set(env.possible_agents)
    assert env.reward_space("agent_0") == gymnasium.spaces.Box(-np.inf, 0.0, (2,), np.float32)
    conversions = pytest.importorskip("momaland.utils.conversions", reason="MOMAland: pip install --no-deps momaland")
    par = momtsp_env.parallel_env(n_nodes=5, n_agents=2)
    aec = conversions.mo_parallel_to_aec(par)
    aec.reset(seed=0)
    assert aec.reward_space("agent_0").shape == (2,)
    for agent in aec.agent_iter():
        obs, reward, terminated, truncated, _ = aec.last()
        aec.step(None if terminated or truncated else int(np.flatnonzero(obs["action_mask"])[-1]))
    assert par.game.done
