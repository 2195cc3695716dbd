import json

import numpy as np
import pytest

from experiments.cli import main
from experiments.runs import load_run
from momtsp_env import dataset, evaluate, replay
from solvers.greedy import greedy_routes


def test_demo_prints_front_and_writes_png(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--n-gen", "20"]) == 0
    out = capsys.readouterr().out
    assert "CAMO-IA front" in out and "NSGA-II" in out and "greedy, 101 preferences" in out
    assert "HV reference point (7.0, 6.0)" in out
    png = tmp_path / "demo.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_greedy_follows_the_preference():
    inst = dataset("N20A2", num=1)[0]
    total_first = evaluate(inst, greedy_routes(inst, (1, 0)))
    makespan_first = evaluate(inst, greedy_routes(inst, (0, 1)))
    assert total_first[0] < makespan_first[0] and makespan_first[1] < total_first[1]
    assert greedy_routes(inst, (0.3, 0.7)) == greedy_routes(inst, (0.3, 0.7))


def test_solve_writes_fronts_and_resumes(tmp_path, capsys):
    out = tmp_path / "run.npz"
    args = ["solve", "--method", "nsga2", "--dataset", "N20A2", "--set", "n_gen=5", "pop_size=20", "--out", str(out)]
    assert main(args + ["--limit", "2"]) == 0
    first = load_run(out)
    assert first.names == ["N20A2#0", "N20A2#1"] and first.meta["config"]["n_gen"] == 5
    insts = dataset("N20A2", num=3)
    for inst, routes, front in zip(insts, first.routes, first.fronts):
        assert np.array_equal(np.array([replay(inst, r) for r in routes]), front)
    assert main(args + ["--limit", "3"]) == 0  # resumes: instances 0 and 1 are kept as they were
    second = load_run(out)
    assert second.names[:2] == first.names and len(second.names) == 3
    assert all(np.array_equal(a, b) for a, b in zip(second.fronts, first.fronts))
    assert "mean over 3: HV" in capsys.readouterr().out
    with np.load(out) as data:  # every written result says where and with what it was made
        provenance = json.loads(str(data["provenance"]))
    assert len(provenance["git_commit"]) >= 7 and provenance["cpu"] and "numpy" in provenance["packages"]
    with pytest.raises(SystemExit):  # other settings into the same file: a clear error, exit 2
        main(["solve", "--method", "nsga2", "--dataset", "N20A2", "--limit", "3", "--set", "n_gen=6", "--out", str(out)])
    assert "holds a run with other settings" in capsys.readouterr().err


def test_a_run_file_is_tied_to_the_checkpoint_contents(tmp_path, capsys):
    import torch

    from camo.checkpoint import save_checkpoint
    from camo.config import CAMOConfig
    from camo.model import CAMOModel

    ckpt = tmp_path / "model.pt"
    cfg = CAMOConfig(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1)
    for seed in (0, 1):  # the same path, new weights
        torch.manual_seed(seed)
        model = CAMOModel(cfg)
        save_checkpoint(ckpt, {"model_config": cfg.to_dict(), "model": model.state_dict()})
        args = ["solve", "--method", "camo", "--dataset", "N20A2", "--limit", "1", "--out", str(tmp_path / "run.npz"),
                "--set", f"checkpoint={ckpt}", "starts=1", "n_preferences=5"]
        if seed == 0:
            assert main(args) == 0
            assert len(load_run(tmp_path / "run.npz").meta["checkpoint_sha256"]) == 64
        else:
            with pytest.raises(SystemExit):
                main(args)
            assert "holds a run with other settings" in capsys.readouterr().err


def test_solve_and_reproduce_share_one_store(tmp_path, capsys):
    from experiments.commands.reproduce import execute
    from experiments.execute import LocalBackend
    from experiments.harness.artefacts import ARTEFACTS
    from experiments.harness.plan import build_plan
    from experiments.store import Cache

    plan = build_plan(ARTEFACTS["table1"], out=tmp_path, limit=1, methods=["NSGA-II"], set_names=["N20A2"],
                      overrides=["n_gen=5", "pop_size=20"])
    execute(plan, LocalBackend(1), progress=False)
    (made,) = Cache(tmp_path / "cache").load(plan.cells[0].shard).values()
    assert "routes" not in made.info  # reproduce keeps no routes
    args = ["solve", "--method", "nsga2", "--dataset", "N20A2", "--limit", "1", "--set", "n_gen=5", "pop_size=20",
            "--store", str(tmp_path / "cache")]
    assert main(args + ["--out", str(tmp_path / "a.npz")]) == 0  # the same key: solved again for its routes
    (entry,) = Cache(tmp_path / "cache").shards()
    held = Cache(tmp_path / "cache").load(str(entry))
    assert list(held) == [made.key] and np.array_equal(held[made.key].points, made.points) and held[made.key].info["routes"]
    assert main(args + ["--out", str(tmp_path / "b.npz")]) == 0  # now taken from the store: nothing solved
    a, b = load_run(tmp_path / "a.npz"), load_run(tmp_path / "b.npz")
    assert a.seconds[0] == b.seconds[0] == held[made.key].seconds and np.array_equal(a.fronts[0], made.points)


def test_a_rerun_with_other_settings_gets_its_own_default_run_file(tmp_path, monkeypatch, capsys):
    """Changing a setting and running again is the most common thing a user does: the default run file is
    one per settings; only an explicit --out holding other settings is refused."""
    monkeypatch.chdir(tmp_path)
    base = ["solve", "--method", "nsga2", "--dataset", "N20A2", "--limit", "1", "--set", "pop_size=20"]
    assert main(base + ["n_gen=3"]) == 0
    assert main(base + ["n_gen=4"]) == 0
    assert main(base + ["n_gen=3"]) == 0  # the first settings again: their file, reused
    files = sorted((tmp_path / "momtsp_runs").glob("nsga2_N20A2_*.npz"))
    assert len(files) == 2 and sorted(load_run(f).meta["config"]["n_gen"] for f in files) == [3, 4]
    assert main(base + ["n_gen=3", "--seed", "1"]) == 0  # another seed: another file
    assert len(list((tmp_path / "momtsp_runs").glob("nsga2_N20A2_*.npz"))) == 3
    with pytest.raises(SystemExit):
        main(base + ["n_gen=4", "--out", str(files[0] if load_run(files[0]).meta["config"]["n_gen"] == 3 else files[1])])
    assert "holds a run with other settings" in capsys.readouterr().err
