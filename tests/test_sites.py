"""Your own depot and targets: CSV/JSON/TSPLIB files, their errors, exports that replay exactly."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments.export import export_front
from momtsp_env import examples, load_site, replay
from solvers import get_solver

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = examples.path("warehouse.csv")


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_with_ids_keeps_names_and_units(tmp_path):
    path = _write(tmp_path, "s.csv", "id,x,y\ndock,0,0\nA,100,0\nB,100,50\nC,0,50\n")
    site = load_site(path, 2)
    assert site.names == ("dock", "A", "B", "C") and site.scale == 100.0
    assert site.instance.coords.min() == 0.0 and site.instance.coords.max() == 1.0
    np.testing.assert_allclose(site.to_user(site.instance.dist[0, 2]), np.hypot(100, 50))


def test_csv_without_ids_json_and_tsplib(tmp_path):
    plain = load_site(_write(tmp_path, "p.csv", "x,y\n1,1\n3,1\n3,4\n"), 1)
    assert plain.names == ("depot", "1", "2")
    doc = {"depot": [0, 0], "targets": [[10, 0], [0, 20]], "names": ["north", "east"], "depot_name": "base"}
    js = load_site(_write(tmp_path, "s.json", json.dumps(doc)), 2)
    assert js.names == ("base", "north", "east") and js.scale == 20.0
    assert load_site(_write(tmp_path, "t.json", json.dumps({"depot": [0, 0], "targets": [[1, 1]]})), 1).names == (
        "depot",
        "1",
    )
    tsp = _write(
        tmp_path,
        "tiny.tsp",
        "NAME: tiny\nTYPE: TSP\nDIMENSION: 4\nEDGE_WEIGHT_TYPE: EUC_2D\n"
        "NODE_COORD_SECTION\n1 0 0\n2 30 0\n3 30 40\n4 0 40\nEOF\n",
    )
    site = load_site(tsp, 2)
    assert site.names == ("1", "2", "3", "4") and site.instance.n == 3
    np.testing.assert_allclose(site.to_user(site.instance.dist[0, 2]), 50.0)


@pytest.mark.parametrize(
    "name,text,message",
    [
        ("a.csv", "", "is empty"),
        ("b.csv", "x,y\n", "has no depot"),
        ("c.csv", "x,y\n0,0\n", "has a depot but no target"),
        ("d.csv", "x,y\n0,0\n1,abc\n", "line 3: y must be a number, got 'abc'"),
        ("e.csv", "x,y\n0,0\nnan,1\n", "line 3: x must be finite"),
        ("f.csv", "id,x,y\nd,0,0\nA,1,1\nA,2,2\n", "the id 'A' is used twice"),
        ("g.csv", "a,b\n0,0\n", "line 1: the header must name columns x and y"),
        ("h.json", '{"targets": [[1, 1]]}', 'has no "depot"'),
        ("i.json", '{"depot": [0, 0], "targets": []}', '"targets": must be a list of at least one'),
        ("j.json", '{"depot": [0, 0], "targets": [[1, "x"]]}', '"targets"[0]: y must be a number'),
        (
            "k.json",
            '{"depot": [0, 0], "targets": [[1, 1]], "names": ["a", "b"]}',
            '"names": must give one name per target',
        ),
        ("l.json", '{"depot": [0, 0], ', "line 1: is not valid JSON"),
        ("m.txt", "x,y\n0,0\n1,1\n", "instance files are .csv, .json or .tsp"),
        (
            "n.json",
            '{"depot": [0, 0], "targets": [[1, 1]], "names": [null]}',
            '"names"[0]: an id must be a non-empty string or a whole number, got None',
        ),
        ("o.json", '{"depot": [0, 0], "targets": [[1, 1]], "names": [""]}', '"names"[0]: an id must not be empty'),
        (
            "p.json",
            '{"depot": [0, 0], "targets": [[1, 1]], "names": [{"a": 1}]}',
            "an id must be a non-empty string or a whole number",
        ),
        ("q.csv", "id,x,y\nd,0,0\n ,1,1\n", "line 3: an id must not be empty"),
        ("r.json", '{"depot": [0, 0], "targets": [[1, true]]}', '"targets"[0]: y must be a number, got True'),
    ],
)
def test_bad_files_name_the_file_the_line_and_the_rule(tmp_path, name, text, message):
    path = _write(tmp_path, name, text)
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")) as info:
        load_site(path, 2)
    assert str(path) in str(info.value)


def test_agent_count_below_one(tmp_path):
    path = _write(tmp_path, "s.csv", "x,y\n0,0\n1,1\n")
    with pytest.raises(ValueError, match="agent count .--agents. must be >= 1, got 0"):
        load_site(path, 0)


def test_export_round_trip_replays_to_the_exported_objectives(tmp_path):
    site = load_site(EXAMPLE, 3)
    front = get_solver("nsga2", n_gen=60, pop_size=40, progress=False).solve(site.instance, seed=0)
    files = export_front(front, site, tmp_path / "plan", preference=(0.5, 0.5))
    assert {p.name for p in files} == {"front.csv", "routes.json", "front.png", "front.html", "pick.json"}
    with open(tmp_path / "plan" / "front.csv") as f:
        rows = list(csv.DictReader(f))
    plan = json.loads((tmp_path / "plan" / "routes.json").read_text())
    index = {name: i for i, name in enumerate(site.names)}
    assert len(rows) == len(plan["solutions"]) == len(front)
    for row, solution in zip(rows, plan["solutions"]):
        routes = []
        for agent in solution["agents"]:
            stops = agent["stops"]
            assert stops[0] == stops[-1] == "dock"
            routes.append([index[s] for s in stops[1:-1]])
            assert agent["length"] == pytest.approx(site.user_lengths([routes[-1]])[0])
        f1, f2 = site.to_user(replay(site.instance, routes))  # played through the env, back in metres
        assert f1 == pytest.approx(float(row["f1"]), rel=1e-9) and f2 == pytest.approx(float(row["f2"]), rel=1e-9)
        assert f1 == pytest.approx(solution["f1"]) and f2 == pytest.approx(solution["f2"])
    pick = json.loads((tmp_path / "plan" / "pick.json").read_text())
    assert pick["solution"] == front.pick((0.5, 0.5)) and pick["preference"] == [0.5, 0.5]
    assert front.pick((1, 0)) == int(np.argmin(front.points[:, 0])) and front.pick((0, 1)) == int(
        np.argmin(front.points[:, 1])
    )


def test_solve_cli_on_a_site(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "experiments.cli",
            "solve",
            "--method",
            "nsga2",
            "--instance",
            str(EXAMPLE),
            "--agents",
            "3",
            "--set",
            "n_gen=30",
            "pop_size=20",
            "--export",
            str(tmp_path / "plan"),
            "--preference",
            "0.3,0.7",
            "--out",
            str(tmp_path / "r.npz"),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "reference point" in proc.stdout and "the paper's rule" in proc.stdout and "picks solution" in proc.stdout
    assert (tmp_path / "plan" / "pick.json").is_file()
    bad = subprocess.run(
        [sys.executable, "-m", "experiments.cli", "solve", "--method", "nsga2", "--instance", str(EXAMPLE)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and "--instance needs --agents" in bad.stderr


def test_a_rerun_never_returns_the_front_of_a_changed_site(tmp_path, monkeypatch, capsys):
    from experiments.cli import main

    monkeypatch.chdir(tmp_path)  # the default run folder momtsp_runs/ lands here
    site = tmp_path / "site.csv"
    site.write_text("x,y,id\n0,0,depot\n4,1,a\n2,5,b\n6,6,c\n1,3,d\n")
    common = ["solve", "--method", "nsga2", "--instance", str(site), "--set", "n_gen=10", "pop_size=10"]

    def totals(*extra) -> list[float]:
        assert main([*common, *extra]) == 0
        rows = capsys.readouterr().out.split("f2 makespan")[1].strip().splitlines()
        return [float(line.split()[1]) for line in rows if line.split() and line.split()[0].isdigit()]

    first = totals("--agents", "2")
    site.write_text("x,y,id\n0,0,depot\n4,1,a\n2,5,b\n9,9,c\n1,3,d\n")  # point c moved
    moved = totals("--agents", "2")
    assert moved != first and max(moved) > max(first)  # solved again, not the old front
    assert totals("--agents", "1") != moved  # another agent count: another run
    assert len(list((tmp_path / "momtsp_runs").glob("nsga2_site_*.npz"))) == 3
    out = str(tmp_path / "run.npz")
    assert totals("--agents", "2", "--out", out) == moved
    site.write_text("x,y,id\n0,0,depot\n4,1,a\n2,5,b\n6,6,c\n1,3,d\n")
    with pytest.raises(SystemExit):  # an explicit --out holding another site of that name: refused
        main([*common, "--agents", "2", "--out", out])
    assert "holds a front of another 'site'" in capsys.readouterr().err


@pytest.mark.parametrize(
    "name,text,message",
    [
        ("huge.csv", "x,y\n0,0\n1e300,1e300\n-1e300,5\n", "coords are too large"),
        ("huge.json", '{"depot": [0, 0], "targets": [[1e300, 1e300], [-1e300, 0]]}', "coords are too large"),
        (
            "digits.json",
            '{"depot": [0, 0], "targets": [[1' + "0" * 400 + ", 1]]}",
            "x must be finite, got an integer of 401 digits",
        ),
    ],
)
def test_sites_whose_numbers_overflow_are_refused(tmp_path, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as err:
        load_site(path, 2)
    assert str(path) in str(err.value)


def test_a_site_that_is_not_utf8_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes("x,y,id\n0,0,dépôt\n1,1,a\n".encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin.csv, byte \d+: is not UTF-8 text"):
        load_site(path, 1)


def test_late_export_errors_come_before_solving_and_an_export_is_whole_or_absent(tmp_path, monkeypatch):
    import experiments.export as export
    from momtsp_env import normalize_preference

    assert normalize_preference([1e308, 1e308]).tolist() == [0.5, 0.5]  # no overflow to inf
    afile = tmp_path / "afile"
    afile.write_text("")
    for cmd, message in (
        (
            ["solve", "--method", "nsga2", "--instance", str(EXAMPLE), "--agents", "2", "--export", str(afile / "sub")],
            f"--export {afile / 'sub'}: {afile} is a file, not a folder",
        ),
        (
            ["reproduce", "table1", "--limit", "1", "--methods", "NSGA-II", "--out", str(afile)],
            f"--out {afile}: {afile} is a file",
        ),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "experiments.cli", *cmd], cwd=ROOT, capture_output=True, text=True, timeout=120
        )
        assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    site = load_site(EXAMPLE, 2)
    front = get_solver("nsga2", n_gen=5, pop_size=10).solve(site.instance, seed=0)

    def broken(*args):
        raise RuntimeError("the figure failed")

    monkeypatch.setattr(export, "_figure_png", broken)
    with pytest.raises(RuntimeError, match="the figure failed"):
        export_front(front, site, tmp_path / "plan", preference=(0.5, 0.5))
    assert not (tmp_path / "plan").exists() or not any((tmp_path / "plan").iterdir())  # nothing half-exported


def test_the_printed_hv_does_not_depend_on_the_files_units(tmp_path, monkeypatch, capsys):
    """Round five: the same 16 points gave HV 0.064 in metres, 0.077 in mm, 0.499 in km and 0.999 in um, as
    the reference point was rounded up to a whole file unit. Now the rule runs on the unit-square scale."""
    from experiments.cli import main

    monkeypatch.chdir(tmp_path)
    rng = np.random.default_rng(4)
    points = rng.random((16, 2)) * 40.0  # metres
    hvs = {}
    for unit, factor in (("m", 1.0), ("mm", 1e3), ("km", 1e-3), ("um", 1e6)):
        site = tmp_path / f"site_{unit}.csv"
        site.write_text("x,y\n" + "".join(f"{float(x * factor)!r},{float(y * factor)!r}\n" for x, y in points))
        argv = [
            "solve",
            "--method",
            "nsga2",
            "--instance",
            str(site),
            "--agents",
            "2",
            "--set",
            "n_gen=10",
            "pop_size=10",
        ]
        assert main(argv) == 0
        out = capsys.readouterr().out
        assert "the same HV in any unit" in out
        hvs[unit] = float(out.split("HV ")[1].split()[0])
    assert len(set(hvs.values())) == 1, hvs


def test_agents_beyond_one_per_target_are_capped_and_said(tmp_path, monkeypatch, capsys):
    """Round five: 10,000 agents on 3 targets ran 397 s (10 agents: 0.01 s). Robots beyond one per target
    cannot shorten a tour, so the team is capped at the target count, with the same front, and it says so."""
    import time

    from experiments.cli import main

    monkeypatch.chdir(tmp_path)
    site = tmp_path / "site.csv"
    site.write_text("x,y\n0,0\n4,1\n2,5\n6,6\n")
    common = ["solve", "--method", "nsga2", "--instance", str(site), "--set", "n_gen=10", "pop_size=10"]
    assert main([*common, "--agents", "3"]) == 0
    three = capsys.readouterr().out.split("f2 makespan")[1]
    start = time.perf_counter()
    assert main([*common, "--agents", "10000", "--export", str(tmp_path / "plan")]) == 0
    assert time.perf_counter() - start < 60
    captured = capsys.readouterr()
    assert "--agents 10000 on 3 targets" in captured.err and "the other 9997 stay at the dock" in captured.err
    assert captured.out.split("f2 makespan")[1].split("HV")[0] == three.split("HV")[0]
    routes = json.loads((tmp_path / "plan" / "routes.json").read_text())
    assert routes["n_agents"] == 3 and all(len(s["agents"]) == 3 for s in routes["solutions"])
