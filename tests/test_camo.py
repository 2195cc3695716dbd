"""CAMO: shapes, equivariance, masks, agreement with the env, the policy, training, DDP, checkpoints."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

import momtsp_env
from camo.checkpoint import CheckpointError, load_model, read_checkpoint, save_checkpoint
from camo.config import CAMOConfig
from camo.inference import decode_instances, dihedral
from camo.model import CAMOModel
from camo.policy import CAMOPolicy
from camo.rollout import rollout
from camo.train import TrainConfig, train
from momtsp_env import replay_many, uniform, uniform_preferences
from solvers import get_solver
from tests.conftest import check_sampled_rollouts, free_port, train_whole_and_in_cuts

TINY = CAMOConfig(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=2)


def _model(cfg: CAMOConfig = TINY, seed: int = 0) -> CAMOModel:
    torch.manual_seed(seed)
    return CAMOModel(cfg).eval()


def _batch(instances, dtype=torch.float32):
    coords = torch.as_tensor(np.stack([i.coords for i in instances]), dtype=dtype)
    dist = torch.as_tensor(np.stack([i.dist for i in instances]), dtype=dtype)
    return coords, dist


def test_shapes():
    model = _model(CAMOConfig())  # the paper's architecture
    inst = [uniform(12, 3, seed=s) for s in range(2)]
    coords, dist = _batch(inst)
    with torch.no_grad():
        enc = model.encode(coords, torch.tensor([[0.2, 0.8], [1.0, 0.0]]))
        assert enc.nodes.shape == (2, 13, 128) and enc.graph.shape == (2, 128)
        assert enc.keys.shape == enc.values.shape == (2, 8, 13, 16)
        first = torch.arange(1, 6)[None].expand(2, 5)
        out = rollout(model, enc, coords, dist, torch.arange(2), 3, first)
    assert out.objectives.shape == (2, 5, 2) and out.agents.shape == out.nodes.shape
    assert out.agents.shape[:2] == (2, 5) and 12 <= out.agents.shape[2] <= 12 + 2
    assert (out.nodes[:, :, 0] == first).all() and (out.agents[:, :, 0] == 0).all()


def test_node_logits_equal_the_unfolded_formula():
    """The folded W_q / W^xi of node selection give the paper's scores: [c_a; r_a] -> W_q -> MHA -> W^xi -> SHA."""
    model = _model(CAMOConfig(), seed=2).double()
    coords, _ = _batch([uniform(9, 2, seed=5)], dtype=torch.float64)
    enc = model.encode(coords, torch.tensor([[0.4, 0.6]], dtype=torch.float64))
    current = torch.tensor([[0, 3, 7]])
    length = torch.tensor([[0.0, 0.4, 1.3]], dtype=torch.float64)
    allowed = torch.rand(1, 3, 10, generator=torch.Generator().manual_seed(0)) > 0.4
    allowed[..., 1] = True
    with torch.no_grad():
        got = model.node_logits(enc, current, length, allowed)
        last = enc.nodes[0, current[0]]  # (K, d)
        q = model.node_query(torch.cat([last, length[0, :, None]], dim=-1)).view(3, 8, 16).transpose(0, 1)
        keys, values = enc.keys[0], enc.values[0]  # (heads, N, dk)
        att = (q @ keys.transpose(1, 2) / 4.0).masked_fill(~allowed[0][None], float("-inf")).softmax(-1)
        glimpse = model.node_out((att @ values).transpose(0, 1).reshape(3, 128))
        want = 10.0 * torch.tanh(glimpse @ enc.nodes[0].T / np.sqrt(128))
    want = want.masked_fill(~allowed[0], float("-inf"))
    assert torch.allclose(got[0], want, atol=1e-10)


@pytest.mark.parametrize("cfg", [TINY, dataclasses.replace(TINY, gated_aggregation=False, conditional_attention=False)])
def test_encoder_is_equivariant_to_node_order(cfg):
    model = _model(cfg)
    inst = uniform(15, 2, seed=3)
    coords, _ = _batch([inst])
    perm = torch.cat(
        [torch.zeros(1, dtype=torch.long), 1 + torch.randperm(15, generator=torch.Generator().manual_seed(1))]
    )
    pref = torch.tensor([[0.3, 0.7]])
    with torch.no_grad():
        a = model.encode(coords, pref).nodes[0]
        b = model.encode(coords[:, perm], pref).nodes[0]
    assert torch.allclose(a[perm], b, atol=1e-5)
    assert not torch.allclose(a[1:], a[1:].roll(1, 0), atol=1e-3)  # embeddings do depend on the node


def test_ablation_switches_change_the_model():
    full = _model(TINY)
    plain = _model(dataclasses.replace(TINY, gated_aggregation=False, conditional_attention=False))
    assert len(full.state_dict()) > len(plain.state_dict())
    assert not any("film" in k or "gate" in k for k in plain.state_dict())


@pytest.mark.parametrize("n,agents", [(1, 1), (4, 6), (9, 1), (10, 3), (17, 4)])
def test_sampled_rollouts_are_feasible_and_match_the_env(n, agents):
    check_sampled_rollouts(_model(), n, agents)


def test_log_prob_is_the_sum_of_sampled_step_log_probs():
    model = _model()
    inst = [uniform(6, 2, seed=1)]
    coords, dist = _batch(inst, torch.float64)
    model = model.double()
    enc = model.encode(coords, torch.tensor([[0.4, 0.6]], dtype=torch.float64))
    uniforms = torch.rand(1, 1, 8, 2, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    out = rollout(model, enc, coords, dist, torch.arange(1), 2, None, uniforms=uniforms)
    assert out.log_prob.shape == (1, 1) and float(out.log_prob.detach()) < 0
    out.log_prob.sum().backward()
    assert all(p.grad is not None for p in model.parameters())


def test_sampling_draws_from_the_policy_and_never_a_masked_entry():
    from camo.decoding import select_actions

    logits = torch.tensor([float("-inf"), 0.0, 1.0, float("-inf"), -1.0, float("-inf")])
    probs = torch.softmax(logits, dim=0)
    u = torch.rand(200_000, generator=torch.Generator().manual_seed(3))
    u = torch.cat([u, torch.tensor([0.0, 1.0 - 2.0**-24])])  # both ends of [0, 1)
    picks = select_actions(logits.expand(1, len(u), 6), u[None])[0]
    assert set(picks.tolist()) <= {1, 2, 4} and picks[-2] == 1 and picks[-1] == 4
    freq = torch.bincount(picks, minlength=6).double() / len(u)
    assert torch.allclose(freq, probs.double(), atol=5e-3)


def test_uniforms_of_the_wrong_shape_are_refused():
    model = _model()
    coords, dist = _batch([uniform(5, 2, seed=0)])
    with torch.no_grad():
        enc = model.encode(coords, torch.tensor([[0.5, 0.5]]))
        with pytest.raises(ValueError, match="T >= n \\+ A = 7"):
            rollout(model, enc, coords, dist, torch.arange(1), 2, None, uniforms=torch.rand(1, 1, 6, 2))


def test_a_batch_in_chunks_trains_like_the_whole_batch():
    from camo.train import train_step

    whole = TrainConfig(batch_size=6, n_min=7, n_max=9, starts=0)
    chunked = dataclasses.replace(whole, max_rollouts=10)  # one instance per backward pass
    results = []
    for cfg in (whole, chunked):
        model = _model(TINY, seed=1).train()
        opt = torch.optim.Adam(model.parameters(), lr=1e-3)
        stats = [train_step(model, model, opt, cfg, 0, step, torch.device("cpu")) for step in range(2)]
        results.append((stats, torch.cat([p.detach().flatten() for p in model.parameters()])))
    (stats_a, params_a), (stats_b, params_b) = results
    np.testing.assert_allclose(stats_a, stats_b, rtol=1e-5, atol=1e-6)
    assert torch.allclose(params_a, params_b, atol=1e-6)
    assert not torch.allclose(params_a, torch.cat([p.flatten() for p in _model(TINY, seed=1).parameters()]))


def test_policy_in_the_env_equals_batched_greedy():
    model = _model(seed=4).double()
    instances = [uniform(11, 3, seed=s) for s in range(3)]
    prefs = np.array([[1.0, 0.0], [0.3, 0.7], [0.0, 1.0]])
    for instance in instances:
        batched = [decode_instances(model, [instance], p[None], starts=1)[0][0] for p in prefs]
        policy = CAMOPolicy(model)
        for p, expected in zip(prefs, batched):
            env = momtsp_env.env(n_nodes=11, n_agents=3)
            env.reset(options={"instance": instance, "preference": tuple(p)})
            assert policy.play(env) == expected


def test_decode_instances_best_and_union():
    model = _model()
    instances = [uniform(8, 2, seed=s) for s in range(2)]
    prefs = uniform_preferences(5)
    best = decode_instances(model, instances, prefs, starts=4)
    assert [len(r) for r in best] == [5, 5]
    ia = decode_instances(model, instances, prefs, starts=4, augment=True, keep="union")
    ref = (10.0, 10.0)
    for inst, b, u in zip(instances, best, ia):
        hb = momtsp_env.normalized_hv(replay_many(inst, b), ref)
        hu = momtsp_env.normalized_hv(replay_many(inst, u), ref)
        assert hu >= hb - 1e-12  # the union of all candidates (views x starts) dominates the per-preference picks
    with pytest.raises(ValueError, match=r"starts must be in 0..n=8 \(0 = n\)"):
        decode_instances(model, instances, prefs, starts=9)
    with pytest.raises(ValueError, match="share n and n_agents"):
        decode_instances(model, [instances[0], uniform(9, 2, seed=0)], prefs)
    with pytest.raises(ValueError, match="keep must be one of"):
        decode_instances(model, instances, prefs, keep="all")


def test_dihedral_transforms_keep_distances():
    coords = torch.rand(7, 2, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    views = dihedral(coords)
    assert views.shape == (8, 7, 2)
    d0 = torch.cdist(coords, coords)
    for v in views:
        assert torch.allclose(torch.cdist(v, v), d0)
    assert len({tuple(v.flatten().tolist()) for v in views}) == 8


TRAIN = TrainConfig(
    epochs=2,
    instances_per_epoch=12,
    batch_size=4,
    n_min=5,
    n_max=7,
    agents_min=1,
    agents_max=3,
    val_instances=2,
    val_preferences=3,
    val_starts=2,
    lr=1e-3,
)


def test_training_resumes_bit_for_bit(tmp_path):
    a, b = train_whole_and_in_cuts(tmp_path, TRAIN, TINY)
    assert a["progress"]["instances"] == b["progress"]["instances"] == 24
    for name, tensor in a["model"].items():
        assert torch.equal(tensor, b["model"][name]), name
    assert [r["loss"] for r in a["log"]] == [r["loss"] for r in b["log"]]
    assert (tmp_path / "full" / "log.csv").read_text().count("\n") == 3
    best_full, best_cut = (read_checkpoint(tmp_path / run / "best.pt") for run in ("full", "cut"))
    assert all(torch.equal(t, best_cut["model"][k]) for k, t in best_full["model"].items())
    scores = [np.mean([r[f"val_hv_{s}"] for s in TRAIN.val_sets]) for r in a["log"]]
    assert best_full["progress"]["epoch"] == 1 + int(np.argmax(scores))
    with pytest.raises(FileExistsError, match="resume"):
        train(tmp_path / "full", TRAIN, TINY, progress=False)
    with pytest.raises(CheckpointError, match="different model config"):
        train(tmp_path / "full", model_cfg=CAMOConfig(), resume=True, progress=False)


def test_a_terminated_training_checkpoints_its_step_and_resumes(tmp_path, monkeypatch, capsys):
    """SIGTERM (a kill, or the end of a session's background job) stops training after the step in flight with a
    checkpoint of that step, not of the last periodic save; --resume then finishes the run."""
    import signal

    import camo.train as camo_train

    real_step, calls = camo_train.train_step, []

    def step_then_kill(*args, **kwargs):
        out = real_step(*args, **kwargs)
        calls.append(1)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGTERM)
        return out

    monkeypatch.setattr(camo_train, "train_step", step_then_kill)
    before = signal.getsignal(signal.SIGTERM)
    ckpt = train(tmp_path / "run", TRAIN, TINY, progress=False)
    assert read_checkpoint(ckpt)["progress"]["instances"] == 2 * TRAIN.batch_size
    assert "stopped by SIGTERM after step 2 of epoch 0" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is before  # the handler is put back
    monkeypatch.setattr(camo_train, "train_step", real_step)
    done = read_checkpoint(train(tmp_path / "run", TRAIN, TINY, resume=True, progress=False))
    assert done["progress"]["instances"] == TRAIN.epochs * TRAIN.instances_per_epoch


def test_training_improves_the_tchebycheff_cost():
    from camo.train import train_step

    # d = 32 learns reliably in 80 steps: the ratio after/before was 0.77-0.89 over training seeds 0-5
    cfg = TrainConfig(batch_size=16, n_min=8, n_max=8, agents_min=2, agents_max=2, lr=1e-3)
    model = _model(CAMOConfig(embed_dim=32, n_heads=4, ff_hidden=64, n_layers=2), seed=1)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    instances = momtsp_env.generate_dataset(16, 2, 8, seed=5)
    prefs = uniform_preferences(5)

    def cost() -> float:
        found = decode_instances(model, instances, prefs, starts=1)
        values = [momtsp_env.tchebycheff(replay_many(i, r), prefs).mean() for i, r in zip(instances, found)]
        return float(np.mean(values))

    before = cost()
    model.train()
    rewards = [train_step(model, model, opt, cfg, 0, step, torch.device("cpu"))[1] for step in range(80)]
    after = cost()
    assert after < 0.9 * before, (before, after)
    assert np.mean(rewards[-10:]) > np.mean(rewards[:10])  # reward = -Tchebycheff rises


@pytest.mark.skipif(shutil.which("torchrun") is None and not hasattr(torch.distributed, "run"), reason="no torchrun")
def test_torchrun_gloo_keeps_replicas_identical(tmp_path):
    script = Path(__file__).with_name("ddp_two_steps.py")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc_per_node",
        "2",
        "--master_port",
        free_port(),
        str(script),
        str(tmp_path),
    ]
    subprocess.run(cmd, check=True, env=env, timeout=240, capture_output=True)
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt", weights_only=True) for r in (0, 1))
    assert r0["losses"] != r1["losses"]  # the ranks trained on different instances
    for name, tensor in r0["weights"].items():
        assert torch.equal(tensor, r1["weights"][name]), name
    torch.manual_seed(0)
    fresh = CAMOModel(CAMOConfig(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1)).state_dict()  # the worker's model
    assert any(not torch.equal(fresh[k], r0["weights"][k]) for k in fresh)  # the steps did change the weights


def test_checkpoint_errors(tmp_path):
    small = _model()
    path = tmp_path / "small.pt"
    save_checkpoint(path, {"model_config": TINY.to_dict(), "model": small.state_dict()})
    assert isinstance(load_model(path), CAMOModel)
    with pytest.raises(CheckpointError, match="differs from the requested"):
        load_model(path, CAMOConfig())
    wrong = tmp_path / "wrong.pt"
    wider = dataclasses.replace(TINY, embed_dim=32)
    save_checkpoint(wrong, {"model_config": wider.to_dict(), "model": small.state_dict()})
    with pytest.raises(CheckpointError, match=r"has shape \(16, 2\), the model's config needs \(32, 2\)"):
        load_model(wrong)
    deeper = tmp_path / "deeper.pt"
    save_checkpoint(deeper, {"model_config": CAMOConfig().to_dict(), "model": small.state_dict()})
    with pytest.raises(CheckpointError, match="weights do not fit the model: missing"):
        load_model(deeper)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="not a readable CAMO checkpoint"):
        load_model(junk)
    foreign = tmp_path / "foreign.pt"
    torch.save({"state_dict": {}}, foreign)
    with pytest.raises(CheckpointError, match="format is None"):
        load_model(foreign)
    bad_cfg = tmp_path / "badcfg.pt"
    save_checkpoint(bad_cfg, {"model_config": {**TINY.to_dict(), "depth": 3}, "model": small.state_dict()})
    with pytest.raises(CheckpointError, match="no field"):
        load_model(bad_cfg)
    with pytest.raises(FileNotFoundError):
        load_model(tmp_path / "missing.pt")


def test_solver_interface(tmp_path):
    path = tmp_path / "m.pt"
    save_checkpoint(path, {"model_config": TINY.to_dict(), "model": _model().state_dict()})
    inst = uniform(9, 2, seed=7)
    for name, bf16 in (("camo", False), ("camo-ia", False), ("camo", True)):
        result = get_solver(name, checkpoint=str(path), n_preferences=11, bf16=bf16).solve(inst, seed=0)
        np.testing.assert_array_equal(result.points, replay_many(inst, result.routes))
        assert len(momtsp_env.non_dominated(result.points)) == len(result.points)
        assert result.info["augment"] == (name == "camo-ia")
    with pytest.raises(ValueError, match="keep must be one of"):
        get_solver("camo", keep="all")
    with pytest.raises(ValueError, match="no config field"):
        get_solver("camo", beam=3)


def test_config_errors_name_the_value():
    with pytest.raises(ValueError, match="divisible by n_heads"):
        CAMOConfig(embed_dim=100, n_heads=8)
    with pytest.raises(ValueError, match=r"ranges must be non-empty: n 50..20"):
        TrainConfig(n_min=50, n_max=20)
    with pytest.raises(ValueError, match="has no field"):
        TrainConfig.from_dict({"epochs": 3, "warmup": 1})
    assert TrainConfig.from_dict(TRAIN.to_dict()) == TRAIN


def test_train_cli_resume_refuses_a_changed_config(tmp_path, capsys):
    from experiments.cli import main

    out = str(tmp_path / "run")
    args = [
        "train",
        "--out",
        out,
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
        "--embed-dim",
        "16",
        "--n-heads",
        "2",
        "--ff-hidden",
        "32",
        "--n-layers",
        "1",
    ]
    assert main(args) == 0
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--out", out, "--resume", "--lr", "0.1"])
    assert exit_info.value.code == 2 and "drop ['lr']" in capsys.readouterr().err
    assert main(["train", "--out", out, "--resume", "--epochs", "2"]) == 0
    assert read_checkpoint(Path(out) / "last.pt")["progress"]["epoch"] == 2


def test_solver_warns_outside_the_unit_square(tmp_path):
    path = tmp_path / "m.pt"
    save_checkpoint(path, {"model_config": TINY.to_dict(), "model": _model().state_dict()})
    inst = momtsp_env.Instance(uniform(6, 2, seed=1).coords * 50, 2, name="wide")
    with pytest.warns(UserWarning, match="wide spans"):
        get_solver("camo", checkpoint=str(path), n_preferences=3).solve(inst, seed=0)


def test_torchrun_train_cli_stops_all_ranks_together(tmp_path):
    out = tmp_path / "ddp"
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc_per_node",
        "2",
        "--master_port",
        free_port(),
        "-m",
        "experiments.cli",
        "train",
        "--out",
        str(out),
        "--device",
        "cpu",
        "--epochs",
        "2",
        "--instances-per-epoch",
        "8",
        "--batch-size",
        "4",
        "--n-min",
        "5",
        "--n-max",
        "6",
        "--val-instances",
        "1",
        "--val-preferences",
        "3",
        "--embed-dim",
        "16",
        "--n-heads",
        "2",
        "--ff-hidden",
        "32",
        "--n-layers",
        "1",
        "--max-wall-s",
        "1e-9",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, env=env, timeout=240, capture_output=True, text=True)  # rank 0's stop reaches rank 1
    assert proc.returncode == 0, proc.stderr[-4000:]
    progress = read_checkpoint(out / "last.pt")["progress"]
    assert (progress["epoch"], progress["step"]) == (0, 1)


def test_init_from_starts_a_new_run_from_weights(tmp_path, capsys):
    first = train(tmp_path / "a", TRAIN, TINY, progress=False)
    phase = dataclasses.replace(TRAIN, epochs=1, val_instances=0)
    second = train(tmp_path / "b", phase, TINY, init_from=first, progress=False)
    assert read_checkpoint(second)["progress"]["instances"] == 12  # a new run, counted from zero
    with pytest.raises(CheckpointError, match="differs from the requested"):
        train(tmp_path / "c", phase, dataclasses.replace(TINY, n_layers=1), init_from=first, progress=False)
    from experiments.cli import main

    with pytest.raises(SystemExit) as stop:  # both: refused, not --init-from silently dropped
        main(["train", "--out", str(tmp_path / "b"), "--resume", "--init-from", str(first)])
    assert stop.value.code == 2 and "give one of them" in capsys.readouterr().err


def test_validate_camo_scores_checkpoints_on_three_validation_sets(capsys):
    from experiments.scripts.validate_camo import main as validate_main

    from camo.solver import DEFAULT_CHECKPOINT

    path = DEFAULT_CHECKPOINT  # a trained model: every set gets a front inside its reference point
    validate_main([str(path), "--instances", "1", "--starts", "1"])
    line = capsys.readouterr().out.splitlines()[1].split()
    hv = [float(v) for v in line[1:4]]
    assert line[0] == str(path) and all(0 < v < 1 for v in hv)
    assert float(line[4]) == pytest.approx(np.mean(hv), abs=1e-4)


def test_validate_camo_holds_checkpoints_against_one_on_the_same_instances(tmp_path, capsys):
    from experiments.scripts.validate_camo import ALL, comparisons, main as validate_main

    from camo.solver import DEFAULT_CHECKPOINT

    rng = np.random.default_rng(0)
    base = {"A": rng.uniform(0.2, 0.3, 30), "B": rng.uniform(0.4, 0.5, 30)}
    better = {name: hv + 0.01 for name, hv in base.items()}
    mixed = {"A": base["A"] + 0.01, "B": base["B"] - 0.01}
    tests = {(t.method, t.set_name): t for t in comparisons({"base": base, "better": better, "mixed": mixed}, "base")}
    assert {k for k in tests} == {(m, s) for m in ("better", "mixed") for s in ("A", "B", ALL)}
    assert all(tests["better", s].marker == "+" and tests["better", s].n == n for s, n in (("A", 30), (ALL, 60)))
    assert tests["mixed", "A"].marker == "+" and tests["mixed", "B"].marker == "-"
    assert tests["mixed", ALL].mean_diff == pytest.approx(0.0, abs=0.01) and tests["mixed", ALL].n == 60

    variant = DEFAULT_CHECKPOINT.parent / "variants" / "camo-wo-ga.pt"
    out = tmp_path / "hv.csv"
    validate_main(
        [str(variant), "--against", str(DEFAULT_CHECKPOINT), "--instances", "2", "--starts", "1", "--csv", str(out)]
    )
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith(str(DEFAULT_CHECKPOINT)) and lines[2].startswith(str(variant))
    assert lines[-1].startswith(str(variant)) and lines[-1].count("n=2") == 3 and "n=6" in lines[-1]
    rows = out.read_text().splitlines()
    assert rows[0] == "checkpoint,set,instance,hv" and len(rows) == 1 + 2 * 3 * 2


def test_camo_ls_improves_on_camo_and_replays():
    from momtsp_env import replay

    inst = momtsp_env.uniform(14, 2, seed=4)
    ref = (9.0, 7.0)
    base = get_solver("camo", starts=1, n_preferences=11).solve(inst, seed=0)
    hybrid = get_solver("camo-ls", n_preferences=11).solve(inst, seed=0)
    assert momtsp_env.normalized_hv(hybrid.points, ref) > momtsp_env.normalized_hv(base.points, ref)
    for routes, point in zip(hybrid.routes, hybrid.points):
        assert np.array_equal(replay(inst, routes), point)
    again = get_solver("camo-ls", n_preferences=11).solve(inst, seed=0)
    assert np.array_equal(again.points, hybrid.points)
    with pytest.raises(ValueError, match="keep must be 'best'"):
        get_solver("camo-ls", keep="union")
    with pytest.raises(ValueError, match="ls_scalarizations must be a non-empty subset"):
        get_solver("camo-ls", ls_scalarizations=("pbi",))


def test_best_view_keeps_one_augmentation_and_never_beats_best_per_preference():
    from camo.inference import decode_instances
    from momtsp_env import evaluate

    from camo.solver import DEFAULT_CHECKPOINT

    model = load_model(DEFAULT_CHECKPOINT)
    insts = momtsp_env.generate_dataset(12, 2, 2, seed=9)
    prefs = uniform_preferences(7)
    best = decode_instances(model, insts, prefs, starts=3, augment=True, keep="best")
    view = decode_instances(model, insts, prefs, starts=3, augment=True, keep="best_view")
    for inst, b, v in zip(insts, best, view):
        assert len(b) == len(v) == len(prefs)
        for lam, rb, rv in zip(prefs, b, v):
            tb = max(lam * np.asarray(evaluate(inst, rb)))
            tv = max(lam * np.asarray(evaluate(inst, rv)))
            assert tb <= tv + 1e-9


@pytest.mark.parametrize("method,engine", [("nsga2", "array"), ("nsga2", "pymoo"), ("nsga3", "array"), ("mogls", None)])
def test_warm_start_from_camo_keeps_its_front(method, engine):
    inst = momtsp_env.uniform(40, 3, seed=6)  # large enough that one generation from random stays far behind
    ref = (14.0, 11.0)
    camo = get_solver("camo").solve(inst, seed=0)
    budget = {"n_iter": 2, "pop_size": 30} if method == "mogls" else {"n_gen": 1}
    options = dict(budget, init="camo", progress=False, **({"engine": engine} if engine else {}))
    warm = get_solver(method, **options).solve(inst, seed=0)
    cold = get_solver(method, **dict(options, init=None)).solve(inst, seed=0)
    assert momtsp_env.normalized_hv(warm.points, ref) >= momtsp_env.normalized_hv(camo.points, ref) - 1e-12
    assert momtsp_env.normalized_hv(warm.points, ref) > momtsp_env.normalized_hv(cold.points, ref)
    with pytest.raises(ValueError, match="init must name another registered solver"):
        get_solver(method, **dict(options, init=method)).solve(inst, seed=0)


def test_preparing_a_warm_started_moea_loads_its_warm_start_model(monkeypatch):
    """``prepare()`` of an MOEA with ``init`` prepares the warm-start solver too, so a timed solve leaves out its
    model loading."""
    from camo.solver import CAMOSolver

    prepared = []
    monkeypatch.setattr(CAMOSolver, "prepare", lambda self: prepared.append(self.config.checkpoint))
    for method in ("nsga2", "mogls"):
        get_solver(method, init="camo", progress=False).prepare()
    assert len(prepared) == 2
    get_solver("nsga2", progress=False).prepare()
    assert len(prepared) == 2


def test_a_model_card_shows_reinforce_and_self_improvement_epochs():
    from experiments.scripts.export_camo import model_card

    log = [
        {"epoch": 0, "instances": 64, "wall_s": 36.0, "loss": 1.0, "reward": -5.0, "val_hv_N20A2": 0.2},
        {
            "epoch": 1,
            "instances": 128,
            "wall_s": 72.0,
            "cpu_s": 70.0,
            "loss": 0.9,
            "label_gain": 8.5,
            "labelled": 1600,
            "val_hv_N20A2": 0.21,
        },
    ]
    card = model_card(
        {
            "policy": "mo-parco",
            "model_config": {"embed_dim": 16},
            "log": log,
            "progress": {"instances": 128, "wall_s": 72.0, "cpu_s": 70.0, "epoch": 2},
            "card": {"note 1": "x"},
        },
        "m.pt",
    )
    assert card.startswith("# MO-PARCO model card: `m.pt`") and "(CPU time 0.02 h)" in card
    assert "| 0 | 64 | 0.01 |  | 1.0000 | -5.0000 |  |  | 0.2000 |" in card
    assert "| 1 | 128 | 0.02 | 0.02 | 0.9000 |  | 8.50 | 1,600 | 0.2100 |" in card


def test_export_as_is_ships_a_snapshot_byte_for_byte_with_its_card(tmp_path):
    """``export_camo --as-is``: the shipped file is the snapshot's bytes (the solve cache keys a checkpoint by its
    sha256, so its cached rows carry over), the notes go into the card; a file with optimiser state is refused."""
    from experiments.scripts.export_camo import main as export

    model = CAMOModel(CAMOConfig(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1))
    snap = tmp_path / "e0006.pt"
    base = {"model_config": model.cfg.to_dict(), "model": model.state_dict(), "progress": {"instances": 64}}
    save_checkpoint(snap, {**base, "card": {"note 1": "its own"}})
    export([str(snap), str(tmp_path / "ship" / "camo.pt"), "--as-is", "--hardware", "a CPU", "--note", "from x"])
    assert (tmp_path / "ship" / "camo.pt").read_bytes() == snap.read_bytes()
    card = (tmp_path / "ship" / "camo.md").read_text()
    assert "- note 1: its own\n- hardware: a CPU\n- note 2: from x" in card and "instances seen: 64" in card
    save_checkpoint(tmp_path / "last.pt", {**base, "optimizer": {}})
    with pytest.raises(ValueError, match="holds optimiser state"):
        export([str(tmp_path / "last.pt"), str(tmp_path / "x.pt"), "--as-is"])


def test_a_training_that_cannot_save_says_what_was_saved_and_how_to_go_on(tmp_path, capsys, monkeypatch):
    """A full disk while saving: no traceback; the message names the error, the checkpoint kept, the next step."""
    import camo.train as train_module
    from experiments.cli import main

    out = str(tmp_path / "run")
    args = [
        "train",
        "--out",
        out,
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
        "--embed-dim",
        "16",
        "--n-heads",
        "2",
        "--ff-hidden",
        "32",
        "--n-layers",
        "1",
    ]

    def full(path, previous, data):
        raise OSError(27, "File too large", str(path))

    monkeypatch.setattr(train_module, "_save_keeping_previous", full)
    with pytest.raises(SystemExit) as stop:
        main(args)
    err = capsys.readouterr().err
    assert (
        stop.value.code == 2
        and "File too large" in err
        and "no checkpoint was saved" in err
        and "run the same command again" in err
    )
    monkeypatch.undo()
    assert main(args) == 0  # the space freed: the same command
    monkeypatch.setattr(train_module, "_save_keeping_previous", full)
    with pytest.raises(SystemExit):
        main(["train", "--out", out, "--resume", "--epochs", "2"])
    err = capsys.readouterr().err
    assert f"the last checkpoint saved is {out}/last.pt" in err and "add --resume" in err
