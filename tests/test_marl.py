"""The env inside MARL libraries (the ``[marl]`` extra): SuperSuit, Tianshou, TorchRL, RLlib.

Each client plays a short episode with a mask-respecting random policy; every agent's return must
be the scalarised ``-g(f1, f2)`` of the final routes (``g`` = Tchebycheff with the episode's
preference). Each test is skipped, saying so, where its client is not installed.
"""

import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test

import momtsp_env
from momtsp_env import ParallelTchebycheffReward, TchebycheffReward, momtsp_v0, tchebycheff


def _g(base) -> float:
    f = momtsp_env.evaluate(base.instance, base.game.routes)
    return float(tchebycheff(np.asarray(f), base.preference))


def test_versioned_entry_point_and_metadata():
    aec, par = momtsp_v0.env(n_nodes=5, n_agents=2), momtsp_v0.parallel_env(n_nodes=5, n_agents=2)
    for e in (aec, par, momtsp_v0.raw_env(n_nodes=5, n_agents=2)):
        meta = e.metadata
        assert meta["name"] == "momtsp_v0" and "render_modes" in meta and "render_fps" in meta
    assert par.metadata["is_parallelizable"] and not aec.metadata["is_parallelizable"]


def test_mask_in_info_key_names_and_bounds():
    env = momtsp_env.env(n_nodes=5, n_agents=2, mask_location="info", bounded=True)
    env.reset(seed=0)
    obs, _, _, _, info = env.last()
    assert isinstance(obs, np.ndarray) and info["action_mask"].shape == (6,)
    space = env.observation_space("agent_0")
    assert np.isfinite(space.low).all() and np.isfinite(space.high).all() and space.contains(obs)
    named = momtsp_env.parallel_env(n_nodes=5, n_agents=2, observation_key="observations")
    obs, _ = named.reset(seed=0)
    assert set(obs["agent_0"]) == {"observations", "action_mask"}
    with pytest.raises(ValueError, match="bounded=True assumes coordinates in the unit square"):
        env.reset(
            options={
                "instance": momtsp_env.Instance(
                    np.array([[0.0, 0.0], [2.0, 0.0], [0.5, 0.5], [0.1, 0.1], [0.2, 0.2], [0.3, 0.3]]), 2
                )
            }
        )
    with pytest.raises(ValueError, match="mask_location must be one of"):
        momtsp_env.env(mask_location="both")


def test_split_team_reward_sums_to_the_team_return():
    env = ParallelTchebycheffReward(momtsp_env.parallel_env(n_nodes=7, n_agents=3), split=True)
    obs, _ = env.reset(seed=4)
    total = 0.0
    rng = np.random.default_rng(0)
    while env.agents:
        acts = {
            a: int(rng.choice(np.flatnonzero(o["action_mask"]))) if o["action_mask"].any() else 0
            for a, o in obs.items()
        }
        obs, rew, *_ = env.step(acts)
        total += sum(rew.values())
    assert total == pytest.approx(-_g(env.unwrapped), rel=1e-9)


SUPERSUIT_WRAPPERS = [
    "flatten_v0",
    "dtype_v0",
    "pad_observations_v0",
    "frame_stack_v1",
    "agent_indicator_v0",
    "normalize_obs_v0",
]


@pytest.mark.parametrize("name", SUPERSUIT_WRAPPERS)
def test_supersuit_wrappers_pass_the_api_test_on_the_info_mask_variant(name):
    ss = pytest.importorskip("supersuit", reason='SuperSuit is in the [marl] extra: pip install -e ".[marl]"')
    wrap = getattr(ss, name)
    # normalize_obs_v0 needs finite bounds; agent_indicator_v0 needs no bounds (it marks an agent with
    # max(high) but bounds the mark by min(high), so non-uniform finite bounds put it out of its space)
    env = TchebycheffReward(
        momtsp_env.env(n_nodes=6, n_agents=2, mask_location="info", bounded=name == "normalize_obs_v0")
    )
    wrapped = wrap(env, np.float32) if name == "dtype_v0" else wrap(env)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(wrapped, num_cycles=100)


def test_tianshou_rollout_returns_the_scalarised_objectives():
    ts_env = pytest.importorskip("tianshou.env", reason='Tianshou is in the [marl] extra: pip install -e ".[marl]"')
    env = ts_env.PettingZooEnv(TchebycheffReward(momtsp_env.env(n_nodes=8, n_agents=3)))
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=2)
    totals, done = np.zeros(3), False
    while not done:
        obs, rew, term, trunc, _ = env.step(int(rng.choice(np.flatnonzero(obs["mask"]))))
        totals += rew
        done = term or trunc
    np.testing.assert_allclose(totals, -_g(env.env.unwrapped), rtol=1e-6)


def test_torchrl_rollout_returns_the_scalarised_objectives():
    pytest.importorskip("torchrl", reason='TorchRL is in the [marl] extra: pip install -e ".[marl]"')
    import torch
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    base = momtsp_env.env(n_nodes=8, n_agents=3, mask_location="info")
    env = PettingZooWrapper(TchebycheffReward(base), use_mask=True, seed=3)
    gen = torch.Generator().manual_seed(0)

    def policy(td):
        for agent in base.possible_agents:
            mask = td[agent, "action_mask"]
            probs = mask.float() / mask.float().sum(-1, keepdim=True).clamp(min=1)
            choice = torch.multinomial(probs.clamp(min=1e-12), 1, generator=gen)[..., 0]
            td[agent, "action"] = (
                torch.nn.functional.one_hot(choice, mask.shape[-1]) if env.categorical_actions is False else choice
            )
        return td

    rollout = env.rollout(200, policy=policy, break_when_any_done=True)
    assert rollout[base.possible_agents[0], "observation"].shape[-1] == base.observation_space("agent_0").shape[0]
    g = _g(base.unwrapped)
    for agent in base.possible_agents:
        got = float(rollout["next", agent, "reward"].sum())
        assert got == pytest.approx(-g, rel=1e-5), agent


def test_torchrl_masked_categorical_plays_the_parallel_env_without_glue():
    """A finished agent has a legal no-op and the infos keep their keys: TorchRL's MaskedCategorical
    and its masked random actions play whole episodes of the parallel env."""
    pytest.importorskip("torchrl", reason='TorchRL is in the [marl] extra: pip install -e ".[marl]"')
    import torch
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.modules import MaskedCategorical

    base = momtsp_env.parallel_env(n_nodes=8, n_agents=3, mask_location="info")
    env = PettingZooWrapper(ParallelTchebycheffReward(base), use_mask=True, seed=3)
    torch.manual_seed(0)

    def policy(td):
        mask = td["agent", "action_mask"]
        logits = torch.zeros(mask.shape)
        logits[0, 0] = 10.0  # agent 0 goes home at once and then plays its no-op
        td["agent", "action"] = MaskedCategorical(logits=logits, mask=mask).sample()
        return td

    rollout = env.rollout(100, policy=policy, break_when_any_done=True)
    assert bool(rollout["next", "done"][-1]) and base.unwrapped.game.done
    np.testing.assert_allclose(
        rollout["next", "agent", "reward"].sum(0).squeeze(-1).numpy(), -_g(base.unwrapped), rtol=1e-5
    )
    assert rollout["next", "agent", "info", "finished"][:-1, 0].all()  # finished early, then the no-op
    assert env.rollout(40, break_when_any_done=True).shape[0] >= 1  # the spec's masked random actions


@pytest.mark.parametrize("illegal_action", ["raise", "stay"])
@pytest.mark.parametrize("kind", ["aec", "parallel"])
def test_torchrl_rolls_out_through_a_truncation(kind, illegal_action):
    """TorchRL's PettingZooWrapper builds its info spec at reset: every info key must be there from reset on,
    or the truncating step's ``completion_bound`` crashes it (round five: ``TypeError: 'NoneType' object does
    not support item assignment``). Random actions over the whole range under "stay" (mostly illegal), random
    legal ones under "raise"; both cut by a small ``max_steps``, and the rewards sum to -g of the charge."""
    pytest.importorskip("torchrl", reason='TorchRL is in the [marl] extra: pip install -e ".[marl]"')
    import torch
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    make, wrap = (
        (momtsp_env.env, TchebycheffReward) if kind == "aec" else (momtsp_env.parallel_env, ParallelTchebycheffReward)
    )
    base = make(n_nodes=12, n_agents=3, mask_location="info", illegal_action=illegal_action, max_steps=3)
    env = PettingZooWrapper(wrap(base), use_mask=True, seed=3)
    gen = torch.Generator().manual_seed(0)

    def policy(td):
        agents = base.possible_agents if kind == "aec" else [None]
        for agent in agents:
            key = (agent,) if agent else ("agent",)
            mask = td[(*key, "action_mask")].float()
            probs = mask.clone() if illegal_action == "raise" else torch.ones_like(mask)
            probs[..., 0] *= 1e-3  # seldom home early: the play is still going at the cut
            choice = torch.multinomial(probs.reshape(-1, probs.shape[-1]) + 1e-12, 1, generator=gen).reshape(
                probs.shape[:-1]
            )
            td[(*key, "action")] = choice
        return td

    rollout = env.rollout(50, policy=policy, break_when_any_done=True)
    assert bool(rollout["next", "done"][-1]) and not base.unwrapped.game.done  # cut, not finished
    g = float(tchebycheff(base.unwrapped.charged_objectives(), base.unwrapped.preference))
    if kind == "aec":
        for agent in base.possible_agents:
            assert float(rollout["next", agent, "reward"].sum()) == pytest.approx(-g, rel=1e-5), agent
    else:
        np.testing.assert_allclose(rollout["next", "agent", "reward"].sum(0).squeeze(-1).numpy(), -g, rtol=1e-5)


def test_rllib_rollouts_return_the_scalarised_objectives():
    pytest.importorskip("ray.rllib", reason='RLlib is in the [marl] extra: pip install -e ".[marl]"')
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv, PettingZooEnv

    rng = np.random.default_rng(2)
    par = ParallelPettingZooEnv(
        ParallelTchebycheffReward(
            momtsp_env.parallel_env(n_nodes=8, n_agents=3, observation_key="observations"), split=True
        )
    )
    obs, _ = par.reset(seed=5)
    episode = 0.0
    done = False
    while not done:
        acts = {
            a: int(rng.choice(np.flatnonzero(o["action_mask"]))) if o["action_mask"].any() else 0
            for a, o in obs.items()
        }
        obs, rew, term, _, _ = par.step(acts)
        episode += sum(rew.values())  # RLlib's episode return: the sum over agents
        done = term["__all__"]
    assert episode == pytest.approx(-_g(par.par_env.unwrapped), rel=1e-6)
    aec = PettingZooEnv(TchebycheffReward(momtsp_env.env(n_nodes=8, n_agents=3)))
    obs, _ = aec.reset(seed=6)
    totals = {a: 0.0 for a in aec.env.possible_agents}
    done = False
    while not done:
        ((agent, o),) = obs.items()
        obs, rew, term, _, _ = aec.step({agent: int(rng.choice(np.flatnonzero(o["action_mask"])))})
        for a, r in rew.items():
            totals[a] += r
        done = term["__all__"]
    for a, total in totals.items():
        assert total == pytest.approx(-_g(aec.env.unwrapped), rel=1e-6), a


def test_rllib_ppo_trains_on_the_readmes_env_with_its_action_masking_module():
    """The README's RLlib path: PPO with RLlib's own ActionMaskingTorchRLModule on the parallel env
    unchanged (masked, so no illegal action and every episode ends within n + A steps), two envs per
    runner, each built by the factory (a shared env object failed with 'action 4 is illegal')."""
    pytest.importorskip("ray.rllib", reason='RLlib is in the [marl] extra: pip install -e ".[marl]"')
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.rllib.examples.rl_modules.classes.action_masking_rlm import ActionMaskingTorchRLModule
    from ray.tune.registry import register_env

    register_env(
        "momtsp_readme",
        lambda cfg: ParallelPettingZooEnv(
            ParallelTchebycheffReward(
                momtsp_env.parallel_env(n_nodes=8, n_agents=2, observation_key="observations"), split=True
            )
        ),
    )
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False, _node_ip_address="127.0.0.1")
    try:
        config = (
            PPOConfig()
            .environment("momtsp_readme")
            .env_runners(num_env_runners=0, num_envs_per_env_runner=2)
            .training(train_batch_size_per_learner=128, minibatch_size=64, num_epochs=1)
            .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent, *args, **kwargs: "shared")
            .rl_module(
                rl_module_spec=RLModuleSpec(
                    module_class=ActionMaskingTorchRLModule, model_config={"head_fcnet_hiddens": [32]}
                )
            )
            .debugging(seed=0)
        )
        algo = config.build_algo()
        result = algo.train()["env_runners"]
        algo.stop()
    finally:
        ray.shutdown()
    assert result["num_env_steps_sampled"] == 128 and result["num_episodes"] >= 128 // (8 + 2)
    assert -10 < result["episode_return_mean"] < 0
