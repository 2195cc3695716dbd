"""Benchmark the environments: steps per second under random legal play, and replay time.

    python -m experiments.scripts.bench_env [--episodes 200] [--seed 0]

Runs on one core (BLAS/OpenMP threads pinned to 1). A step is one ``env.step`` of an acting agent,
with the observation (``env.last()``) and a uniformly random legal action drawn from its mask
counted in. Reports, for N20A2 and N100A4: steps/s through ``momtsp_env.env`` (order-enforcing
wrapper) and ``raw_env``, ``replay`` time per solution; for ``parallel_env`` joint steps/s (every
unfinished agent acts in one step; a random legal action each) and agent actions/s; and the
process's peak memory.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import resource
import time

import numpy as np

import momtsp_env
from momtsp_env import dataset, replay

CONFIGS = ("N20A2", "N100A4")


def random_play(env, instance, episodes: int, seed: int) -> tuple[int, float, list[list[list[int]]]]:
    """Play ``episodes`` random legal episodes on ``instance``; return (steps, seconds, final routes)."""
    rng = np.random.default_rng(seed)
    steps, solutions = 0, []
    start = time.perf_counter()
    for episode in range(episodes):
        env.reset(seed=seed + episode, options={"instance": instance})
        for _ in env.agent_iter():
            obs, _, terminated, truncated, _ = env.last()
            if terminated or truncated:
                env.step(None)
                continue
            legal = np.flatnonzero(obs["action_mask"])
            env.step(int(legal[rng.integers(legal.size)]))
            steps += 1
        solutions.append([list(r) for r in env.unwrapped.game.routes])
    return steps, time.perf_counter() - start, solutions


def random_parallel_play(env, instance, episodes: int, seed: int) -> tuple[int, int, float]:
    """``episodes`` random legal episodes of the parallel env; (joint steps, agent actions, seconds)."""
    rng = np.random.default_rng(seed)
    steps = actions = 0
    start = time.perf_counter()
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode, options={"instance": instance})
        while env.agents:
            joint = {}
            for agent in env.agents:
                legal = np.flatnonzero(obs[agent]["action_mask"])
                joint[agent] = int(legal[rng.integers(legal.size)]) if legal.size else 0
                actions += bool(legal.size)
            obs, *_ = env.step(joint)
            steps += 1
    return steps, actions, time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(f"{'config':<8} {'env':<10} {'episodes':>8} {'steps':>8} {'steps/s':>10} {'replay ms/solution':>19}")
    for name in CONFIGS:
        inst = dataset(name, num=1)[0]
        for label, make in (("env()", momtsp_env.env), ("raw_env", momtsp_env.raw_env)):
            env = make(n_nodes=inst.n, n_agents=inst.n_agents)
            random_play(env, inst, 3, args.seed)  # warm-up
            steps, seconds, solutions = random_play(env, inst, args.episodes, args.seed)
            replay_ms = ""
            if label == "raw_env":
                start = time.perf_counter()
                for routes in solutions:
                    replay(inst, routes)
                replay_ms = f"{1e3 * (time.perf_counter() - start) / len(solutions):.3f}"
            print(f"{name:<8} {label:<10} {args.episodes:>8} {steps:>8} {steps / seconds:>10.0f} {replay_ms:>19}")
        env = momtsp_env.parallel_env(n_nodes=inst.n, n_agents=inst.n_agents)
        random_parallel_play(env, inst, 3, args.seed)
        steps, actions, seconds = random_parallel_play(env, inst, args.episodes, args.seed)
        print(
            f"{name:<8} {'parallel':<10} {args.episodes:>8} {steps:>8} {steps / seconds:>10.0f} "
            f"{'':>19}  ({actions / seconds:.0f} agent actions/s)"
        )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory: {peak:.0f} MiB")


if __name__ == "__main__":
    main()
