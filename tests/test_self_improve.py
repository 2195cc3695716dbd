"""Self-improvement training: pseudo-labels (seeded, atomic, resumable, better than the model's own
samples), cross-entropy steps that learn the labels, and the training loop's resume and DDP guarantees."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

import momtsp_env
from camo.checkpoint import read_checkpoint
from camo.config import CAMOConfig, TrainConfig
from camo.model import CAMOModel
from camo.parco import MOPARCOConfig, MOPARCOModel
from camo.pseudo_labels import LabelStore, chunk_sizes, make_chunk
from camo.decoding import routes_from_actions
from camo.self_improve import ensure_labels, label_chunks
from camo.teacher import pad_actions
from momtsp_env import tchebycheff
from solvers.encoding import decode
from tests.conftest import free_port, train_whole_and_in_cuts

TINY = dict(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1)
SI = TrainConfig(
    mode="self-improve",
    epochs=2,
    instances_per_epoch=12,
    batch_size=4,
    labels_per_epoch=8,
    n_min=5,
    n_max=7,
    agents_min=1,
    agents_max=3,
    val_instances=2,
    val_preferences=3,
    val_starts=2,
    lr=1e-3,
    label_samples=3,
    snapshot_every=1,
)


def _model(cls, cfg_cls, seed=0, **kw):
    torch.manual_seed(seed)
    return cls(cfg_cls(**{**TINY, **kw}))


@pytest.mark.parametrize("cls,cfg_cls", [(CAMOModel, CAMOConfig), (MOPARCOModel, MOPARCOConfig)])
def test_a_model_trained_on_a_few_labels_decodes_them_greedily(cls, cfg_cls):
    model = _model(cls, cfg_cls, embed_dim=32, n_heads=4, ff_hidden=64, n_layers=2)
    instances = momtsp_env.generate_dataset(6, 2, 3, seed=3)
    rng = np.random.default_rng(0)
    labels = [[sorted(p.tolist()) for p in np.array_split(rng.permutation(6) + 1, 2)] for _ in instances]
    coords = torch.tensor(np.stack([i.coords for i in instances]), dtype=torch.float32)
    dist = torch.tensor(np.stack([i.dist for i in instances]), dtype=torch.float32)
    lam = torch.tensor([[0.2, 0.8], [0.5, 0.5], [0.9, 0.1]])
    taught = [model.teacher_actions(r, np.arange(7), np.full(2, 99)) for r in labels]
    forced = torch.as_tensor(pad_actions([seq for _, seq in taught], 8))[:, None]
    first = torch.tensor([[f] for f, _ in taught])
    rows = torch.arange(3)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    model.train()
    for _ in range(200):
        opt.zero_grad()
        loss = -model.rollout(model.encode(coords, lam), coords, dist, rows, 2, first, forced=forced).log_prob.sum()
        loss.backward()
        opt.step()
    model.eval()
    with torch.no_grad():
        out = model.rollout(model.encode(coords, lam), coords, dist, rows, 2, first)
    for i, inst in enumerate(instances):
        got = routes_from_actions(out.agents[i, 0].numpy(), out.nodes[i, 0].numpy(), 2)
        assert got == labels[i], i


def test_a_label_chunk_is_seeded_replays_and_beats_the_models_own_samples():
    model = _model(CAMOModel, CAMOConfig)
    cfg = dataclasses.replace(SI, n_min=12, n_max=12, agents_min=3, agents_max=3, batch_size=6)
    a, b = make_chunk(model, cfg, 0, 1), make_chunk(model, cfg, 0, 1)
    for key in ("coords", "preference", "routes", "label_obj", "model_obj"):
        np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(make_chunk(model, cfg, 0, 2)["coords"], a["coords"])
    assert (int(a["n"]), int(a["n_agents"])) == chunk_sizes(cfg, 0, 1) == (12, 3)
    label_g, model_g = tchebycheff(a["label_obj"], a["preference"]), tchebycheff(a["model_obj"], a["preference"])
    assert np.all(label_g <= model_g + 1e-9) and np.mean(label_g) < 0.95 * np.mean(model_g)  # untrained model
    for i in range(len(a["coords"])):
        inst = momtsp_env.Instance(a["coords"][i].astype(np.float64), 3)
        np.testing.assert_allclose(momtsp_env.replay(inst, decode(a["routes"][i], 12, 3)), a["label_obj"][i], rtol=1e-6)
    assert a["sample_s"] > 0 and a["ls_s"] > 0


def test_the_store_resumes_missing_chunks_and_workers_label_alike(tmp_path):
    model = _model(CAMOModel, CAMOConfig)
    store = LabelStore(tmp_path / "labels")
    state = lambda: {"policy": "camo", "model_config": model.cfg.to_dict(), "model": model.state_dict()}  # noqa: E731
    ensure_labels(store, model, state, SI, 0, progress=False)
    assert store.missing(0, label_chunks(SI)) == []
    first = store.read(0, 1)
    store.path(0, 1).unlink()  # as if killed before this chunk was written
    stamp = store.path(0, 0).stat().st_mtime_ns
    ensure_labels(store, model, state, SI, 0, label_map=map, progress=False)  # through the workers' path
    assert store.path(0, 0).stat().st_mtime_ns == stamp  # existing chunks are not recomputed
    again = store.read(0, 1)
    for key in ("coords", "routes", "label_obj"):
        np.testing.assert_array_equal(first[key], again[key])
    assert store.model_path(0).is_file()
    store.path(0, 0).write_bytes(b"PK\x03\x04 cut")
    with pytest.raises(ValueError, match=r"label chunk .*c00000.npz is unreadable"):
        store.read(0, 0)


@pytest.mark.parametrize("model_cfg", [CAMOConfig(**TINY), MOPARCOConfig(**TINY)], ids=["camo", "mo-parco"])
def test_self_improvement_training_resumes_bit_for_bit(tmp_path, model_cfg):
    cfg = dataclasses.replace(SI, rl_weight=0.5) if isinstance(model_cfg, MOPARCOConfig) else SI
    a, b = train_whole_and_in_cuts(tmp_path, cfg, model_cfg)
    for name, tensor in a["model"].items():
        assert torch.equal(tensor, b["model"][name]), name
    assert [r["loss"] for r in a["log"]] == [r["loss"] for r in b["log"]]
    row = a["log"][-1]
    assert row["labelled"] == 16 and row["label_cpu_s"] > 0 and row["label_gain"] >= 0
    assert 0 < row["label_s"] < row["wall_s"]
    snaps = sorted(p.name for p in (tmp_path / "full" / "snapshots").iterdir())
    assert snaps == ["e0001.pt", "e0002.pt"]
    assert all(
        torch.equal(t, read_checkpoint(tmp_path / "full" / "snapshots" / "e0002.pt")["model"][k])
        for k, t in a["model"].items()
    )
    # only the labels the next epoch would read are kept
    assert sorted(p.name for p in (tmp_path / "full" / "labels").iterdir()) == ["e0001"]


def test_torchrun_self_improvement_keeps_replicas_identical(tmp_path):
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
        "self-improve",
    ]
    subprocess.run(cmd, check=True, env=env, timeout=240, capture_output=True)
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt", weights_only=True) for r in (0, 1))
    assert r0["losses"] != r1["losses"]  # each rank trained on its own rows of the chunk
    for name, tensor in r0["weights"].items():
        assert torch.equal(tensor, r1["weights"][name]), name


def test_train_cli_labels_on_workers_as_in_process(tmp_path):
    """Local workers; Ray's ``map`` is the one its ``run`` uses (tests/test_reproduce.py runs it)."""
    from experiments.cli import main

    common = [
        "--mode",
        "self-improve",
        "--epochs",
        "1",
        "--instances-per-epoch",
        "4",
        "--batch-size",
        "4",
        "--labels-per-epoch",
        "8",
        "--label-samples",
        "2",
        "--n-min",
        "5",
        "--n-max",
        "6",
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
        "--threads",
        "1",
    ]
    assert main(["train", "--out", str(tmp_path / "here"), *common]) == 0
    assert main(["train", "--out", str(tmp_path / "workers"), *common, "--label-workers", "2"]) == 0
    here, there = LabelStore(tmp_path / "here" / "labels"), LabelStore(tmp_path / "workers" / "labels")
    assert there.model_path(0).is_file() and not here.model_path(0).exists()
    for chunk in range(2):
        a, b = here.read(0, chunk), there.read(0, chunk)
        for key in ("coords", "routes", "label_obj"):
            np.testing.assert_array_equal(a[key], b[key])
    a, b = read_checkpoint(tmp_path / "here" / "last.pt"), read_checkpoint(tmp_path / "workers" / "last.pt")
    assert all(torch.equal(t, b["model"][k]) for k, t in a["model"].items())
