"""#39's loop options (final norm, gradient clipping) and the calibration's one-agent decoding."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
import torch

from camo.checkpoint import load_model, model_config, save_checkpoint
from camo.config import CAMOConfig, TrainConfig
from camo.model import CAMOModel
from camo.reinforce import depot_rotations, optimizer_step, reinforce_backward, sample_batch
from experiments.scripts.calibrate_rl4co import DECODINGS, camo_costs

TINY = CAMOConfig(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=2)


def _tour_length(coords: np.ndarray, order) -> float:
    tour = [0, *order, 0]
    return float(sum(np.linalg.norm(coords[a] - coords[b]) for a, b in zip(tour, tour[1:])))


def test_final_norm_normalises_the_embeddings_over_the_tokens():
    torch.manual_seed(0)
    coords, pref = torch.rand(3, 11, 2) * 50, torch.full((3, 2), 0.5)
    plain = CAMOModel(TINY).embed(coords, pref)
    normed = CAMOModel(dataclasses.replace(TINY, final_norm=True)).embed(coords, pref)
    # with the norm the node embeddings sit near zero mean and unit scale per feature; without, they do not
    assert normed.std(dim=1).mean().item() == pytest.approx(1.0, abs=0.1)
    assert abs(plain.std(dim=1).mean().item() - 1.0) > 0.2
    assert normed.mean(dim=1).abs().max().item() < 0.5


def test_final_norm_travels_with_the_checkpoint_and_old_ones_load_without_it(tmp_path):
    cfg = dataclasses.replace(TINY, final_norm=True)
    model = CAMOModel(cfg)
    save_checkpoint(tmp_path / "m.pt", {"model_config": cfg.to_dict(), "model": model.state_dict()})
    loaded = load_model(tmp_path / "m.pt")
    assert loaded.cfg.final_norm and loaded.final_norm is not None
    old = {k: v for k, v in TINY.to_dict().items() if k != "final_norm"}  # a config written before #39
    assert model_config({"model_config": old}).final_norm is False


class _Recorder:
    """Stands in for the optimiser: records the gradients' global norm when stepped."""

    def __init__(self, params) -> None:
        self.params, self.norms = list(params), []

    def step(self) -> None:
        self.norms.append(float(torch.linalg.vector_norm(torch.stack([p.grad.norm() for p in self.params]))))


@pytest.mark.parametrize("clip", [0.0, 1e-3])
def test_gradients_are_clipped_to_grad_clip_before_the_step(clip):
    model = CAMOModel(TINY)
    enc = model.embed(torch.rand(2, 6, 2), torch.full((2, 2), 0.5))
    (enc.square().sum() * 100).backward()
    raw = float(
        torch.linalg.vector_norm(torch.stack([p.grad.norm() for p in model.parameters() if p.grad is not None]))
    )
    for p in model.parameters():
        if p.grad is None:
            p.grad = torch.zeros_like(p)
    recorder = _Recorder(model.parameters())
    optimizer_step(model, recorder, dataclasses.replace(TrainConfig(), grad_clip=clip))
    assert raw > 1e-2
    assert recorder.norms[0] == pytest.approx(clip if clip else raw, rel=1e-4)


def test_grad_clip_must_not_be_negative():
    with pytest.raises(ValueError, match="grad_clip must be >= 0"):
        TrainConfig(grad_clip=-1.0)


def test_one_agent_lengths_are_tour_lengths_never_below_the_optimum():
    torch.manual_seed(1)
    model = CAMOModel(dataclasses.replace(TINY, final_norm=True)).eval()
    coords = np.random.default_rng(0).random((3, 7, 2))
    costs = {name: camo_costs(model, coords, name) for name in DECODINGS}
    for lengths in costs.values():
        for c, length in zip(coords, lengths):
            best = min(_tour_length(c, p) for p in itertools.permutations(range(1, 7)))
            assert best - 1e-5 <= length <= 2 * np.sqrt(2) * 7
    # the forced starts include the greedy rollout's own first target
    assert np.all(costs["forced K=20 (CAMO's own)"] <= costs["free greedy K=1"] + 1e-6)
    np.testing.assert_array_equal(camo_costs(model, coords, "free sampled K=20"), costs["free sampled K=20"])  # seeded
    # two targets: every tour has the same length, so the decoded one must be it, whichever node is the depot
    tiny = np.random.default_rng(2).random((4, 3, 2))
    for name in DECODINGS:
        np.testing.assert_allclose(camo_costs(model, tiny, name), [_tour_length(c, (1, 2)) for c in tiny], rtol=1e-5)


def test_depot_rotations_put_each_node_first_and_keep_the_distances():
    coords = torch.rand(2, 5, 2)
    dists = torch.cdist(coords, coords)
    rot, rot_d = depot_rotations(coords, dists)
    assert rot.shape == (2, 5, 5, 2) and rot_d.shape == (2, 5, 5, 5)
    for r in range(5):
        assert torch.equal(rot[:, r, 0], coords[:, r])
        rest = [j for j in range(5) if j != r]
        assert torch.equal(rot[:, r, 1:], coords[:, rest])
        torch.testing.assert_close(rot_d[:, r], torch.cdist(rot[:, r], rot[:, r]))


def test_rotate_is_the_one_agent_reinforce_control_only():
    with pytest.raises(ValueError, match="one-agent REINFORCE control"):
        TrainConfig(first="rotate", agents_min=1, agents_max=2)
    with pytest.raises(ValueError, match="first must be one of"):
        TrainConfig(first="random")


def test_a_rotate_step_trains_on_n_plus_one_free_rollouts_per_instance(monkeypatch):
    cfg = TrainConfig(first="rotate", agents_min=1, agents_max=1, n_min=5, n_max=5, batch_size=3, max_rollouts=7)
    model = CAMOModel(TINY)
    seen = []
    real = model.rollout

    def spy(enc, coords, dist, rows, n_agents, first, **kw):
        seen.append((coords.shape, first, kw["uniforms"].shape))
        return real(enc, coords, dist, rows, n_agents, first, **kw)

    monkeypatch.setattr(model, "rollout", spy)
    loss, reward = reinforce_backward(model, model, cfg, 0, 0, torch.device("cpu"))
    assert np.isfinite(loss) and reward < 0
    # max_rollouts 7 over K = 6 rollouts: one instance (its 6 depots) per chunk, 3 chunks
    assert [s[0] for s in seen] == [(6, 6, 2)] * 3 and all(s[1] is None for s in seen)
    assert all(s[2][:2] == (6, 1) for s in seen)
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.parameters())


@pytest.mark.parametrize("policy", ["camo", "mo-parco"])
def test_a_sample_step_decodes_k_free_rollouts_of_one_encoding_per_instance(monkeypatch, policy):
    """first="sample": any agent count, K free rollouts from the depot of one encoding per instance, each the
    same as that rollout decoded alone with its uniforms."""
    from camo.parco import MOPARCOConfig, MOPARCOModel

    cfg = TrainConfig(first="sample", starts=4, agents_min=2, agents_max=2, n_min=6, n_max=6, batch_size=3)
    model = CAMOModel(TINY) if policy == "camo" else MOPARCOModel(MOPARCOConfig(**dataclasses.asdict(TINY)))
    seen = []
    real = model.rollout

    def spy(enc, coords, dist, rows, n_agents, first, **kw):
        seen.append((coords.shape, first, tuple(rows.tolist()), kw["uniforms"].shape))
        return real(enc, coords, dist, rows, n_agents, first, **kw)

    monkeypatch.setattr(model, "rollout", spy)
    loss, _ = reinforce_backward(model, model, cfg, 0, 0, torch.device("cpu"))
    draws = model.draws_per_step(2)
    assert seen == [((3, 7, 2), None, (0, 1, 2), (3, 4, 8, draws))] and np.isfinite(loss)
    batch = sample_batch(cfg, 0, 0, model.draws_per_step, torch.device("cpu"))
    assert batch.first is None and batch.uniforms.shape[:2] == (3, 4)
    with torch.no_grad():
        enc = model.encode(batch.coords, batch.preference.expand(3, 2))
        step = real(enc, batch.coords, batch.dists, torch.arange(3), 2, None, uniforms=batch.uniforms).objectives
        one = model.encode(batch.coords[1:2], batch.preference[None])
        alone = torch.stack(
            [
                real(
                    one,
                    batch.coords[1:2],
                    batch.dists[1:2],
                    torch.arange(1),
                    2,
                    None,
                    uniforms=batch.uniforms[1:2, k : k + 1],
                ).objectives[0, 0]
                for k in range(4)
            ]
        )
    torch.testing.assert_close(step[1], alone)
    assert len(set(map(tuple, step[1].tolist()))) > 1  # free rollouts differ


def test_the_report_tables_each_curve_at_the_milestones(tmp_path):
    from experiments.scripts.calibrate_rl4co import DECODING_FIELDS, write_rows
    from experiments.scripts.calibration_report import write_report

    folder = tmp_path / "calibration"
    write_rows(
        folder / "a.csv",
        [
            {"label": "POMO", "seed": 0, "epoch": e, "instances": e * 10048, "cpu_s": 80.0 * e, "gap_pct": 2.0 / e}
            for e in (1, 3, 10)
        ],
    )
    write_rows(
        folder / "b.csv",
        [
            {
                "label": "CAMO",
                "seed": 1,
                "epoch": 1,
                "instances": 10048,
                "cpu_s": 200.0,
                "gap_pct": 5.0,
                "rotated_gap_pct": 4.0,
            }
        ],
    )
    md = write_report(folder).read_text()
    assert "| POMO | 0 | own | 2.00 % (80 s) | 0.67 % (240 s) | - | 0.20 % (800 s) | - | - |" in md
    assert "| CAMO | 1 | own | 5.00 % (200 s) | - | - | - | - | - |" in md
    assert "| CAMO | 1 | every node the depot | 4.00 % (200 s) | - | - | - | - | - |" in md
    # gap = 2 / epoch: a power law of exponent 1 in the instances, halved by twice the instances; one point: no fit
    assert "| POMO | 0 | own | 3 points, 10,048-100,480 | 1.000 | 1.00 | x2.0 |" in md
    assert md.count("| CAMO | 1 |") == 2
    assert "decoded every way" not in md
    write_rows(
        tmp_path / "calibration_decodings.csv",
        [
            {"task": "tsp", "label": "CAMO", "seed": 1, "epoch": 1, "instances": 10048, "decoding": d, "gap_pct": g}
            for d, g in (("free greedy K=1", 7.5), ("forced K=20 (CAMO's own)", 5.0))
        ],
        DECODING_FIELDS,
    )
    md = write_report(folder).read_text()
    assert "| loop | seed | instances | forced K=20 (CAMO's own) | free greedy K=1 |" in md
    assert "| CAMO | 1 | 10,048 | 5.00 % | 7.50 % |" in md
    assert (tmp_path / "calibration.png").stat().st_size > 10_000
    assert (tmp_path / "calibration.csv").read_text().count("\n") == 5
    assert "### Item 2's ablations" not in md and not (tmp_path / "calibration-ablations.png").exists()


def test_a_rate_is_the_least_squares_power_law_from_10k_on():
    from experiments.scripts.calibration_report import rate

    rows = [{"epoch": e, "instances": e * 10048, "gap_pct": 9.0 * (e * 10048) ** -0.3} for e in (1, 2, 5, 10)]
    fit = rate([{"epoch": 0, "instances": 100, "gap_pct": 80.0}, *rows], "gap_pct")  # epoch 0 left out
    assert fit.b == pytest.approx(0.3) and fit.r2 == pytest.approx(1.0)
    assert (fit.points, fit.first, fit.last) == (4, 10048, 100480)
    noisy = [{**r, "gap_pct": r["gap_pct"] * f} for r, f in zip(rows, (1.0, 1.2, 0.9, 1.1))]
    fit = rate(noisy, "gap_pct")
    assert 0 < fit.r2 < 1 and fit.b != pytest.approx(0.3, abs=1e-3)
    assert rate(rows[:2], "gap_pct") is None and rate(rows, "rotated_gap_pct") is None


def test_an_ablation_gets_its_own_table_and_plot_beside_the_loop_it_changes(tmp_path):
    from experiments.scripts.calibrate_rl4co import write_rows
    from experiments.scripts.calibration_report import ABLATED, ABLATION, write_report

    folder = tmp_path / "calibration"
    for name, label, gap in (("base", ABLATED, 2.0), ("abl", f"{ABLATION} lr 3e-4", 1.5), ("peer", "RL4CO POMO", 1.0)):
        rows = [{"label": label, "seed": 0, "epoch": 1, "instances": 10048, "cpu_s": 200.0, "gap_pct": gap + 1}]
        if label != "RL4CO POMO":
            rows[0]["rotated_gap_pct"] = gap
        write_rows(folder / f"{name}.csv", rows)
    md = write_report(folder).read_text()
    main, ablations = md.split("### Item 2's ablations")
    assert f"| {ABLATION} lr 3e-4 |" not in main and f"| {ABLATED} | 0 | every node the depot | 2.00 % (200 s)" in main
    assert f"| {ABLATION} lr 3e-4 | 0 | every node the depot | 1.50 % (200 s)" in ablations
    assert (
        f"| {ABLATED} | 0 | every node the depot | 2.00 % (200 s)" in ablations
        and "RL4CO" not in ablations.split("##")[0]
    )
    assert (tmp_path / "calibration-ablations.png").stat().st_size > 10_000


def test_the_rl4co_driver_writes_each_epoch_as_it_comes_and_says_how_to_resume(tmp_path, monkeypatch):
    """RL4CO runs in its own venv; the driver reads its JSON lines (a stand-in worker here)."""
    import experiments.scripts.calibrate_rl4co as cal

    import shutil

    shutil.copy(cal.testset_path("tsp"), tmp_path)  # the committed test set (making it takes the exact solver 100 s)
    monkeypatch.setattr(cal, "OUT", tmp_path)
    worker = tmp_path / "fake-python"
    worker.write_text(
        '#!/bin/sh\necho "Lightning says hello"\n'
        'echo \'{"epoch": 1, "instances": 10048, "cpu_s": 80.5, "gap_pct": 1.6, "lengths": [3.9]}\'\n'
        'echo \'{"epoch": 2, "instances": 20096, "cpu_s": 161.0}\'\nexit "${FAIL:-0}"\n'
    )
    worker.chmod(0o755)
    path = cal.run_rl4co(7, 2, str(worker), tmp_path / "scratch")
    rows = cal.read_rows(path)
    assert [(r["epoch"], r["cpu_s"], r["gap_pct"]) for r in rows] == [("1", "80.5", "1.6"), ("2", "161.0", "")]
    assert all(r["label"] == "RL4CO POMO" and r["seed"] == "7" for r in rows)
    monkeypatch.setenv("FAIL", "3")
    with pytest.raises(SystemExit, match="exit code 3; rerun the same command to resume"):
        cal.run_rl4co(7, 2, str(worker), tmp_path / "scratch")


def test_compile_decoder_wraps_the_per_step_functions_and_refuses_mo_parco():
    """Compiling itself is measured, not tested here (it costs the suite 20 CPU s): the profile's run compares
    the compiled decoder's routes and gradients with eager's (results/camo/step_profile.md)."""
    from camo.model import STEP_FUNCTIONS, compile_decoder
    from camo.parco import MOPARCOConfig, MOPARCOModel

    plain, model = CAMOModel(TINY), compile_decoder(CAMOModel(TINY))
    for name in STEP_FUNCTIONS:  # torch.compile's wrappers keep the function they compile
        assert hasattr(getattr(model, name), "_torchdynamo_orig_callable"), name
        assert not hasattr(getattr(plain, name), "_torchdynamo_orig_callable"), name
    with pytest.raises(ValueError, match="compiles CAMO's sequential decoder; got a MOPARCOModel"):
        compile_decoder(MOPARCOModel(MOPARCOConfig(**TINY.to_dict())))


def test_a_fixed_preference_is_every_steps_and_leaves_the_instances_as_they_were():
    from camo.reinforce import sample_batch

    free, fixed = TrainConfig(), TrainConfig(preference=(0, 3))
    assert fixed.preference == (0.0, 1.0)
    for step in range(3):
        a = sample_batch(free, 0, step, lambda n: 2, torch.device("cpu"))
        b = sample_batch(fixed, 0, step, lambda n: 2, torch.device("cpu"))
        assert torch.equal(b.preference, torch.tensor([0.0, 1.0])) and not torch.equal(a.preference, b.preference)
        assert torch.equal(a.coords, b.coords) and torch.equal(a.uniforms, b.uniforms)
    assert TrainConfig.from_dict(fixed.to_dict()) == fixed
    with pytest.raises(ValueError, match="non-negative"):
        TrainConfig(preference=(-1, 1))
    with pytest.raises(ValueError, match="fixes REINFORCE's preference"):
        TrainConfig(preference=(0, 1), mode="self-improve")


def test_the_makespan_task_costs_are_never_below_the_exact_makespan():
    from momtsp_env import Instance
    from solvers.exact import exact_front

    torch.manual_seed(2)
    model = CAMOModel(TINY).eval()
    coords = np.random.default_rng(5).random((3, 8, 2))
    costs = camo_costs(model, coords, "forced K=20 (CAMO's own)", "mtsp2")
    for c, cost in zip(coords, costs):
        assert exact_front(Instance(c, 2))[0][:, 1].min() - 1e-5 <= cost < np.inf
    with pytest.raises(ValueError, match="one agent only"):
        camo_costs(model, coords, "every node the depot K=21", "mtsp2")


def test_the_step_profile_names_the_cpu_and_its_bfloat16_instructions(monkeypatch, tmp_path):
    import experiments.scripts.profile_camo_step as profile

    text = profile.cpu_description()
    assert f"torch {torch.backends.cpu.get_cpu_capability()}" in text
    assert text.endswith("bfloat16 instructions: yes") or text.endswith("bfloat16 instructions: no")
    info = tmp_path / "cpuinfo"
    info.write_text("model name\t: Some CPU\nflags\t\t: fpu avx2 avx512f avx512_bf16\n")
    real = profile.Path

    monkeypatch.setattr(profile, "Path", lambda p: info if p == "/proc/cpuinfo" else real(p))
    monkeypatch.setattr("experiments.provenance.cpu_model", lambda: "Some CPU")
    assert profile.cpu_description().startswith("Some CPU,") and profile.cpu_description().endswith(": yes")
    info.write_text("model name\t: Other CPU\nflags\t\t: fpu avx2 avx512f\n")
    assert profile.cpu_description().endswith(": no")


@pytest.mark.parametrize("cpu_bf16", [False, True])
def test_cpu_bf16_runs_a_cpu_step_under_bfloat16_autocast_only_when_asked(monkeypatch, cpu_bf16):
    """#39 item 4: ``cpu_bf16`` autocasts a CPU training step to bfloat16 (``amp`` stays CUDA's switch); the
    gradient moves off float32's by rounding, not by a different computation."""
    cfg = TrainConfig(first="sample", starts=4, agents_min=2, agents_max=2, n_min=6, n_max=6, batch_size=3)
    torch.manual_seed(0)
    model = CAMOModel(TINY)
    seen = []
    real = model.rollout

    def spy(*args, **kw):
        seen.append(torch.is_autocast_enabled("cpu"))
        return real(*args, **kw)

    monkeypatch.setattr(model, "rollout", spy)
    grads = []
    for flag in (False, cpu_bf16):
        model.zero_grad(set_to_none=True)
        reinforce_backward(model, model, dataclasses.replace(cfg, cpu_bf16=flag), 0, 0, torch.device("cpu"))
        grads.append(torch.cat([p.grad.flatten() for p in model.parameters() if p.grad is not None]))
    assert seen == [False, cpu_bf16]
    rel = float(torch.linalg.vector_norm(grads[1] - grads[0]) / torch.linalg.vector_norm(grads[0]))
    if cpu_bf16:
        assert 1e-5 < rel < 0.2, rel
    else:
        assert rel == 0.0
    assert TrainConfig(cpu_bf16=cpu_bf16).autocast(torch.device("cpu")) is cpu_bf16
    assert TrainConfig(cpu_bf16=cpu_bf16, amp=False).autocast(torch.device("cuda")) is False
    assert TrainConfig(cpu_bf16=cpu_bf16).autocast(torch.device("cuda")) is True


def test_symmetries_must_be_one_to_eight_views_and_not_with_rotate():
    for bad in (0, 9, 2.0, True):
        with pytest.raises(ValueError, match="symmetries is L"):
            TrainConfig(symmetries=bad)
    with pytest.raises(ValueError, match="'rotate' already decodes"):
        TrainConfig(symmetries=2, first="rotate", agents_min=1, agents_max=1)


@pytest.mark.parametrize("first", ["depot", "sample"])
def test_a_symmetric_step_decodes_l_views_per_instance_under_one_baseline(monkeypatch, first):
    """symmetries = L: each instance's L dihedral views, K rollouts each with their own uniforms (view l:
    columns l K .. (l + 1) K - 1), each the same as that view decoded alone; one baseline over L x K."""
    from camo.inference import dihedral

    cfg = TrainConfig(first=first, starts=3, agents_min=2, agents_max=2, n_min=5, n_max=5, batch_size=2, symmetries=4)
    model = CAMOModel(TINY)
    seen = []
    real = model.rollout

    def spy(enc, coords, dist, rows, n_agents, first, **kw):
        seen.append((coords.shape, None if first is None else first.shape, kw["uniforms"].shape[:2]))
        out = real(enc, coords, dist, rows, n_agents, first, **kw)
        seen.append(out.objectives.detach())
        return out

    monkeypatch.setattr(model, "rollout", spy)
    loss, _ = reinforce_backward(model, model, cfg, 0, 0, torch.device("cpu"))
    assert np.isfinite(loss)
    assert seen[0] == ((8, 6, 2), None if first == "sample" else (8, 3), (8, 3))
    batch = sample_batch(cfg, 0, 0, model.draws_per_step, torch.device("cpu"))
    assert batch.uniforms.shape[:2] == (2, 12)
    views = dihedral(batch.coords)  # (8, b, N, 2)
    with torch.no_grad():
        for i, l in itertools.product(range(2), range(4)):
            c = views[l, i : i + 1]
            enc = model.encode(c, batch.preference[None])
            alone = real(
                enc,
                c,
                batch.dists[i : i + 1],
                torch.arange(1),
                2,
                None if batch.first is None else batch.first[i : i + 1],
                uniforms=batch.uniforms[i : i + 1, 3 * l : 3 * l + 3],
            ).objectives[0]
            torch.testing.assert_close(seen[1][4 * i + l], alone)
    # one baseline per instance over its 12 rollouts: the loss is the mean of -(R - mean_12 R) log p
    monkeypatch.setattr(model, "rollout", real)
    with torch.no_grad():
        from camo.reinforce import _rollouts
        from camo.tchebycheff import tchebycheff

        objectives, log_prob = _rollouts(model, model, batch, slice(0, 2), torch.device("cpu"))
        reward = -tchebycheff(objectives, batch.preference)
        expected = -((reward - reward.mean(dim=1, keepdim=True)) * log_prob).mean()
    assert objectives.shape == (2, 12, 2)
    assert loss == pytest.approx(float(expected), rel=1e-5, abs=1e-7)
