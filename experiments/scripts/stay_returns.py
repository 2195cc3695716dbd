"""Does doing nothing lose? Returns of always-illegal play against random legal play under ``"stay"``.

    python -m experiments.scripts.stay_returns [--instances 10] [--out results/stay_returns.md]

For N20A2, N50A3 and N100A5 (``--instances`` random instances each, reset seeds 0, 1, ...), both envs
(the AEC env under each turn rule, the parallel env), ``illegal_action="stay"`` and its default
``max_steps``, and the Tchebycheff reward at the preference (0.5, 0.5) (``TchebycheffReward``,
``ParallelTchebycheffReward``): agent 0's return, discounted with gamma = 0.99 (the default of RLlib's
PPO, skrl, BenchMARL and CleanRL) and undiscounted, of two policies: ``illegal`` (always an action its
mask forbids, or one out of range where it forbids none) and ``random`` (a uniformly random legal action, seeded). In the AEC env an agent's return
is over its own turns (the reward ``last()`` gives it, accumulated since its last action); in the
parallel env over joint steps. Only ``momtsp_env`` is imported, so the same script measures an older
checkout (``PYTHONPATH=<its root>``). Writes a markdown table and prints it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import momtsp_env
from momtsp_env import ParallelTchebycheffReward, TchebycheffReward

SIZES = ((20, 2), (50, 3), (100, 5))
ENVS = ("aec least_cost", "aec round_robin", "parallel")
POLICIES = ("illegal", "random")
GAMMAS = (0.99, 1.0)
PREFERENCE = (0.5, 0.5)


def _action(mask: np.ndarray, policy: str, rng: np.random.Generator) -> int:
    """An action forbidden by ``mask`` (``illegal``: a masked one, or ``n + 1``, out of range, where the mask
    allows every action) or a uniformly random allowed one (``random``)."""
    pool = np.flatnonzero(mask == 0) if policy == "illegal" else np.flatnonzero(mask)
    if pool.size == 0:
        return mask.size
    return int(pool[rng.integers(pool.size)])


def aec_returns(n: int, agents: int, turn_rule: str, policy: str, seed: int) -> dict[float, float]:
    """``{gamma: agent 0's return}`` of one AEC episode (reset seed ``seed``)."""
    env = TchebycheffReward(
        momtsp_env.env(n_nodes=n, n_agents=agents, turn_rule=turn_rule, illegal_action="stay"), weights=PREFERENCE
    )
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    rewards: list[float] = []
    for agent in env.agent_iter():
        obs, reward, terminated, truncated, _ = env.last()
        if agent == "agent_0":
            rewards.append(float(reward))
        env.step(None if terminated or truncated else _action(obs["action_mask"], policy, rng))
    return _discounted(rewards)


def parallel_returns(n: int, agents: int, policy: str, seed: int) -> dict[float, float]:
    """``{gamma: agent 0's return}`` of one parallel episode (reset seed ``seed``)."""
    env = ParallelTchebycheffReward(
        momtsp_env.parallel_env(n_nodes=n, n_agents=agents, illegal_action="stay"), weights=PREFERENCE
    )
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    rewards: list[float] = []
    while env.agents:
        obs, reward, *_ = env.step({a: _action(obs[a]["action_mask"], policy, rng) for a in env.agents})
        rewards.append(float(reward["agent_0"]))
    return _discounted(rewards)


def _discounted(rewards: list[float]) -> dict[float, float]:
    r = np.asarray(rewards, dtype=np.float64)
    return {g: float((r * g ** np.arange(r.size)).sum()) for g in GAMMAS}


def returns(n: int, agents: int, env_name: str, policy: str, seed: int) -> dict[float, float]:
    """``{gamma: return}`` of one episode of ``env_name`` (one of :data:`ENVS`)."""
    if env_name == "parallel":
        return parallel_returns(n, agents, policy, seed)
    return aec_returns(n, agents, env_name.split()[1], policy, seed)


def table(instances: int) -> list[dict]:
    """One row per (size, env): the mean return of each policy under each gamma, and on how many of the
    instances always-illegal play lost to random legal play."""
    rows = []
    for n, agents in SIZES:
        for env_name in ENVS:
            got = {p: [returns(n, agents, env_name, p, s) for s in range(instances)] for p in POLICIES}
            row = {"set": f"N{n}A{agents}", "env": env_name}
            for g in GAMMAS:
                ill = np.array([r[g] for r in got["illegal"]])
                ran = np.array([r[g] for r in got["random"]])
                row[g] = (ill.mean(), ran.mean(), int((ill < ran).sum()))
            rows.append(row)
    return rows


def markdown(rows: list[dict], instances: int) -> str:
    head = (
        f'Agent 0\'s return under `illegal_action="stay"`, Tchebycheff (0.5, 0.5), mean over {instances} '
        "random instances per set: always-illegal play against random legal play, and on how many instances "
        "always-illegal lost (`python -m experiments.scripts.stay_returns`).\n\n"
        "| set | env | gamma 0.99: illegal | random | illegal lost | gamma 1: illegal | random | illegal lost |\n"
        "|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for row in rows:
        cells = [row["set"], row["env"]]
        for g in GAMMAS:
            ill, ran, lost = row[g]
            cells += [f"{ill:.2f}", f"{ran:.2f}", f"{lost}/{instances}"]
        lines.append("| " + " | ".join(cells) + " |")
    return head + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--instances", type=int, default=10, help="random instances per set")
    parser.add_argument("--out", default=None, help="write the markdown table here (default: print only)")
    args = parser.parse_args(argv)
    text = markdown(table(args.instances), args.instances)
    print(text)
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f".{out.name}.tmp")
        tmp.write_text(text)
        tmp.replace(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
