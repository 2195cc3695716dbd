"""BenchMARL's MAPPO on the parallel env, in BenchMARL's own environment.

BenchMARL 1.5.2 pins ``torchrl < 0.12`` while the project's ``[marl]`` extra takes a newer TorchRL, so
this script runs in a virtual environment of its own (torchvision pinned to the CPU torch's release:
the newest torchvision, which BenchMARL pulls in, would pull a newer torch with CUDA libraries)::

    python -m venv .venv-benchmarl
    .venv-benchmarl/bin/pip install torch==2.13.0 torchvision==0.28.0 "benchmarl==1.5.2" "torchrl<0.12" -e .
    .venv-benchmarl/bin/python -m experiments.scripts.benchmarl_mappo [--iters 3] [--out results/benchmarl_mappo.md]

The only code a BenchMARL user writes is a task (:class:`MomtspTask`, BenchMARL's documented way to add
an environment): it hands BenchMARL TorchRL's ``PettingZooWrapper`` of
``ParallelTchebycheffReward(parallel_env(..., mask_location="info"))`` with ``use_mask=True`` and
``return_state=True``, and passes the env's global ``state()`` on as the task's state, so that MAPPO's
critic and QMIX's mixer read it (``tests/test_benchmarl.py``). No wrapper of the env's own is needed since
the parallel env gives every agent in ``agents`` a legal action (a finished agent's only one is the no-op
0) and the same info keys from reset on. The script trains MAPPO for ``--iters`` iterations on CPU and
writes each iteration's mean episode reward (-g(f1, f2) of the Tchebycheff scalarisation, higher is
better) and the seconds it took; ``--max-steps S`` cuts every episode at the env's own truncation after S
joint steps (charged at the completion bound), the run through a truncation.
"""

from __future__ import annotations

import argparse
import copy
import importlib.metadata as md
import tempfile
import time
from pathlib import Path

from benchmarl.algorithms import MappoConfig
from benchmarl.environments.common import TaskClass
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.experiment.callback import Callback
from benchmarl.models.mlp import MlpConfig
from torchrl.data import Composite
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

import momtsp_env
from momtsp_env import ParallelTchebycheffReward
from momtsp_env.atomic import atomic_write


class MomtspTask(TaskClass):
    """MOMTSP's parallel env as a BenchMARL task; ``config``: ``n_nodes``, ``n_agents``, ``preference``."""

    def get_env_fun(self, num_envs, continuous_actions, seed, device):
        config = copy.deepcopy(self.config)

        def make():
            env = momtsp_env.parallel_env(
                n_nodes=config["n_nodes"],
                n_agents=config["n_agents"],
                mask_location="info",
                max_steps=config.get("max_steps"),
            )
            return PettingZooWrapper(
                ParallelTchebycheffReward(env, config["preference"]),
                use_mask=True,
                categorical_actions=True,
                return_state=True,
                seed=seed,
                device=device,
            )

        return make

    def supports_continuous_actions(self):
        return False

    def supports_discrete_actions(self):
        return True

    def max_steps(self, env):
        return self.config.get("max_steps") or self.config["n_nodes"] + self.config["n_agents"]

    def has_render(self, env):
        return False

    def group_map(self, env):
        return env.group_map

    def _only(self, env, key: str):
        """The env's observation spec with nothing but ``key`` in each group (and no global state)."""
        spec = env.observation_spec.clone()
        groups = self.group_map(env)
        for name in list(spec.keys()):
            if name not in groups:
                del spec[name]
        for group in groups:
            for name in list(spec[group].keys()):
                if name != key:
                    del spec[group][name]
        return spec

    def observation_spec(self, env):
        return self._only(env, "observation")

    def action_mask_spec(self, env):
        return self._only(env, "action_mask")

    def info_spec(self, env):
        return None

    def state_spec(self, env):
        """The env's global ``state()`` (``state_space``: the observation without the ``self`` one-hot)."""
        return Composite({"state": env.observation_spec["state"].clone()})

    def action_spec(self, env):
        return env.full_action_spec

    @staticmethod
    def env_name():
        return "momtsp"


class Record(Callback):
    """Appends each iteration's (mean episode return, episodes ended, time) to ``rows``: BenchMARL's own
    mean return, over the episodes that ended in the iteration's batch."""

    def __init__(self, rows: list) -> None:
        super().__init__()
        self.rows = rows

    def on_batch_collected(self, batch) -> None:
        self.rows.append((self.experiment.mean_return, int(batch.get(("next", "done")).sum()), time.perf_counter()))


def make_experiment(task, algorithm, iters: int, frames: int, seed: int, folder: str, callbacks=()) -> Experiment:
    """A CPU experiment of ``algorithm`` (a BenchMARL algorithm config) on ``task``: ``iters`` iterations of
    ``frames`` frames each from 4 envs, MLPs for the policy and the critic, no evaluation or logging."""
    config = ExperimentConfig.get_from_yaml()
    config.sampling_device = config.train_device = config.buffer_device = "cpu"
    config.max_n_iters, config.max_n_frames = iters, None
    config.on_policy_collected_frames_per_batch = config.off_policy_collected_frames_per_batch = frames
    config.on_policy_n_envs_per_worker = config.off_policy_n_envs_per_worker = 4
    config.on_policy_minibatch_size = config.off_policy_train_batch_size = min(400, frames)
    config.on_policy_n_minibatch_iters = 4
    config.off_policy_n_optimizer_steps = 4
    config.evaluation = False
    config.loggers, config.create_json, config.checkpoint_interval = [], False, 0
    config.save_folder = folder
    return Experiment(
        task=task,
        callbacks=list(callbacks),
        algorithm_config=algorithm,
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=seed,
        config=config,
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-nodes", type=int, default=10)
    parser.add_argument("--n-agents", type=int, default=3)
    parser.add_argument("--iters", type=int, default=3, help="MAPPO iterations (default 3)")
    parser.add_argument("--frames", type=int, default=1200, help="frames collected per iteration (default 1200)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--max-steps", type=int, default=None, help="truncate every episode after this many joint steps (the env's own)"
    )
    parser.add_argument("--out", type=Path, help="write the markdown table here (default: print it)")
    args = parser.parse_args(argv)

    task = MomtspTask(
        "MOMTSP",
        {"n_nodes": args.n_nodes, "n_agents": args.n_agents, "preference": (0.5, 0.5), "max_steps": args.max_steps},
    )
    rows = []
    collected: list[tuple[float, int, float]] = []
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        make_experiment(
            task, MappoConfig.get_from_yaml(), args.iters, args.frames, args.seed, folder, [Record(collected)]
        ).run()
    last = start
    for i, (reward, episodes, stamp) in enumerate(collected):
        rows.append(f"| {i} | {reward:.4f} | {episodes} | {stamp - last:.1f} |")
        last = stamp
    versions = ", ".join(f"{p} {md.version(p)}" for p in ("benchmarl", "torchrl", "torch", "pettingzoo"))
    text = "\n".join(
        [
            f"# BenchMARL MAPPO on the parallel env (N{args.n_nodes}A{args.n_agents}, Tchebycheff (0.5, 0.5))",
            "",
            f"Produced by `python -m experiments.scripts.benchmarl_mappo --iters {args.iters} --frames {args.frames}"
            f"{'' if args.max_steps is None else f' --max-steps {args.max_steps}'}` in "
            f"BenchMARL's own environment ({versions}); CPU. Mean episode reward = -g(f1, f2) over the episodes that "
            "ended in the iteration's batch (higher is better).",
            "",
            "| iteration | mean episode reward | episodes ended | seconds |",
            "|---|---|---|---|",
            *rows,
            "",
        ]
    )
    if args.out:
        atomic_write(args.out, lambda f: f.write(text.encode()))
    print(text)


if __name__ == "__main__":
    main()
