"""Bad input and faults: clear errors before any work, no hang, no silent loss (the hardening issue)."""

import fcntl
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import momtsp_env
from experiments.run_files import solve_instances
from momtsp_env import Instance, uniform
from solvers import get_solver

ROOT = Path(__file__).resolve().parent.parent


def _momtsp(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "experiments.cli", *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


@pytest.mark.parametrize(
    "setting,message",
    [
        ("n_gen=abc", "nsga2.n_gen must be int, got 'abc'"),
        ('time_limit="5"', "nsga2.time_limit must be float | None, got '5'"),
        ("pop_size=0", "nsga2.pop_size must be in 2..inf, got 0"),
        ("progress=false", None),  # accepted: display only, no clash with the runner's own progress=False
    ],
)
def test_solve_config_errors_name_field_value_and_rule(tmp_path, setting, message):
    proc = _momtsp(
        "solve",
        "--method",
        "nsga2",
        "--dataset",
        "N20A2",
        "--limit",
        "1",
        "--set",
        setting,
        "n_gen=2" if not setting.startswith("n_gen") else "pop_size=10",
        "--out",
        str(tmp_path / "r.npz"),
    )
    if message is None:
        assert proc.returncode == 0, proc.stderr
    else:
        assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


@pytest.mark.parametrize(
    "name,field,value,message",
    [
        ("nsga3", "n_ref_dirs", 0, "nsga3.n_ref_dirs must be in 2..inf, got 0"),
        ("moead", "n_neighbors", 0, "moead.n_neighbors must be in 2..inf, got 0"),
        ("camo", "device", "cuda:0", "this torch build sees no CUDA device"),
        ("reference", "resolution", -1.0, "reference.resolution must be in 1.0..1000000000000.0, got -1.0"),
    ],
)
def test_config_ranges(name, field, value, message):
    if field == "device":
        import torch

        if torch.cuda.is_available():
            pytest.skip("a CUDA device is present")
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace("+", r"\+")):
        get_solver(name, **{field: value})


def test_out_folder_truncated_file_and_second_writer(tmp_path):
    insts = momtsp_env.dataset("N20A2", num=2)

    def solve(out, n_gen=2):
        return solve_instances(
            "nsga2", insts, label="N20A2", store=tmp_path / "store", overrides={"n_gen": n_gen}, out=out, progress=False
        )

    with pytest.raises(ValueError, match="is a folder"):
        solve(tmp_path)
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"")
    with pytest.raises(ValueError, match=r"broken.npz: not a run file"):
        solve(broken)
    out = tmp_path / "run.npz"
    with open(out.with_name(".run.npz.lock"), "a") as lock:  # another run holds the file
        fcntl.flock(lock, fcntl.LOCK_EX)
        with pytest.raises(ValueError, match="being written by another run"):
            solve(out)
    solve(out)
    with pytest.raises(ValueError, match="holds a run with other settings"):
        solve(out, n_gen=3)


def test_two_solve_processes_on_one_file_never_both_write(tmp_path):
    out = tmp_path / "run.npz"
    cmds = [
        ["solve", "--method", "nsga2", "--dataset", "N20A2", "--limit", "3", "--set", f"n_gen={g}", "--out", str(out)]
        for g in (300, 301)
    ]
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "experiments.cli", *c],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for c in cmds
    ]
    results = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    codes = sorted(r[2] for r in results)
    assert codes == [0, 2], results  # one wrote, the other was refused (at once, or after: other settings)
    refused = next(r for r in results if r[2] == 2)
    assert "another run" in refused[1] or "other settings" in refused[1]


def test_late_errors_come_before_solving(tmp_path):
    bad = tmp_path / "ref.npz"
    np.savez(bad, other=np.ones(3))
    start = time.perf_counter()
    proc = _momtsp(
        "solve",
        "--method",
        "nsga2",
        "--dataset",
        "N20A2",
        "--limit",
        "3",
        "--fronts",
        str(bad),
        "--out",
        str(tmp_path / "r.npz"),
    )
    assert proc.returncode == 2 and "has no 'hv_norm'" in proc.stderr and not (tmp_path / "r.npz").exists()
    proc = _momtsp(
        "solve",
        "--method",
        "nsga2",
        "--dataset",
        "N20A2",
        "--limit",
        "3",
        "--ref-point",
        "-1",
        "-1",
        "--out",
        str(tmp_path / "r.npz"),
    )
    assert proc.returncode == 2 and "--ref-point must be two positive finite numbers" in proc.stderr
    proc = _momtsp(
        "solve",
        "--method",
        "nsga2",
        "--dataset",
        "N20A2",
        "--limit",
        "3",
        "--fronts",
        str(tmp_path / "missing.npz"),
        "--out",
        str(tmp_path / "r.npz"),
    )
    assert proc.returncode == 2 and "no --fronts file" in proc.stderr
    assert time.perf_counter() - start < 60


def test_nonsense_is_refused():
    with pytest.raises(ValueError, match="coords are too large"):
        Instance(np.array([[0.0, 0.0], [1e200, 1e200]]), 1)
    with pytest.raises(ValueError, match="num must be an integer, got 2.5"):
        momtsp_env.dataset("N20A2", num=2.5)


def test_dataset_files(tmp_path):
    path = tmp_path / "d.npz"
    np.savez(path, coords=np.random.rand(3, 5, 2), n_agents=np.int64(2), names=np.array("one"))
    with pytest.raises(ValueError, match="holds 3 instances but 1 name"):
        momtsp_env.load_dataset(path)
    np.savez(path, coords=np.random.rand(3, 5, 2), n_agents=np.float64(2.7))
    with pytest.raises(ValueError, match="n_agents must be one integer, got 2.7"):
        momtsp_env.load_dataset(path)
    path.write_bytes(np.random.default_rng(0).bytes(300))
    with pytest.raises(ValueError, match="not a dataset file .an .npz is a zip archive"):
        momtsp_env.load_dataset(path)


def test_reference_solver_on_large_coordinates_does_not_hang():
    pytest.importorskip("pyvrp")
    unit = uniform(12, 2, seed=0)
    big = Instance(unit.coords * 1e8, 2)
    opts = dict(time_per_solve=0.2, n_eps=3, bisection_steps=2, n_polish=10, progress=False)
    start = time.perf_counter()
    front = get_solver("reference", **opts).solve(big, seed=0)
    assert time.perf_counter() - start < 30
    small = get_solver("reference", **opts).solve(unit, seed=0)
    np.testing.assert_allclose(front.points, small.points * 1e8, rtol=1e-9)
    limited = get_solver("reference", **dict(opts, n_eps=50, time_limit=0.5)).solve(unit, seed=0)
    assert limited.info["seconds"] < 0.5 + 4 * 0.2 + 5  # the solves before the sweep and one in flight


def test_camo_refuses_bad_preferences_and_nan_weights(tmp_path):
    import torch

    from camo.checkpoint import CheckpointError, load_model, read_checkpoint, save_checkpoint
    from camo.inference import decode_instances
    from camo.solver import DEFAULT_CHECKPOINT

    model = load_model(DEFAULT_CHECKPOINT)
    inst = [uniform(5, 2, seed=0)]
    for prefs, message in (
        ([[0.5, np.nan]], "preference row 0: preference must be finite"),
        ([[0.5, 0.5], [-1.0, 2.0]], "preference row 1: preference entries must be non-negative"),
        ([[0.0, 0.0]], "must not be all zeros"),
    ):
        with pytest.raises(ValueError, match=message):
            decode_instances(model, inst, np.array(prefs))
    data = read_checkpoint(DEFAULT_CHECKPOINT)
    name = next(iter(data["model"]))
    data["model"][name] = torch.full_like(data["model"][name], float("nan"))
    save_checkpoint(tmp_path / "nan.pt", {k: v for k, v in data.items() if k != "format"})
    with pytest.raises(CheckpointError, match="holds NaN or inf"):
        load_model(tmp_path / "nan.pt")


def test_resume_falls_back_to_the_previous_checkpoint(tmp_path):
    from camo.config import CAMOConfig
    from camo.train import TrainConfig, train

    cfg = TrainConfig(
        epochs=3,
        instances_per_epoch=4,
        batch_size=4,
        n_min=5,
        n_max=6,
        agents_min=1,
        agents_max=2,
        val_instances=0,
        lr=1e-3,
    )
    tiny = CAMOConfig(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1)
    run = tmp_path / "run"
    train(run, cfg.__class__(**{**cfg.to_dict(), "schedule": (), "epochs": 2}), tiny, progress=False)
    assert (run / "last.prev.pt").is_file()
    (run / "last.pt").write_bytes((run / "last.pt").read_bytes()[:1000])  # a truncated checkpoint
    with pytest.warns(UserWarning, match="resuming from the previous checkpoint"):
        train(run, resume=True, progress=False, wall_overrides={"epochs": 3})


def test_a_checkpoint_of_the_other_model_is_refused():
    from camo.checkpoint import CheckpointError, load_model
    from camo.policy import CAMOPolicy, MOPARCOPolicy
    from camo.solver import DEFAULT_CHECKPOINT, MOPARCO_CHECKPOINT

    inst = momtsp_env.dataset("N20A2", num=1)[0]
    with pytest.raises(CheckpointError, match="holds a camo model, not a mo-parco one"):
        get_solver("mo-parco", checkpoint=str(DEFAULT_CHECKPOINT), n_preferences=3).solve(inst)
    with pytest.raises(CheckpointError, match="holds a mo-parco model, not a camo one"):
        get_solver("camo", checkpoint=str(MOPARCO_CHECKPOINT), n_preferences=3).solve(inst)
    with pytest.raises(CheckpointError, match="holds a mo-parco model"):
        get_solver("camo-ls", checkpoint=str(MOPARCO_CHECKPOINT), n_preferences=3).solve(inst)
    with pytest.raises(ValueError, match="CAMOPolicy plays a camo model, got a mo-parco one"):
        CAMOPolicy(load_model(MOPARCO_CHECKPOINT))
    with pytest.raises(ValueError, match="MOPARCOPolicy plays a mo-parco model, got a camo one"):
        MOPARCOPolicy(load_model(DEFAULT_CHECKPOINT))
    assert len(get_solver("mo-parco", n_preferences=3).solve(inst).points) >= 1


def test_a_save_killed_midway_leaves_no_temporary_file_for_ever(tmp_path):
    from momtsp_env.atomic import atomic_write

    target = tmp_path / "last.pt"
    script = (
        "import os, sys, time\nfrom momtsp_env.atomic import atomic_write\n"
        "def write(f):\n    f.write(b'x' * 1000); f.flush(); print('writing', flush=True); time.sleep(60)\n"
        f"atomic_write({str(target)!r}, write)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "writing"
        proc.kill()  # kill -9 in the middle of the save
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert len(list(tmp_path.glob(".last.pt.*.tmp"))) == 1 and not target.exists()
    other = tmp_path / f".last.pt.{os.getpid()}.live.tmp"  # a live writer's file stays
    other.write_bytes(b"")
    atomic_write(target, lambda f: f.write(b"ok"))
    assert target.read_bytes() == b"ok" and list(tmp_path.glob(".last.pt.*.tmp")) == [other]


def test_a_failed_save_by_file_name_leaves_the_old_file_and_no_temporary(tmp_path):
    from momtsp_env.atomic import atomic_save

    target = tmp_path / "routes.gif"
    target.write_bytes(b"old")

    def broken(tmp):
        assert tmp.suffix == ".gif" and tmp.parent == tmp_path  # the writer picks its format by the suffix
        tmp.write_bytes(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_save(target, broken)
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["routes.gif"]
    atomic_save(target, lambda tmp: tmp.write_bytes(b"new"))
    assert target.read_bytes() == b"new" and sorted(p.name for p in tmp_path.iterdir()) == ["routes.gif"]


def test_a_stored_front_with_tie_dominated_points_loads_as_its_front(tmp_path):
    """Entries stored before every front was filtered held tie-dominated points (1,118 of the committed
    cache's 88,299): they load without them, their routes with them, the HV unchanged."""
    from experiments.store import Entry, Store
    from momtsp_env import hypervolume

    points = np.array([[1.0, 5.0], [2.0, 3.0], [2.0, 3.0], [2.0, 4.0], [3.0, 1.0], [1.0, 5.0 + 1e-12]])
    routes = [f"r{i}" for i in range(len(points))]
    store = Store(tmp_path / "cache")
    store.add("nsga2__N20A2__abcdefabcdef", Entry("k", "N20A2#0", 0, 1.0, points, {"routes": routes, "speed": 1.0}), {})
    (entry,) = store.load("nsga2__N20A2__abcdefabcdef").values()
    assert entry.points.tolist() == [[1.0, 5.0], [2.0, 3.0], [3.0, 1.0]] and entry.info["routes"] == ["r0", "r1", "r4"]
    assert entry.info["speed"] == 1.0
    assert hypervolume(entry.points, (4.0, 6.0)) == hypervolume(points, (4.0, 6.0))


def test_a_site_too_large_for_memory_is_refused_before_anything_is_allocated(tmp_path):
    """Round five: a 100,000-target CSV died in an _ArrayMemoryError asking for 149 GiB."""
    from momtsp_env.instance import MAX_DIST_BYTES

    rows = int((MAX_DIST_BYTES // 8) ** 0.5) + 1  # one point over the limit
    with pytest.raises(ValueError, match=r"targets need a .* GiB distance matrix .*at most 16,383 targets"):
        Instance(np.random.default_rng(0).random((rows, 2)), 2)
    Instance(np.random.default_rng(0).random((300, 2)), 2)  # small ones are untouched
    site = tmp_path / "big.csv"
    site.write_text("x,y\n" + "".join(f"{i % 317},{i // 317}\n" for i in range(100_001)))
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "experiments.cli",
            "solve",
            "--method",
            "nsga2",
            "--instance",
            str(site),
            "--agents",
            "5",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert "100,000 targets need a 74.5 GiB distance matrix" in proc.stderr


def test_a_method_missing_its_extra_is_an_error_and_help_says_which_need_one(monkeypatch, capsys):
    import solvers.reference

    from experiments.cli import main

    def absent():
        raise ImportError("the 'reference' solver needs PyVRP: pip install 'momtsp[reference]' (or pip install pyvrp)")

    monkeypatch.setattr(solvers.reference, "_pyvrp", absent)
    with pytest.raises(SystemExit) as stop:
        main(
            ["solve", "--method", "reference", "--dataset", "N20A2", "--limit", "1", "--out", "/tmp/never-written.npz"]
        )
    assert stop.value.code == 2
    assert "error: the 'reference' solver needs PyVRP: pip install 'momtsp[reference]'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["solve", "--help"])
    assert "reference needs PyVRP (pip install 'momtsp[reference]')" in " ".join(capsys.readouterr().out.split())


def test_a_checkpoint_asking_for_a_huge_model_is_refused_without_building_it(tmp_path):
    from camo.checkpoint import CheckpointError, load_model, read_checkpoint, save_checkpoint

    data = {k: v for k, v in read_checkpoint("camo/checkpoints/camo.pt").items() if k != "format"}
    data["model_config"] = {**data["model_config"], "embed_dim": 1_000_000, "ff_hidden": 4_000_000}
    save_checkpoint(tmp_path / "huge.pt", data)
    start = time.perf_counter()
    with pytest.raises(CheckpointError, match=r"weight 'depot_embed.weight' has shape \(128, 2\), the model's config"):
        load_model(tmp_path / "huge.pt")
    assert time.perf_counter() - start < 5


@pytest.mark.parametrize(
    "flag,message",
    [
        (["--device", "cuda"], "device 'cuda': this torch build sees no CUDA device"),
        (["--device", "foo"], "device 'foo' is not a torch device: give cpu, cuda or cuda:N"),
        (["--threads", "0"], "--threads is the number of torch CPU threads: a positive integer, got 0"),
        (["--threads", "-1"], "--threads is the number of torch CPU threads: a positive integer, got -1"),
    ],
)
def test_train_flags_are_errors_not_tracebacks(tmp_path, capsys, flag, message):
    import torch

    from experiments.cli import main

    if flag[-1] == "cuda" and torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    argv = [
        "train",
        "--out",
        str(tmp_path / "run"),
        "--epochs",
        "1",
        "--instances-per-epoch",
        "8",
        "--val-instances",
        "0",
    ]
    with pytest.raises(SystemExit) as stop:
        main(argv + ["--batch-size", "8", *flag])
    assert stop.value.code == 2 and message in capsys.readouterr().err


def test_a_relative_tsplib_dataset_path_keeps_the_run_file_inside_momtsp_runs(tmp_path, monkeypatch):
    from experiments.cli import main

    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    points = "".join(f"{i} {x} {y}\n" for i, (x, y) in enumerate(np.random.default_rng(1).random((12, 2)) * 100, 1))
    (tmp_path / "t.tsp").write_text(
        f"NAME : t\nTYPE : TSP\nDIMENSION : 12\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n{points}EOF\n"
    )
    monkeypatch.chdir(work)
    assert main(["solve", "--method", "nsga2", "--dataset", "../../t.tsp-A2", "--set", "n_gen=3", "pop_size=10"]) == 0
    made = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*.npz"))
    assert made and all(p.parts[:3] == ("a", "b", "momtsp_runs") for p in made), made
    assert all(".." not in p.name for p in made), made
