"""Shared fixtures: the read-only ``../shared`` material, skipped cleanly when absent; one thread per
test process."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.skip("../shared is not present")
    return SHARED


@pytest.fixture(scope="session")
def tsplib_dir(shared_dir: Path) -> Path:
    path = shared_dir / "data" / "tsplib"
    if not path.is_dir():
        pytest.skip("../shared/data/tsplib is not present")
    return path


@pytest.fixture(scope="session")
def reference_files(shared_dir: Path) -> list[Path]:
    files = sorted((shared_dir / "data" / "reference").glob("*.npz"))
    if not files:
        pytest.skip("no reference fronts in ../shared/data/reference")
    return files


def free_port() -> str:
    """A TCP port nobody listens on now (a fixed port can still be held by an earlier run)."""
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return str(sock.getsockname()[1])


def train_whole_and_in_cuts(tmp_path, cfg, model_cfg) -> tuple[dict, dict]:
    """Train ``cfg`` once whole and once stopped after every step (``max_wall_s``) and resumed until it
    ends; returns both final checkpoints (``tmp_path / "full"`` and ``"cut"``)."""
    import dataclasses

    from camo.checkpoint import read_checkpoint
    from camo.train import train

    full = train(tmp_path / "full", cfg, model_cfg, progress=False)
    train(tmp_path / "cut", dataclasses.replace(cfg, max_wall_s=1e-9), model_cfg, progress=False)
    for _ in range(50):
        if read_checkpoint(tmp_path / "cut" / "last.pt")["progress"]["epoch"] >= cfg.epochs:
            break
        train(tmp_path / "cut", resume=True, progress=False)
    return read_checkpoint(full), read_checkpoint(tmp_path / "cut" / "last.pt")


def check_sampled_rollouts(model, n: int, agents: int) -> None:
    """Sample K rollouts of ``model`` (CAMO or MO-PARCO) on 3 instances with forced first nodes; every
    one must be feasible, start with its forced node, and have the objectives of a replay in the env."""
    import numpy as np
    import torch

    from camo.decoding import routes_from_actions
    from momtsp_env import check_routes, replay_many, uniform

    inst = [uniform(n, agents, seed=10 * n + s) for s in range(3)]
    coords = torch.as_tensor(np.stack([i.coords for i in inst]), dtype=torch.float32)
    dist = torch.as_tensor(np.stack([i.dist for i in inst]), dtype=torch.float32)
    k = min(n, 4)
    gen = torch.Generator().manual_seed(n)
    first = torch.stack([torch.randperm(n, generator=gen)[:k] + 1 for _ in inst])
    uniforms = torch.rand(3, k, n + agents, model.draws_per_step(agents), generator=gen)
    with torch.no_grad():
        enc = model.encode(coords, torch.tensor([[0.5, 0.5]] * 3))
        out = model.rollout(enc, coords, dist, torch.arange(3), agents, first, uniforms=uniforms)
    for b, instance in enumerate(inst):
        solutions = [routes_from_actions(out.agents[b, j].numpy(), out.nodes[b, j].numpy(), agents) for j in range(k)]
        for j, routes in enumerate(solutions):
            check_routes(routes, instance.n, agents)  # every node once, right number of agents
            assert routes[0][0] == int(first[b, j])  # the forced POMO start
        np.testing.assert_allclose(replay_many(instance, solutions), out.objectives[b].numpy(), rtol=1e-5, atol=1e-5)


def pytest_configure(config):
    """Under pytest-xdist (setup.cfg runs two workers), one torch/OpenMP thread per worker and per
    process it starts (they inherit the variable; the reproduce pool's workers set their own): two
    workers of two threads each on two cores oversubscribe them. Measured on this project's 2-core
    machine, 2026-12-18, on the torch tests (test_camo, test_parco, test_self_improve, test_gpu_check):
    one process 70 s, two workers of one thread 54 s, two workers of two threads 293 s."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        os.environ["OMP_NUM_THREADS"] = "1"
        import torch

        torch.set_num_threads(1)
