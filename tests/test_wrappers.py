import numpy as np
import pytest

import momtsp_env
from momtsp_env import TchebycheffReward, WeightedSumReward, evaluate, tchebycheff, weighted_sum


def play(env, seed):
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    totals = {a: 0.0 for a in env.possible_agents}
    for agent in env.agent_iter():
        obs, reward, term, trunc, _ = env.last()
        totals[agent] += reward
        if term or trunc:
            env.step(None)
            continue
        legal = np.flatnonzero(obs["action_mask"])
        env.step(int(legal[rng.integers(legal.size)]))
    return totals


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tchebycheff_episode_sum(seed):
    env = TchebycheffReward(momtsp_env.env(n_nodes=12, n_agents=3))
    totals = play(env, seed)
    base = env.unwrapped
    f = evaluate(base.instance, base.game.routes)
    g = tchebycheff(f, base.preference)
    for agent, total in totals.items():
        assert total == pytest.approx(-g, rel=1e-9), agent


def test_weighted_sum_with_fixed_weights_sets_the_preference():
    env = WeightedSumReward(momtsp_env.env(n_nodes=9, n_agents=2), weights=(1, 3))
    totals = play(env, 4)
    base = env.unwrapped
    np.testing.assert_allclose(base.preference, [0.25, 0.75])
    f = evaluate(base.instance, base.game.routes)
    for total in totals.values():
        assert total == pytest.approx(-weighted_sum(f, [0.25, 0.75]), rel=1e-9)


def test_tchebycheff_with_ideal_point():
    z = (0.5, 0.25)
    env = TchebycheffReward(momtsp_env.env(n_nodes=6, n_agents=2), weights=(0.5, 0.5), ideal=z)
    totals = play(env, 7)
    base = env.unwrapped
    f = evaluate(base.instance, base.game.routes)
    expected = tchebycheff(np.zeros(2), [0.5, 0.5], z) - tchebycheff(f, [0.5, 0.5], z)
    for total in totals.values():
        assert total == pytest.approx(expected, rel=1e-9)


def test_wrapper_rejects_bad_weights():
    with pytest.raises(ValueError, match="non-negative"):
        TchebycheffReward(momtsp_env.env(), weights=(-1, 1))
    with pytest.raises(ValueError, match="all zeros"):
        WeightedSumReward(momtsp_env.env(), weights=(0, 0))
    with pytest.raises(ValueError, match="ideal must be two finite numbers"):
        TchebycheffReward(momtsp_env.env(), ideal=(0, np.inf))
