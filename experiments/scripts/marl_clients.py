"""What each MARL client can do with the env: installs, rollout, a training step, vector reward, seeding.

    python -m experiments.scripts.marl_clients [--clients supersuit tianshou torchrl rllib skrl] [--out results/marl_clients.md]

For each installed client (the ``[marl]`` extra): its version; a rollout with a mask-respecting random
policy whose per-agent returns must equal the scalarised -g(f1, f2) of the final routes; one training
step of a tiny learner where the client has one we drive here; whether the client carries the env's
vector reward unscalarised; and whether two rollouts from the same seed are identical. Writes a
markdown table (the rows of clients not run this time are kept from the table already there).
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import tempfile
import time
import traceback
import warnings
from pathlib import Path

import numpy as np

import momtsp_env
from momtsp_env import ParallelTchebycheffReward, TchebycheffReward, tchebycheff
from momtsp_env.atomic import atomic_write

N, A = 8, 3


def _g(base) -> float:
    return float(tchebycheff(np.asarray(momtsp_env.evaluate(base.instance, base.game.routes)), base.preference))


def _tianshou(row: dict) -> None:
    from tianshou.env import PettingZooEnv

    def rollout(env, seed):
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        totals, trace, done = np.zeros(A), [], False
        while not done:
            act = int(rng.choice(np.flatnonzero(obs["mask"])))
            obs, rew, term, trunc, _ = env.step(act)
            totals += rew
            trace.append(act)
            done = term or trunc
        return totals, trace

    env = PettingZooEnv(TchebycheffReward(momtsp_env.env(n_nodes=N, n_agents=A)))
    totals, trace = rollout(env, 1)
    row["rollout"] = bool(np.allclose(totals, -_g(env.env.unwrapped), rtol=1e-6))
    row["seeding"] = trace == rollout(PettingZooEnv(TchebycheffReward(momtsp_env.env(n_nodes=N, n_agents=A))), 1)[1]
    try:
        PettingZooEnv(momtsp_env.env(n_nodes=N, n_agents=A)).reset(seed=0)
        row["vector reward"] = "wraps it (rewards come back as an (agents, 2) array)"
    except Exception as exc:  # noqa: BLE001 - a client's own failure is the measurement
        row["vector reward"] = f"no ({type(exc).__name__})"
    row["training step"] = (
        "not driven here (Tianshou 2's MARL algorithms need one policy per agent; docs/marl.md shows the wrapping)"
    )
    row["glue"] = "TchebycheffReward(env) -> PettingZooEnv(...)"


def _torchrl(row: dict) -> None:
    import torch
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    base = momtsp_env.env(n_nodes=N, n_agents=A, mask_location="info")
    env = PettingZooWrapper(TchebycheffReward(base), use_mask=True, seed=3)
    size = base.observation_space("agent_0").shape[0]
    net = torch.nn.Sequential(torch.nn.Linear(size, 32), torch.nn.ReLU(), torch.nn.Linear(32, N + 1))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(0)

    def policy(td):
        for agent in base.possible_agents:
            logits = net(td[agent, "observation"]).masked_fill(~td[agent, "action_mask"], -1e9)
            choice = torch.multinomial(torch.softmax(logits, -1), 1, generator=gen)[..., 0]
            td[agent, "action"] = choice
        return td

    with torch.no_grad():
        data = env.rollout(200, policy=policy, break_when_any_done=True)
    g = _g(base.unwrapped)
    aec = all(abs(float(data["next", a, "reward"].sum()) + g) < 1e-5 * max(1, g) for a in base.possible_agents)
    row["rollout"] = f"AEC {aec}, parallel with MaskedCategorical {_torchrl_parallel()}"
    # one REINFORCE step of the tiny policy on the collected episode (every agent's actions)
    loss = 0.0
    for agent in base.possible_agents:
        acted = data[agent, "mask"].reshape(-1)
        logits = net(data[agent, "observation"]).masked_fill(~data[agent, "action_mask"], -1e9)
        logp = torch.log_softmax(logits, -1).gather(-1, data[agent, "action"].long()[..., None])[..., 0].reshape(-1)
        ret = float(data["next", agent, "reward"].sum())
        loss = loss - (ret * logp[acted]).sum()
    opt.zero_grad()
    loss.backward()
    opt.step()
    row["training step"] = "yes: plain-torch REINFORCE on a TorchRL rollout (no torchrl.objectives loss)"
    fresh = [
        PettingZooWrapper(
            TchebycheffReward(momtsp_env.env(n_nodes=N, n_agents=A, mask_location="info")), use_mask=True, seed=3
        )
        for _ in range(2)
    ]
    row["seeding"] = bool(
        torch.equal(fresh[0].reset()["agent_0", "observation"], fresh[1].reset()["agent_0", "observation"])
    )
    try:
        PettingZooWrapper(momtsp_env.env(n_nodes=N, n_agents=A, mask_location="info"), use_mask=True).rollout(3)
        row["vector reward"] = "yes"
    except Exception as exc:  # noqa: BLE001
        row["vector reward"] = f"no ({type(exc).__name__}: {str(exc)[:60]})"
    row["glue"] = (
        'env(..., mask_location="info") -> TchebycheffReward -> PettingZooWrapper(use_mask=True); '
        'parallel: parallel_env(..., mask_location="info") -> ParallelTchebycheffReward -> the same'
    )


def _torchrl_parallel() -> bool:
    """A rollout of the parallel env with TorchRL's MaskedCategorical: its return is -g(f1, f2)."""
    import torch
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.modules import MaskedCategorical

    base = momtsp_env.parallel_env(n_nodes=N, n_agents=A, mask_location="info")
    env = PettingZooWrapper(ParallelTchebycheffReward(base), use_mask=True, seed=3)
    torch.manual_seed(0)

    def policy(td):
        mask = td["agent", "action_mask"]
        td["agent", "action"] = MaskedCategorical(logits=torch.zeros(mask.shape), mask=mask).sample()
        return td

    with torch.no_grad():
        data = env.rollout(200, policy=policy, break_when_any_done=True)
    returns = data["next", "agent", "reward"].sum(0).reshape(-1).numpy()
    return bool(base.unwrapped.game.done and np.allclose(returns, -_g(base.unwrapped), rtol=1e-5))


def _rllib(row: dict) -> None:
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    def rollout(seed):
        rng = np.random.default_rng(seed)
        env = ParallelPettingZooEnv(
            ParallelTchebycheffReward(
                momtsp_env.parallel_env(n_nodes=N, n_agents=A, observation_key="observations"), split=True
            )
        )
        obs, _ = env.reset(seed=seed)
        episode, trace, done = 0.0, [], False
        while not done:
            acts = {
                a: int(rng.choice(np.flatnonzero(o["action_mask"]))) if o["action_mask"].any() else 0
                for a, o in obs.items()
            }
            obs, rew, term, _, _ = env.step(acts)
            episode += sum(rew.values())
            trace.append(acts)
            done = term["__all__"]
        return episode, trace, env

    episode, trace, env = rollout(2)
    row["rollout"] = abs(episode + _g(env.par_env.unwrapped)) < 1e-6
    row["seeding"] = trace == rollout(2)[1]
    row["vector reward"] = "no (RLlib sums scalar rewards per agent)"
    row["training step"] = _rllib_ppo_step()
    row["glue"] = (
        'parallel_env(observation_key="observations") -> ParallelTchebycheffReward(split=True) -> '
        "ParallelPettingZooEnv; PPO: RLModuleSpec(module_class=ActionMaskingTorchRLModule)"
    )


def _rllib_ppo_step() -> str:
    """One PPO iteration on the README's env, unchanged, with RLlib's own ActionMaskingTorchRLModule."""
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.rllib.examples.rl_modules.classes.action_masking_rlm import ActionMaskingTorchRLModule
    from ray.tune.registry import register_env

    def make(_config):
        return ParallelPettingZooEnv(
            ParallelTchebycheffReward(
                momtsp_env.parallel_env(n_nodes=N, n_agents=A, observation_key="observations"), split=True
            )
        )

    register_env("momtsp_v0", make)
    ray.init(
        num_cpus=2, include_dashboard=False, log_to_driver=False, _node_ip_address="127.0.0.1", ignore_reinit_error=True
    )
    try:
        config = (
            PPOConfig()
            .environment("momtsp_v0")
            .env_runners(num_env_runners=0)
            .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *a, **k: "shared")
            .rl_module(rl_module_spec=RLModuleSpec(module_class=ActionMaskingTorchRLModule))
            .training(train_batch_size_per_learner=128, minibatch_size=64, num_epochs=1)
            .debugging(seed=0)
        )
        algo = config.build_algo()
        start = time.perf_counter()
        runners = algo.train()["env_runners"]
        algo.stop()
        return (
            f"yes: PPO with RLlib's ActionMaskingTorchRLModule, 1 iteration in {time.perf_counter() - start:.0f} s: "
            f"{runners['num_env_steps_sampled']} steps, {runners['num_episodes']} episodes (masked: at most "
            f"n + A = {N + A} steps each)"
        )
    finally:
        ray.shutdown()


def _supersuit(row: dict) -> None:
    import supersuit as ss
    from pettingzoo.test import api_test

    passed = []
    for name in (
        "flatten_v0",
        "dtype_v0",
        "pad_observations_v0",
        "frame_stack_v1",
        "agent_indicator_v0",
        "normalize_obs_v0",
    ):
        env = TchebycheffReward(
            momtsp_env.env(n_nodes=6, n_agents=2, mask_location="info", bounded=name == "normalize_obs_v0")
        )
        wrapped = getattr(ss, name)(env, np.float32) if name == "dtype_v0" else getattr(ss, name)(env)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            api_test(wrapped, num_cycles=100)
        passed.append(name)
    row["rollout"] = f"api_test passes: {', '.join(passed)}"
    row["training step"] = "n/a (wrappers)"
    row["vector reward"] = "passes it through"
    row["seeding"] = "n/a"
    row["glue"] = 'env(..., mask_location="info"[, bounded=True for normalize_obs_v0])'


def _skrl_ippo(env, folder: str):
    """skrl's IPPO with a small categorical policy and value net per agent on ``env`` (skrl's wrapper); its
    experiment folder (TensorBoard files, checkpoints: skrl's default is ``runs/`` in the working folder)
    is ``folder``."""
    import dataclasses

    import torch
    from skrl.memories.torch import RandomMemory
    from skrl.models.torch import CategoricalMixin, DeterministicMixin, Model
    from skrl.multi_agents.torch.ippo import IPPO, IPPO_CFG

    class Policy(CategoricalMixin, Model):
        def __init__(self, obs, act, device):
            Model.__init__(self, observation_space=obs, action_space=act, device=device)
            CategoricalMixin.__init__(self)
            self.net = torch.nn.Sequential(
                torch.nn.Linear(self.num_observations, 32), torch.nn.Tanh(), torch.nn.Linear(32, self.num_actions)
            )

        def compute(self, inputs, role):
            return self.net(inputs["observations"]), {}

    class Value(DeterministicMixin, Model):
        def __init__(self, obs, act, device):
            Model.__init__(self, observation_space=obs, action_space=act, device=device)
            DeterministicMixin.__init__(self)
            self.net = torch.nn.Sequential(
                torch.nn.Linear(self.num_observations, 32), torch.nn.Tanh(), torch.nn.Linear(32, 1)
            )

        def compute(self, inputs, role):
            return self.net(inputs["observations"]), {}

    agents = env.possible_agents
    cfg = IPPO_CFG(rollouts=32, mini_batches=2)
    cfg.experiment.directory = folder
    for f in dataclasses.fields(cfg):  # skrl 2.1 refuses an empty dict as a setting every agent shares
        if isinstance(getattr(cfg, f.name), dict) and not getattr(cfg, f.name):
            setattr(cfg, f.name, {a: {} for a in agents})
    models = {
        a: {
            "policy": Policy(env.observation_spaces[a], env.action_spaces[a], env.device),
            "value": Value(env.observation_spaces[a], env.action_spaces[a], env.device),
        }
        for a in agents
    }
    return IPPO(
        possible_agents=agents,
        models=models,
        cfg=cfg,
        device=env.device,
        memories={a: RandomMemory(memory_size=32, num_envs=env.num_envs, device=env.device) for a in agents},
        observation_spaces=env.observation_spaces,
        state_spaces=env.state_spaces,
        action_spaces=env.action_spaces,
    )


def _skrl(row: dict) -> None:
    import torch
    from skrl.envs.wrappers.torch import wrap_env
    from skrl.trainers.torch import SequentialTrainer

    def make(**options):
        return wrap_env(
            ParallelTchebycheffReward(momtsp_env.parallel_env(n_nodes=N, n_agents=A, mask_location="info", **options)),
            wrapper="pettingzoo",
        )

    def rollout(seed):
        env = make()
        env._seed = seed  # skrl seeds the first reset from its own config; the same seed for both rollouts
        rng = np.random.default_rng(seed)
        _, infos = env.reset()
        totals, trace = np.zeros(A), []
        while env.agents:
            acts = {a: torch.tensor([[int(rng.choice(np.flatnonzero(infos[a]["action_mask"])))]]) for a in env.agents}
            trace.append({a: int(v) for a, v in acts.items()})
            _, rew, _, _, infos = env.step(acts)
            for a, r in rew.items():
                totals[int(a.split("_")[1])] += float(r)
        return totals, trace, env._env.unwrapped

    totals, trace, base = rollout(1)
    row["rollout"] = bool(np.allclose(totals, -_g(base), rtol=1e-6))
    row["seeding"] = trace == rollout(1)[1]
    row["vector reward"] = "n/a (its rewards are (num_envs, 1) tensors: scalarise first)"
    env = make(illegal_action="stay")  # skrl's categorical policies do not mask: an illegal move stays (and is charged)
    try:
        with tempfile.TemporaryDirectory() as folder:
            SequentialTrainer(
                cfg={"timesteps": 64, "headless": True, "disable_progressbar": True},
                env=env,
                agents=_skrl_ippo(env, folder),
            ).train()
        row["training step"] = "yes: IPPO, 64 steps"
    except Exception as exc:  # noqa: BLE001 - the client's own failure is the measurement
        row["training step"] = f"IPPO fails: {type(exc).__name__}: {str(exc)[:100]}"
        if isinstance(exc, AttributeError) and "any" in str(exc):  # seen with skrl 2.1.0
            row["training step"] += (
                " (at an episode's end: skrl's trainer takes num_agents = len(agents), which "
                "PettingZoo empties as agents finish, and then runs its single-agent branch)"
            )
        traceback.print_exc()
    row["glue"] = (
        'parallel_env(..., mask_location="info"[, illegal_action="stay" for its unmasked policies]) -> '
        'ParallelTchebycheffReward -> wrap_env(wrapper="pettingzoo"); skrl 2.1\'s IPPO_CFG needs every '
        "empty dict setting given per agent"
    )


CLIENTS = {
    "supersuit": ("SuperSuit", _supersuit),
    "tianshou": ("tianshou", _tianshou),
    "torchrl": ("torchrl", _torchrl),
    "rllib": ("ray", _rllib),
    "skrl": ("skrl", _skrl),
}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--clients", nargs="+", default=list(CLIENTS), choices=list(CLIENTS))
    parser.add_argument("--out", type=Path, default=Path("results/marl_clients.md"))
    args = parser.parse_args(argv)
    rows = []
    for name in args.clients:
        dist, probe = CLIENTS[name]
        row = {"client": name}
        try:
            row["version"] = md.version(dist)
            row["installs"] = "yes"
        except md.PackageNotFoundError:
            rows.append({**row, "installs": 'no: pip install -e ".[marl]"'})
            continue
        try:
            probe(row)
        except Exception as exc:  # noqa: BLE001 - recorded in the table
            row.setdefault("rollout", f"failed: {type(exc).__name__}: {str(exc)[:80]}")
            traceback.print_exc()
        rows.append(row)
        print(row, flush=True)
    cols = ["client", "version", "installs", "rollout", "training step", "vector reward", "seeding", "glue"]
    kept = _rows(args.out)  # the clients not run this time keep their rows
    kept.update({row["client"]: "| " + " | ".join(str(row.get(c, "")) for c in cols) + " |" for row in rows})
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)] + [kept[c] for c in CLIENTS if c in kept]
    text = "\n".join(lines) + "\n"
    print(text)
    atomic_write(args.out, lambda f: f.write(text.encode()))


def _rows(path: Path) -> dict[str, str]:
    """The table rows of ``path`` by client (none where there is no table yet)."""
    if not path.is_file():
        return {}
    return {line.split("|")[1].strip(): line for line in path.read_text().splitlines()[2:] if line.startswith("| ")}


if __name__ == "__main__":
    main()
