"""BenchMARL's MAPPO and QMIX on the project's task read the env's global state (runs in BenchMARL's own
environment, ``experiments/scripts/benchmarl_mappo.py``'s docstring; skipped where BenchMARL is absent)."""

from __future__ import annotations

import pytest

pytest.importorskip("benchmarl", reason="BenchMARL pins an older TorchRL: its own venv, see benchmarl_mappo.py")


def _task(**extra):
    from experiments.scripts.benchmarl_mappo import MomtspTask

    return MomtspTask("MOMTSP", {"n_nodes": 6, "n_agents": 2, "preference": (0.5, 0.5), **extra})


def test_the_task_passes_the_envs_state_and_keeps_it_out_of_the_observations():
    import momtsp_env

    task = _task()
    env = task.get_env_fun(1, False, 0, "cpu")()
    state = task.state_spec(env)
    assert list(state.keys()) == ["state"]
    assert state["state"].shape[-1] == momtsp_env.parallel_env(n_nodes=6, n_agents=2).state_space.shape[0]
    assert "state" not in task.observation_spec(env).keys() and "state" not in task.action_mask_spec(env).keys()


@pytest.mark.parametrize("algorithm", ["mappo", "qmix"])
def test_mappo_critic_and_qmix_mixer_read_the_state_through_a_truncation(algorithm, tmp_path):
    from benchmarl.algorithms import MappoConfig, QmixConfig

    from experiments.scripts.benchmarl_mappo import make_experiment

    config = (MappoConfig if algorithm == "mappo" else QmixConfig).get_from_yaml()
    experiment = make_experiment(_task(max_steps=2), config, 1, 40, 0, str(tmp_path))
    assert experiment.state_spec is not None and "state" in experiment.state_spec.keys()
    group = next(iter(experiment.group_map))
    if algorithm == "mappo":
        critic = experiment.algorithm.get_critic(group)
        assert "state" in critic.in_keys
    else:
        assert "state" in experiment.algorithm.get_mixer(group).in_keys
    experiment.run()  # every episode cut at 2 joint steps by the env's own truncation
    assert experiment.n_iters_performed == 1
