import json

import numpy as np
import pytest

from experiments.cli import main
from experiments.run_files import load_run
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
        main(
            ["solve", "--method", "nsga2", "--dataset", "N20A2", "--limit", "3", "--set", "n_gen=6", "--out", str(out)]
        )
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
        args = [
            "solve",
            "--method",
            "camo",
            "--dataset",
            "N20A2",
            "--limit",
            "1",
            "--out",
            str(tmp_path / "run.npz"),
            "--set",
            f"checkpoint={ckpt}",
            "starts=1",
            "n_preferences=5",
        ]
        if seed == 0:
            assert main(args) == 0
            assert len(load_run(tmp_path / "run.npz").meta["checkpoint_sha256"]) == 64
        else:
            with pytest.raises(SystemExit):
                main(args)
            assert "holds a run with other settings" in capsys.readouterr().err


def test_solve_and_reproduce_share_one_store(tmp_path, capsys):
    from experiments.commands.reproduce import solve_plan
    from experiments.execute import LocalBackend
    from experiments.artefacts import get_artefact
    from experiments.harness.plan import build_plan
    from experiments.store import Store

    plan = build_plan(
        get_artefact("table1"),
        out=tmp_path,
        limit=1,
        methods=["NSGA-II"],
        set_names=["N20A2"],
        overrides=["n_gen=5", "pop_size=20"],
    )
    solve_plan(plan, LocalBackend(1), progress=False)
    (made,) = Store(tmp_path / "cache").load(plan.cells[0].shard).values()
    assert "routes" not in made.info  # reproduce keeps no routes
    args = [
        "solve",
        "--method",
        "nsga2",
        "--dataset",
        "N20A2",
        "--limit",
        "1",
        "--set",
        "n_gen=5",
        "pop_size=20",
        "--store",
        str(tmp_path / "cache"),
    ]
    assert main(args + ["--out", str(tmp_path / "a.npz")]) == 0  # the same key: solved again for its routes
    (entry,) = Store(tmp_path / "cache").shards()
    held = Store(tmp_path / "cache").load(str(entry))
    assert (
        list(held) == [made.key]
        and np.array_equal(held[made.key].points, made.points)
        and held[made.key].info["routes"]
    )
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
        main(
            base + ["n_gen=4", "--out", str(files[0] if load_run(files[0]).meta["config"]["n_gen"] == 3 else files[1])]
        )
    assert "holds a run with other settings" in capsys.readouterr().err


def _imports_after(code: str) -> set[str]:
    """The modules a fresh interpreter holds after ``code`` (run from the repository root)."""
    import subprocess
    import sys
    from pathlib import Path

    probe = code + "\nimport sys, json\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run(
        [sys.executable, "-c", probe],
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parent.parent,
    )
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


_HELP = "from experiments.cli import main\ntry:\n    main({argv!r})\nexcept SystemExit:\n    pass"


def test_help_imports_no_command_no_artefact_and_no_torch():
    top = _imports_after(_HELP.format(argv=["--help"]))
    assert not [m for m in top if m.startswith(("experiments.commands.", "experiments.artefacts"))]
    assert "torch" not in top
    solve = _imports_after(_HELP.format(argv=["solve", "--help"]))
    assert "experiments.commands.solve" in solve and "experiments.commands.train" not in solve
    assert "torch" not in solve
    reproduce = _imports_after(_HELP.format(argv=["reproduce", "--help"]))
    assert "experiments.artefacts" in reproduce
    assert not [m for m in reproduce if m.startswith("experiments.artefacts.")]  # the registry, no artefact module
    assert not {"torch", "numba", "experiments.harness.plan"} & reproduce


def test_the_version_comes_from_one_file_and_the_cli_reports_it_without_importing_the_package(capsys):
    import configparser
    from pathlib import Path

    import momtsp_env
    from experiments.cli import main, version

    file = Path(momtsp_env.__file__).with_name("VERSION")
    assert momtsp_env.__version__ == version() == file.read_text().strip()
    assert momtsp_env.__version__.count(".") == 2 and all(p.isdigit() for p in momtsp_env.__version__.split("."))
    cfg = configparser.ConfigParser()
    cfg.read(Path(__file__).resolve().parent.parent / "setup.cfg")
    assert cfg["metadata"]["version"] == "file: momtsp_env/VERSION"
    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"momtsp {momtsp_env.__version__}"
    assert "momtsp_env" not in _imports_after(_HELP.format(argv=["--version"]))


def test_an_nsga2_solve_imports_no_torch(tmp_path):
    argv = [
        "solve",
        "--method",
        "nsga2",
        "--dataset",
        "N20A2",
        "--limit",
        "1",
        "--set",
        "n_gen=3",
        "--workers",
        "1",
        "--out",
        str(tmp_path / "run.json"),
        "--store",
        str(tmp_path / "store"),
    ]
    modules = _imports_after(f"from experiments.cli import main\nmain({argv!r})")
    assert "solvers.moea" in modules and "torch" not in modules
    assert load_run(tmp_path / "run.json")  # it solved


def test_the_registry_names_each_artefact_by_its_module():
    from experiments.artefacts import NAMES, get_artefact

    for name in NAMES:
        assert get_artefact(name).name == name
    with pytest.raises(ValueError, match="no artefact 'table9'"):
        get_artefact("table9")


def test_reproduce_reads_the_store_it_is_given_and_says_when_it_finds_none(tmp_path, capsys):
    args = ["table1", "--methods", "NSGA-II", "--sets", "N20A2", "--limit", "1", "--set", "n_gen=3", "--workers", "1"]
    assert main(["reproduce", *args, "--out", str(tmp_path / "a")]) == 0
    capsys.readouterr()
    # elsewhere, without the store: every row 'not run', said, and a failing exit
    assert main(["reproduce", *args, "--cached-only", "--out", str(tmp_path / "b")]) == 1
    err = capsys.readouterr().err
    assert "table1 NSGA-II on N20A2" in err and "found no cached solve at all" in err
    # elsewhere with --store: the same table as where it was solved
    assert (
        main(
            [
                "reproduce",
                *args,
                "--cached-only",
                "--out",
                str(tmp_path / "b"),
                "--store",
                str(tmp_path / "a" / "cache"),
            ]
        )
        == 0
    )
    row = lambda folder: [
        line for line in (folder / "table1.md").read_text().splitlines() if line.startswith("| NSGA-II |")
    ]
    assert row(tmp_path / "b") == row(tmp_path / "a") and "not run" not in row(tmp_path / "b")[0]


def test_a_planned_row_with_no_solve_is_named_under_the_tables_not_printed_as_one(tmp_path, capsys):
    args = ["table1", "--sets", "N20A2", "--limit", "1", "--set", "n_gen=3", "--workers", "1", "--out", str(tmp_path)]
    assert main(["reproduce", *args, "--methods", "NSGA-II"]) == 0
    assert main(["reproduce", *args, "--methods", "NSGA-II", "NSGA-III", "--cached-only"]) == 0
    assert "table1 NSGA-III on N20A2" in capsys.readouterr().err
    text = (tmp_path / "table1.md").read_text()
    rows = {line.split("|")[1].strip() for line in text.splitlines() if line.startswith("| NSGA")}
    assert rows == {"NSGA-II"} and "not run" not in text
    assert "Planned, not measured yet" in text and "on N20A2: `NSGA-III`." in text


def test_export_instances_hands_out_our_instances_to_the_bit(tmp_path):
    import json

    import numpy as np

    from momtsp_env import Instance, dataset, load_dataset
    from experiments.store import instance_fingerprint

    ours = dataset("N50A3", 4)
    assert main(["export-instances", "N50A3", "--limit", "4", "--out", str(tmp_path / "i.json")]) == 0
    data = json.loads((tmp_path / "i.json").read_text())
    assert (data["set"], data["n"], data["n_agents"], len(data["instances"])) == ("N50A3", 50, 3, 4)
    for item, inst in zip(data["instances"], ours):
        back = Instance(np.array(item["coords"]), data["n_agents"])
        assert item["name"] == inst.name and item["sha256"] == instance_fingerprint(inst) == instance_fingerprint(back)
    npz = tmp_path / "i.npz"
    assert main(["export-instances", "N50A3", "--limit", "4", "--format", "npz", "--out", str(npz)]) == 0
    loaded = load_dataset(npz)
    assert (
        [instance_fingerprint(i) for i in loaded]
        == np.load(npz)["sha256"].tolist()
        == [instance_fingerprint(i) for i in ours]
    )


SUBMITTER = """
import json, sys
import numpy as np  # the submitter's own code: numpy and json only, nothing of momtsp's
given = json.load(open(sys.argv[1]))
out = {"method": "their-split", "instances": []}
for k, inst in enumerate(given["instances"]):
    xy = np.array(inst["coords"])
    order = list(np.argsort(np.arctan2(xy[1:, 1] - xy[0, 1], xy[1:, 0] - xy[0, 0])) + 1)
    solutions = []
    for cut in range(3, len(order) - 2, 3):
        routes = [[int(v) for v in order[:cut]], [int(v) for v in order[cut:]]]
        def length(route):
            stops = [0] + route + [0]
            return float(sum(np.hypot(*(xy[a] - xy[b])) for a, b in zip(stops, stops[1:])))
        lengths = [length(r) for r in routes]
        solutions.append({"routes": routes, "objectives": [sum(lengths), max(lengths)]})
    if k == 0:
        solutions[0]["routes"][1] = solutions[0]["routes"][1][1:]          # a target left out: infeasible
        solutions[1]["objectives"] = [solutions[1]["objectives"][0] * 1.01, solutions[1]["objectives"][1]]
    out["instances"].append({"set": given["set"], "name": inst["name"], "sha256": inst["sha256"],
                             "seconds": 0.01, "solutions": solutions})
out["instances"].append({"set": given["set"], "name": "N20A2#9999", "solutions": []})
json.dump(out, open(sys.argv[2], "w"))
"""


def test_score_verifies_fronts_made_anywhere_and_compare_takes_them(tmp_path, capsys):
    import subprocess
    import sys

    from experiments.run_files import load_run

    assert main(["export-instances", "N20A2", "--limit", "6", "--out", str(tmp_path / "given.json")]) == 0
    (tmp_path / "submitter.py").write_text(SUBMITTER)
    made = subprocess.run([sys.executable, "submitter.py", "given.json", "mine.json"], cwd=tmp_path)
    assert made.returncode == 0
    capsys.readouterr()
    assert main(["score", str(tmp_path / "mine.json"), "--out", str(tmp_path / "mine.npz")]) == 1
    said = capsys.readouterr().out
    assert "refused: instances[0] (N20A2#0), solutions[0]:" in said  # the infeasible routes, with their place
    assert "differs: instances[0] (N20A2#0), solutions[1]: claimed" in said  # the wrong claim, named
    assert "refused: instances[6]: 'N20A2#9999' is not an instance of N20A2" in said
    run = load_run(tmp_path / "mine.npz")
    assert run.names == [f"N20A2#{k}" for k in range(6)] and run.meta["method"] == "their-split"
    assert "reported" in run.meta["seconds"]
    argv = ["solve", "--method", "nsga2", "--dataset", "N20A2", "--limit", "6", "--set", "n_gen=20"]
    assert main(argv + ["--out", str(tmp_path / "ns.npz"), "--store", str(tmp_path / "st")]) == 0
    out = tmp_path / "cmp"
    runs = [str(tmp_path / "mine.npz"), str(tmp_path / "ns.npz")]
    assert main(["compare", "--runs", *runs, "--out", str(out)]) == 0
    assert "| their-split |" in (out / "compare.md").read_text()
