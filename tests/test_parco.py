"""MO-PARCO: parallel decoding, PARCO's conflict handler, the parallel-env policy, training and checkpoints."""

import numpy as np
import pytest
import torch

import momtsp_env
from camo.checkpoint import load_model
from camo.inference import decode_instances
from camo.parco import MOPARCOConfig, MOPARCOModel, resolve_conflicts
from camo.policy import MOPARCOPolicy
from camo.train import TrainConfig, train_step
from momtsp_env import replay_many, uniform, uniform_preferences
from momtsp_env.game import MomtspGame
from tests.conftest import check_sampled_rollouts, train_whole_and_in_cuts

TINY = MOPARCOConfig(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=2)


def _model(cfg=TINY, seed=0):
    torch.manual_seed(seed)
    return MOPARCOModel(cfg).eval()


def _batch(instances, dtype=torch.float32):
    coords = torch.as_tensor(np.stack([i.coords for i in instances]), dtype=dtype)
    dist = torch.as_tensor(np.stack([i.dist for i in instances]), dtype=dtype)
    return coords, dist


@pytest.mark.parametrize("n,agents", [(1, 1), (4, 6), (9, 1), (10, 3), (17, 4)])
def test_sampled_parallel_rollouts_are_feasible_and_match_the_env(n, agents):
    check_sampled_rollouts(_model(), n, agents)


def test_conflict_handler_equals_the_env_rule():
    rng = np.random.default_rng(0)
    for _ in range(200):
        a, n = int(rng.integers(2, 6)), int(rng.integers(1, 6))
        game = MomtspGame(uniform(n, a, seed=int(rng.integers(1000))))
        for agent in range(a):  # random earlier moves
            if rng.random() < 0.3 and game.remaining > 1 and game.active > 1 and not game.finished[agent]:
                game.apply(agent, 0)
        live = ~game.finished
        choice = np.zeros(a, dtype=np.int64)
        for agent in np.flatnonzero(live):
            legal = np.flatnonzero(game.action_mask(agent))
            choice[agent] = rng.choice(legal)
        priority = np.round(rng.random(a), 1)  # ties happen
        expected = game.resolve({int(i): int(choice[i]) for i in np.flatnonzero(live)}, "priority", priority)
        got = resolve_conflicts(
            torch.as_tensor(choice)[None, None],
            torch.as_tensor(priority)[None, None],
            torch.as_tensor(live)[None, None],
            torch.tensor([[game.active]]),
            torch.tensor([[game.remaining]]),
        )[0, 0]
        assert set(np.flatnonzero(got.numpy()).tolist()) == set(expected), (choice, priority, live)


def test_parallel_state_follows_the_parallel_env_rules():
    from camo.state import ParallelMTSPState

    rng = np.random.default_rng(1)
    for _ in range(60):
        a, n = int(rng.integers(1, 5)), int(rng.integers(1, 9))
        inst = uniform(n, a, seed=int(rng.integers(1000)))
        game = MomtspGame(inst)
        state = ParallelMTSPState(torch.tensor(inst.dist)[None], torch.zeros(1, dtype=torch.long), a, 1)
        while not game.done:
            live = ~game.finished
            mask = state.joint_mask()[0, 0].numpy()
            np.testing.assert_array_equal(mask[live], game.masks()[live].astype(bool))
            assert (
                np.array_equal(state.live()[0, 0].numpy(), live) and mask[~live, 0].all() and not mask[~live, 1:].any()
            )
            choice = np.array([rng.choice(np.flatnonzero(mask[i])) for i in range(a)])
            priority = np.round(rng.random(a), 1)
            moves = game.resolve({int(i): int(choice[i]) for i in np.flatnonzero(live)}, "priority", priority)
            happens = np.zeros(a, dtype=bool)
            happens[list(moves)] = True
            game.apply_joint(moves)
            state.joint_step(torch.as_tensor(choice)[None, None], torch.as_tensor(happens)[None, None])
            np.testing.assert_allclose(state.length[0, 0].numpy(), game.lengths, rtol=1e-12)
            assert np.array_equal(state.position[0, 0].numpy(), game.position)
            assert np.array_equal(state.finished[0, 0].numpy(), game.finished)
            assert np.array_equal(state.visited[0, 0, 1:].numpy(), game.visited[1:])
            assert (int(state.remaining), int(state.active)) == (game.remaining, game.active)
        assert bool(state.done.all())
        np.testing.assert_allclose(state.objectives()[0, 0].numpy(), game.objectives(), rtol=1e-12)


def test_policy_in_the_parallel_env_equals_batched_greedy():
    model = _model(seed=4).double()
    prefs = np.array([[1.0, 0.0], [0.3, 0.7], [0.0, 1.0]])
    for s in range(3):
        instance = uniform(11, 3, seed=s)
        batched = decode_instances(model, [instance], prefs, starts=1)[0]
        policy = MOPARCOPolicy(model)
        for p, expected in zip(prefs, batched):
            env = momtsp_env.parallel_env(n_nodes=11, n_agents=3, conflict_rule="priority")
            env.reset(options={"instance": instance, "preference": tuple(p)})
            assert policy.play(env) == expected
    with pytest.raises(ValueError, match="conflict_rule='priority'"):
        env = momtsp_env.parallel_env(n_nodes=11, n_agents=3)
        env.reset(seed=0)
        policy.act(env.unwrapped)


def test_log_prob_has_gradients_for_every_parameter():
    model = _model().double().train()
    inst = [uniform(7, 3, seed=1)]
    coords, dist = _batch(inst, torch.float64)
    enc = model.encode(coords, torch.tensor([[0.4, 0.6]], dtype=torch.float64))
    uniforms = torch.rand(1, 2, 10, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    out = model.rollout(enc, coords, dist, torch.arange(1), 3, torch.tensor([[1, 2]]), uniforms=uniforms)
    assert float(out.log_prob.sum().detach()) < 0
    out.log_prob.sum().backward()
    assert all(p.grad is not None for p in model.parameters())


def test_mo_parco_trains_resumes_and_loads_through_camos_loop(tmp_path):
    cfg = TrainConfig(
        epochs=2,
        instances_per_epoch=8,
        batch_size=4,
        n_min=5,
        n_max=7,
        agents_min=1,
        agents_max=3,
        val_instances=1,
        val_preferences=3,
        val_starts=2,
        lr=1e-3,
    )
    a, b = train_whole_and_in_cuts(tmp_path, cfg, TINY)
    full = tmp_path / "full" / "last.pt"
    assert a["policy"] == "mo-parco" and all(torch.equal(t, b["model"][k]) for k, t in a["model"].items())
    model = load_model(full)
    assert isinstance(model, MOPARCOModel) and model.cfg == TINY
    routes = decode_instances(model, [uniform(6, 2, seed=0)], uniform_preferences(3), starts=2)
    assert len(routes[0]) == 3


def test_training_improves_the_tchebycheff_cost():
    # greedy cost after / before 160 steps over model seeds 0-6: 0.81, 0.85, 0.85, 0.85, 0.84, 0.98, 0.92
    cfg = TrainConfig(batch_size=16, n_min=8, n_max=8, agents_min=2, agents_max=2, lr=1e-3)
    model = _model(MOPARCOConfig(embed_dim=32, n_heads=4, ff_hidden=64, n_layers=2), seed=1)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    instances = momtsp_env.generate_dataset(8, 2, 8, seed=5)
    prefs = uniform_preferences(5)

    def cost() -> float:
        routes = decode_instances(model, instances, prefs, starts=1)
        total = 0.0
        for inst, sols in zip(instances, routes):
            f = replay_many(inst, sols)
            total += float(np.mean(np.max(f * prefs, axis=1)))
        return total

    before = cost()
    model.train()
    for step in range(160):
        train_step(model, model, opt, cfg, 0, step, torch.device("cpu"))
    model.eval()
    assert cost() < 0.9 * before


def test_train_cli_takes_the_policy_of_init_from(tmp_path, capsys):
    from camo.checkpoint import save_checkpoint
    from experiments.cli import main

    torch.manual_seed(0)
    source = tmp_path / "parco.pt"
    save_checkpoint(
        source, {"policy": "mo-parco", "model_config": TINY.to_dict(), "model": MOPARCOModel(TINY).state_dict()}
    )
    common = [
        "--epochs",
        "1",
        "--instances-per-epoch",
        "4",
        "--batch-size",
        "4",
        "--n-min",
        "5",
        "--n-max",
        "5",
        "--val-instances",
        "0",
        "--init-from",
        str(source),
    ]
    assert main(["train", "--out", str(tmp_path / "run"), *common]) == 0
    assert load_model(tmp_path / "run" / "last.pt").cfg == TINY
    with pytest.raises(SystemExit):
        main(["train", "--out", str(tmp_path / "bad"), *common, "--policy", "camo"])
    assert "holds a mo-parco model; --policy camo does not fit it" in capsys.readouterr().err


@pytest.mark.parametrize("sample", [False, True], ids=["greedy", "sampled"])
def test_skipping_forced_rollouts_changes_no_action_log_probability_or_gradient(monkeypatch, sample):
    """Rollouts whose agents each have one legal node skip the context and communication layers;
    the routes, log-probabilities and gradients must be those of computing every rollout."""
    insts = [uniform(12, 3, seed=s) for s in range(3)]
    coords, dist = _batch(insts)
    first = torch.stack([torch.randperm(12, generator=torch.Generator().manual_seed(s))[:5] + 1 for s in range(3)])
    uniforms = torch.rand(3, 5, 12 + 3, 3, generator=torch.Generator().manual_seed(9)) if sample else None
    results = []
    for skip in (False, True):
        monkeypatch.setattr(MOPARCOModel, "skip_forced_rows", skip)
        model = _model().train()
        enc = model.encode(coords, torch.tensor([[0.3, 0.7]]).expand(3, 2))
        out = model.rollout(enc, coords, dist, torch.arange(3), 3, first, uniforms=uniforms)
        out.log_prob.sum().backward()
        results.append((out, {n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None}))
    (a, ga), (b, gb) = results
    assert torch.equal(a.agents, b.agents) and torch.equal(a.nodes, b.nodes)
    torch.testing.assert_close(a.log_prob, b.log_prob, rtol=1e-5, atol=1e-6)
    assert ga.keys() == gb.keys()
    for name in ga:
        torch.testing.assert_close(ga[name], gb[name], rtol=1e-4, atol=1e-6, msg=name)


def test_rollouts_finish_at_different_steps_so_some_are_skipped(monkeypatch):
    """The skip has work to do: in a batch some rollouts are done while others still decode."""
    calls = []
    real = MOPARCOModel._agent_queries

    def spy(self, enc, position, length, remaining, rows):
        calls.append(None if rows is None else len(rows))
        return real(self, enc, position, length, remaining, rows)

    monkeypatch.setattr(MOPARCOModel, "_agent_queries", spy)
    insts = [uniform(15, 4, seed=s) for s in range(2)]
    coords, dist = _batch(insts)
    model = _model()
    with torch.no_grad():
        enc = model.encode(coords, torch.full((2, 2), 0.5))
        model.rollout(enc, coords, dist, torch.arange(2), 4, torch.arange(1, 16)[None].expand(2, 15))
    assert any(c is not None and c < 30 for c in calls)
