"""``momtsp reproduce``: plans, the cache, kill-and-resume, two drivers, Ray against local, bad input."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experiments.artefacts import get_artefact
from experiments.execute import LocalBackend
from experiments.store import Store
from experiments.artefacts.anytime import ahead, first_crossing
from experiments.commands.reproduce import solve_plan
from experiments.harness.estimate import describe, todo
from experiments.harness.plan import build_plan
from experiments.harness.report import write_artefact
from experiments.harness.scores import paper_numbers

ROOT = Path(__file__).resolve().parent.parent
QUICK = ["--limit", "4", "--methods", "NSGA-II", "MOGLS", "--set", "n_gen=120", "pop_size=30", "n_iter=600"]


def _cli(out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "experiments.cli",
        "reproduce",
        "table1",
        "--out",
        str(out),
        "--workers",
        "1",
        *QUICK,
        *extra,
    ]


def _hv_columns(path: Path) -> list[tuple]:
    with open(path) as f:
        return [(r["method"], r["set"], r["hv"], r["instances"], r["gap_to_best"]) for r in csv.DictReader(f)]


def _entries(out: Path) -> dict:
    cache = Store(out / "cache")
    return {k: e.points for p in cache.root.glob("*.npz") for k, e in cache.load(p.stem).items()}


def test_paper_numbers_are_transcribed():
    paper = paper_numbers()
    assert paper[("table1", "camo-ia", "N100A4", "hv")] == 0.628
    assert paper[("table1", "moead", "N20A2", "time_s")] == pytest.approx(32.92 * 60)
    assert paper[("table2", "mogls", "N200A6", "time_s")] == pytest.approx(81.76 * 3600)
    assert paper[("table3", "camo", "kroB200-A20", "obj_sum")] == 10.99
    assert paper[("table4", "camo-n100a4", "N100A4", "hv")] == 0.6263
    assert len([k for k in paper if k[0] == "table1" and k[3] == "hv"]) == 7 * 3


def test_plan_marks_what_cannot_run_and_estimates(tmp_path):
    plan = build_plan(get_artefact("table1"), out=tmp_path, limit=2)
    status = {(c.method.label, c.set_name): c.status for c in plan.cells}
    from experiments.harness.spec import Artefact, Method

    fake = Artefact("x", "x", ("N20A2",), (Method("nope", "no-such-solver"),))
    assert "not registered" in build_plan(fake, out=tmp_path).cells[0].status
    assert status[("NSGA-II", "N20A2")] is None and ("exact", "N50A3") not in status
    if not (ROOT / "camo" / "checkpoints" / "mo-parco.pt").exists():
        assert "missing checkpoint" in (status[("MO-PARCO", "N20A2")] or "")
    text = describe(plan, 2)
    assert "estimated remaining" in text and "MO-PARCO" in text
    ablation = build_plan(get_artefact("ablation"), out=tmp_path)
    for cell in ablation.cells:
        if cell.status:
            assert (
                "missing camo/checkpoints/variants/" in cell.status
                and "momtsp train" in cell.status
                or "README" in cell.status
            )


def test_estimate_of_a_time_limited_run_is_capped_by_its_limit(tmp_path):
    """A run under ``time_limit`` is estimated at about its limit, not at the full budget's measured rate;
    one whose warm start takes longer than the limit at about the warm start's time."""
    from experiments.harness.spec import Artefact, Method

    plan = build_plan(
        get_artefact("table1"), out=tmp_path, limit=1, methods=["NSGA-II"], set_names=["N20A2"], overrides=["n_gen=400"]
    )
    solve_plan(plan, LocalBackend(1), progress=False)
    full = todo(
        build_plan(
            get_artefact("table1"),
            out=tmp_path,
            limit=2,
            methods=["NSGA-II"],
            set_names=["N20A2"],
            overrides=["n_gen=400"],
        )
    )[0][1]
    limited = Artefact(
        "x",
        "x",
        ("N20A2",),
        (Method("fast", "nsga2", {"time_limit": 0.01}), Method("warm", "nsga2", {"time_limit": 0.01, "init": "exact"})),
    )
    plan = build_plan(limited, out=tmp_path, limit=1)
    label = {cell.shard: cell.method.label for cell in plan.cells}
    rates = {label[task.shard]: rate for task, rate in todo(plan)}
    fast, warm = rates["fast"], rates["warm"]
    assert full > 0.05 and fast == pytest.approx(0.011)
    assert warm == pytest.approx(min(full, 1.1 * 0.9))  # exact has no measurement here: its built-in rate


def test_estimate_scales_a_config_measured_on_other_sets_by_its_power_law_in_n(tmp_path):
    """A config timed at n = 20 (1 s) and n = 100 (25 s) is estimated at n = 50 on the fitted power law
    (n squared: 6.25 s), not at the built-in or another config's rate."""
    from experiments.store import Entry

    plan = build_plan(get_artefact("table1"), out=tmp_path, limit=1, methods=["NSGA-II"], overrides=["n_gen=5"])
    cells = {cell.set_name: cell for cell in plan.cells}
    for set_name, seconds in (("N20A2", 1.0), ("N100A4", 25.0)):
        cell = cells[set_name]
        entry = Entry(cell.keys[0], cell.instances[0].name, 0, seconds, np.zeros((1, 2)))
        plan.cache.add(cell.shard, entry, cell.meta)
    ((task, rate),) = todo(plan)
    assert task.shard == cells["N50A3"].shard and rate == pytest.approx(6.25)


def test_estimate_of_a_scaled_budget_follows_its_own_rows_above_100_targets(tmp_path):
    """The MOEAs' "scaled" default is keyed per n above 100 targets (its local search deepens with n): timed at
    N200A4 (10 s) and N500A10 (62.5 s), it is estimated at N1000A20 on their power law (n squared: 250 s), not at
    the paper budget's rate there (5 s)."""
    from experiments.store import Entry

    plan = build_plan(
        get_artefact("scaling"), out=tmp_path, limit=1, methods=["NSGA-II"], set_names=["N200A4", "N500A10", "N1000A20"]
    )
    cells = {cell.set_name: cell for cell in plan.cells}
    assert len({cell.shard.split("__")[-1] for cell in cells.values()}) == 3  # one key per n
    for set_name, seconds in (("N200A4", 10.0), ("N500A10", 62.5)):
        cell = cells[set_name]
        plan.cache.add(cell.shard, Entry(cell.keys[0], cell.instances[0].name, 0, seconds, np.zeros((1, 2))), cell.meta)
    paper = build_plan(
        get_artefact("scaling"),
        out=tmp_path,
        limit=1,
        methods=["NSGA-II"],
        set_names=["N1000A20"],
        overrides=["budget=paper"],
    ).cells[0]
    plan.cache.add(paper.shard, Entry(paper.keys[0], paper.instances[0].name, 0, 5.0, np.zeros((1, 2))), paper.meta)
    ((task, rate),) = todo(plan)
    assert task.shard == cells["N1000A20"].shard and rate == pytest.approx(250.0)


def test_tables_name_the_cpu_each_row_was_timed_on(tmp_path):
    """A row whose solves ran on two CPU models says so (letters named under the tables) and gives
    its seconds per CPU; the CSV and JSON carry the counts by model."""
    from experiments.store import Entry

    plan = build_plan(get_artefact("table1"), out=tmp_path, limit=3, methods=["NSGA-II"], set_names=["N20A2"])
    (cell,) = plan.cells
    for i, (cpu, seconds) in enumerate((("Alpha CPU", 1.0), ("Beta CPU", 3.0), ("Beta CPU", 5.0))):
        entry = Entry(cell.keys[i], cell.instances[i].name, i, seconds, np.array([[5.0, 3.0]]), {"cpu": cpu})
        plan.cache.add(cell.shard, entry, cell.meta)
    write_artefact(plan)
    md = (tmp_path / "table1.md").read_text()
    assert "| 3/3 | A 1 + B 2 |" in md and "A = Alpha CPU; B = Beta CPU" in md
    assert "| NSGA-II | N20A2 | A 1.00 (1), B 4.00 (2) |" in md
    (row,) = csv.DictReader(open(tmp_path / "table1.csv"))
    assert row["cpu"] == "Alpha CPU: 1; Beta CPU: 2"
    data = json.loads((tmp_path / "table1.json").read_text())
    assert data["rows"][0]["time_per_instance_s_by_cpu"] == {"Alpha CPU": 1.0, "Beta CPU": 4.0}


def test_estimate_prefers_timings_of_this_cpu(tmp_path):
    """Where the cache holds a config's solves on this machine's CPU model, the estimate is theirs alone;
    solves on other CPUs count only where there are none of this one."""
    from experiments.provenance import cpu_model
    from experiments.store import Entry

    plan = build_plan(
        get_artefact("table1"), out=tmp_path, limit=4, methods=["NSGA-II"], set_names=["N20A2"], overrides=["n_gen=5"]
    )
    (cell,) = plan.cells
    for i, (cpu, seconds) in enumerate((("Other CPU", 10.0), ("Other CPU", 20.0))):
        plan.cache.add(
            cell.shard,
            Entry(cell.keys[i], cell.instances[i].name, i, seconds, np.zeros((1, 2)), {"cpu": cpu}),
            cell.meta,
        )
    assert [rate for _, rate in todo(plan)] == [15.0, 15.0]
    plan.cache.add(
        cell.shard,
        Entry(cell.keys[2], cell.instances[2].name, 2, 3.0, np.zeros((1, 2)), {"cpu": cpu_model()}),
        cell.meta,
    )
    assert [rate for _, rate in todo(plan)] == [3.0]


def test_cached_entries_are_not_solved_again(tmp_path):
    plan = build_plan(
        get_artefact("table1"), out=tmp_path, limit=2, methods=["NSGA-II", "exact"], overrides=["n_gen=15"]
    )
    assert len(todo(plan)) == 2 * 3 + 2  # NSGA-II on three sets, exact on N20A2 only
    solve_plan(plan, LocalBackend(1), progress=False)
    assert todo(plan) == []
    files = write_artefact(plan)
    assert {p.suffix for p in files} == {".md", ".csv", ".tex", ".json", ".png"}  # png: the paper beside ours
    assert tmp_path / "table1_paper.png" in files
    data = json.loads((tmp_path / "table1.json").read_text())
    first = data["instances"][0]
    assert first["config"]["n_gen"] == 15 and "git_commit" in first and data["environment"]["packages"]["numpy"]
    tex = (tmp_path / "table1.tex").read_text()
    assert r"\toprule" in tex and r"\bottomrule" in tex and "The paper" in tex
    # the exact front is the best-known front at N20A2: its own gap is 0
    rows = {(r["method"], r["set"]): r for r in data["rows"]}
    assert rows[("exact", "N20A2")]["gap_to_best"] == 0.0 and rows[("NSGA-II", "N20A2")]["gap_to_best"] >= 0


def test_killed_run_resumes_to_the_same_tables(tmp_path):
    clean, killed = tmp_path / "clean", tmp_path / "killed"
    subprocess.run(_cli(clean), check=True, cwd=ROOT, capture_output=True)
    proc = subprocess.Popen(
        _cli(killed), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.time() + 120
    while time.time() < deadline and len(_entries(killed)) < 3:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its worker processes, as a kill -9 of the run
    proc.wait()
    partial = len(_entries(killed))
    assert 1 <= partial < 4 * 3 * 2, partial  # cut off in the middle
    subprocess.run(_cli(killed), check=True, cwd=ROOT, capture_output=True)
    assert _hv_columns(killed / "table1.csv") == _hv_columns(clean / "table1.csv")
    a, b = _entries(clean), _entries(killed)
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_terminated_run_says_how_to_resume(tmp_path):
    """SIGTERM ends a run with exit status 143 and a one-line message, not a traceback; what finished is cached."""
    proc = subprocess.Popen(_cli(tmp_path), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and not _entries(tmp_path):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err.decode()[-2000:]
    assert "SIGTERM" in err.decode() and "resumes" in err.decode() and "Traceback" not in err.decode()
    assert _entries(tmp_path)


def test_two_drivers_on_one_cache_lose_nothing(tmp_path):
    out = tmp_path / "shared"
    procs = [subprocess.Popen(_cli(out), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for _ in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err.decode()[-2000:]
    assert len(_entries(out)) == 4 * 3 * 2


def test_ray_backend_gives_the_local_results(tmp_path):
    pytest.importorskip("ray", reason='Ray is an optional extra: pip install -e ".[distributed]"')
    from experiments.execute import RayBackend

    args = dict(limit=1, methods=["NSGA-II", "exact"], overrides=["n_gen=15", "pop_size=20"])
    local = build_plan(get_artefact("table1"), out=tmp_path / "local", **args)
    solve_plan(local, LocalBackend(2), progress=False)
    remote = build_plan(get_artefact("table1"), out=tmp_path / "ray", **args)
    backend = RayBackend(None, 2)
    try:
        solve_plan(remote, backend, progress=False)
    finally:
        backend.close()
    a, b = _entries(tmp_path / "local"), _entries(tmp_path / "ray")
    assert len(a) == 4 and a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize(
    "args,message",
    [
        (["table1", "--methods", "NSGA-IV"], "table1 has no method"),
        (["table3", "--tsplib-dir", "/nonexistent/tsplib"], "needs the TSPLIB files"),
        (["table1", "--limit", "0"], "--limit must be >= 1"),
        (["table1", "--set", "nsga2.n_gens=3"], "nsga2 has no config field 'n_gens'"),
        (["table1", "--set", "n_gens=50"], "--set n_gens: no method of table1 has a config field 'n_gens'"),
        (["table1", "--set", "nsga9.n_gen=5"], "--set nsga9.n_gen: there is no solver 'nsga9'"),
        (["table1", "--set", "n_gen=abc"], "--set n_gen='abc' is refused for MOEA/D: moead.n_gen must be int"),
        (["table1", "--set", "nsga2.pop_size=-3"], "--set pop_size=-3 is refused for NSGA-II"),
        (["table1", "--backend", "ray", "--address", "127.0.0.1:1"], "cannot reach the Ray cluster"),
    ],
)
def test_bad_input_is_refused_before_solving(tmp_path, args, message):
    if "ray" in args:
        pytest.importorskip("ray", reason='Ray is an optional extra: pip install -e ".[distributed]"')
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "experiments.cli", "reproduce", *args, "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert not (out / "cache").exists() or not any((out / "cache").glob("*.npz"))


def test_reference_file_of_the_wrong_size_is_refused(tmp_path):
    bad = tmp_path / "ref.npz"
    np.savez(bad, hv_norm=np.ones(3), coords=np.zeros((3, 31, 2)))
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "experiments.cli",
            "reproduce",
            "table1",
            "--fronts",
            str(bad),
            "--out",
            str(tmp_path / "o"),
            "--dry-run",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "holds instances of 30 nodes, these have 20" in proc.stderr
    np.savez(bad, other=np.ones(3))
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "experiments.cli",
            "reproduce",
            "table1",
            "--fronts",
            str(bad),
            "--out",
            str(tmp_path / "o"),
            "--dry-run",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "has no 'hv_norm'" in proc.stderr


def test_anytime_verdict():
    assert ahead(0.45, 0.46, 0.5, 0.5) == "yes" and ahead(0.46, 0.45, 0.5, 0.5) == "no"
    assert ahead(0.45, 0.45002, 0.5, 0.5) == "tie" and ahead(0.40, 0.46, 1.75, 0.5) == "over its limit"


def test_first_crossing_interpolates():
    curve = [(0.5, 0.40), (1.0, 0.44), (2.0, 0.46)]
    assert first_crossing(curve, 0.45) == pytest.approx(1.5)
    assert first_crossing(curve, 0.39) == 0.5 and first_crossing(curve, 0.47) is None


def test_anytime_artefact_compares_the_hybrid_with_nsga2_at_each_limit(tmp_path):
    methods = ["NSGA-II @ 0.5 s", "NSGA-II from CAMO-LS @ 0.5 s", "NSGA-II", "CAMO-IA"]
    plan = build_plan(
        get_artefact("anytime"),
        out=tmp_path,
        limit=1,
        methods=methods,
        set_names=["N20A2"],
        overrides=["n_gen=20", "n_preferences=5", "starts=1"],
    )
    solve_plan(plan, LocalBackend(1), progress=False)
    files = write_artefact(plan)
    assert {p.name for p in files} == {"anytime.md", "anytime.csv", "anytime.tex", "anytime.json", "anytime.png"}
    md = (tmp_path / "anytime.md").read_text()
    with open(tmp_path / "anytime.csv") as f:
        table = list(csv.DictReader(f))
    hv = {r["method"]: float(r["hv"]) for r in table}
    secs = {r["method"]: float(r["time_per_instance_s"]) for r in table}
    row = next(line for line in md.splitlines() if line.startswith("| N20A2 | 0.5 |"))
    assert f"{hv['NSGA-II @ 0.5 s']:.4f}" in row and f"{hv['NSGA-II from CAMO-LS @ 0.5 s']:.4f}" in row
    verdict = ahead(
        hv["NSGA-II @ 0.5 s"], hv["NSGA-II from CAMO-LS @ 0.5 s"], secs["NSGA-II from CAMO-LS @ 0.5 s"], 0.5
    )
    assert row.endswith(f"| {verdict} | n=1: too few for a test |")  # one instance: its n and no test
    assert "## When NSGA-II passes CAMO-IA" in md


def test_stats_artefact_draws_cd_profiles_and_eaf_from_the_cache(tmp_path):
    methods = ["NSGA-II", "NSGA-III", "MOEA/D", "CAMO"]
    plan = build_plan(
        get_artefact("stats"),
        out=tmp_path,
        limit=6,  # the fewest instances a rank (and a CD diagram) is made on
        methods=methods,
        set_names=["N20A2"],
        overrides=["n_gen=10", "pop_size=20", "n_preferences=5", "starts=1"],
    )
    solve_plan(plan, LocalBackend(1), progress=False)
    files = write_artefact(plan)
    assert {p.name for p in files} == {
        "stats.md",
        "stats_cd_n20a2.png",
        "stats_profile_n20a2.png",
        "stats_eaf_camo_vs_nsga-ii_n20a2.png",
    }
    md = (tmp_path / "stats.md").read_text()
    assert "Friedman over 4 rows on 6 instances" in md and "| CAMO vs NSGA-II | N20A2 | 6 |" in md
    assert not todo(plan)  # everything it drew came from the cache


def test_routes_artefact_writes_png_gif_and_routes(tmp_path):
    plan = build_plan(get_artefact("routes"), out=tmp_path, overrides=["n_preferences=5", "starts=1"])
    solve_plan(plan, LocalBackend(1), progress=False)
    files = write_artefact(plan)
    assert {p.name for p in files} == {"routes.png", "routes.gif", "routes.json", "routes.html"}
    data = json.loads((tmp_path / "routes.json").read_text())
    picked = data["picked"]
    assert picked["1,0"]["objectives"][0] <= picked["0,1"]["objectives"][0]
    assert picked["0,1"]["objectives"][1] <= picked["1,0"]["objectives"][1]
    assert os.path.getsize(tmp_path / "routes.gif") > 10_000


def test_retime_solves_again_what_was_timed_before_the_index(tmp_path):
    plan = build_plan(
        get_artefact("table1"), out=tmp_path, limit=1, methods=["NSGA-II"], set_names=["N20A2"], overrides=["n_gen=5"]
    )
    solve_plan(plan, LocalBackend(1), progress=False)
    cell = plan.cells[0]
    entry = plan.cached(cell)[cell.keys[0]]
    entry.info.pop("speed")
    entry.seconds = 99.0
    plan.cache.add(cell.shard, entry, cell.meta)  # as a solve made before the speed index
    assert todo(plan) == [] and len(todo(plan, retime=True)) == 1
    assert "1      1      1" in describe(plan, 1, retime=True)  # planned, cached, to run
    solve_plan(plan, LocalBackend(1), progress=False, retime=True)
    again = plan.cached(cell)[cell.keys[0]]
    assert again.info["speed"] > 0 and again.seconds < 99.0 and np.array_equal(again.points, entry.points)
    assert todo(plan, retime=True) == []


def test_replan_artefact_measures_re_plans_against_the_full_budget(tmp_path):
    """The simulator on one N50A3 scenario: the repair, a time-limited and a (short) full NSGA-II, CAMO; its
    section's gap to the limit and the GIF; the keys differ from a fresh plan's on the same instance."""
    methods = ["naive repair", "NSGA-II @ 0.1 s", "NSGA-II", "CAMO K=1"]
    plan = build_plan(
        get_artefact("replan"),
        out=tmp_path,
        limit=1,
        methods=methods,
        set_names=["N50A3 fail@25%", "N50A3 start"],
        overrides=["n_gen=30", "n_preferences=5"],
    )
    cells = {(c.method.label, c.set_name): c for c in plan.cells}
    assert ("naive repair", "N50A3 start") not in cells  # nothing to repair on a fresh plan
    fail = cells[("NSGA-II", "N50A3 fail@25%")]
    assert fail.situations[0].failed.sum() == 1 and fail.keys != cells[("NSGA-II", "N50A3 start")].keys
    solve_plan(plan, LocalBackend(1), progress=False)
    files = {p.name for p in write_artefact(plan)}
    assert {"replan.md", "replan.csv", "replan.json", "replan.gif"} <= files
    md = (tmp_path / "replan.md").read_text()
    section = md.split("## The simulator")[1]
    row = next(line for line in section.splitlines() if line.startswith("| NSGA-II | "))
    assert row.count("+0.00 %") == 2  # the only full-budget row is its own limit, on both sets
    assert "| naive repair |" in md and "## The neural models on situations and on fresh starts" in md
    assert os.path.getsize(tmp_path / "replan.gif") > 10_000


def _children(pid: int) -> set[int]:
    found = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        found |= {int(c) for c in (task / "children").read_text().split()}
    return found


def _alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "\nState:\tZ" not in status


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc to see the worker processes")
def test_terminated_driver_takes_its_workers_with_it(tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "experiments.cli",
        "reproduce",
        "table1",
        "--out",
        str(tmp_path),
        "--workers",
        "2",
        "--limit",
        "2",
        "--methods",
        "NSGA-II",
        "--sets",
        "N20A2",
        "--set",
        "n_gen=1000000",
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline, workers = time.time() + 120, set()
        while time.time() < deadline and len(workers) < 3:  # the pool's two workers and its resource tracker
            time.sleep(0.2)
            workers = _children(proc.pid)
        assert workers, "the driver started no worker"
        time.sleep(2.0)  # the workers are solving
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:  # a failed check above must not leave a driver solving for ever
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0
    deadline = time.time() + 30
    while time.time() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.2)
    assert not any(_alive(p) for p in workers), err[-2000:]
    assert not list((tmp_path / "cache").glob("*.npz"))  # nothing half-written


def test_sets_and_cached_only(tmp_path):
    with pytest.raises(ValueError, match=r"table1 has no instance set\(s\) \['N21'\]"):
        build_plan(get_artefact("table1"), out=tmp_path, set_names=["N21"])
    plan = build_plan(
        get_artefact("table1"), out=tmp_path, limit=1, methods=["NSGA-II"], set_names=["N50A3"], overrides=["n_gen=10"]
    )
    assert [c.set_name for c in plan.cells] == ["N50A3"]
    solve_plan(plan, LocalBackend(1), progress=False)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "experiments.cli",
            "reproduce",
            "table1",
            "--out",
            str(tmp_path),
            "--cached-only",
            "--methods",
            "NSGA-II",
            "--set",
            "n_gen=10",
            "--limit",
            "1",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    rows = {(r["set"], r["instances"]) for r in csv.DictReader(open(tmp_path / "table1.csv"))}
    assert ("N50A3", "1") in rows and ("N20A2", "0") in rows, rows  # written from the cache, nothing solved


def test_learning_artefact_plots_both_runs_and_the_gaps_of_their_snapshots(tmp_path):
    import torch

    from camo.checkpoint import save_checkpoint
    from camo.config import CAMOConfig
    from camo.model import CAMOModel
    from experiments.artefacts.learning import learning_artefact
    from experiments.execute import run_task
    from experiments.artefacts.learning import write_learning
    from experiments.harness.report import table_rows
    from experiments.harness.scores import collect

    runs = {}
    for k, label in enumerate(("REINFORCE", "self-improvement")):
        run = tmp_path / label
        (run / "snapshots").mkdir(parents=True)
        (run / "log.csv").write_text(
            "epoch,instances,wall_s,cpu_s,val_hv_N20A2,val_hv_N50A3,val_hv_N100A4\n"
            f"0,64,360,350,0.2{k},0.4{k},0.5{k}\n1,128,720,700,0.21,0.41,0.51\n"
        )
        torch.manual_seed(k)
        model = CAMOModel(CAMOConfig(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1))
        save_checkpoint(
            run / "snapshots" / "e0002.pt", {"model_config": model.cfg.to_dict(), "model": model.state_dict()}
        )
        runs[label] = run
    artefact = learning_artefact(runs)
    assert [m.label for m in artefact.methods] == [
        "start (CAMO REINFORCE)",
        "REINFORCE e0002",
        "self-improvement e0002",
    ]
    plan = build_plan(
        artefact,
        out=tmp_path / "out",
        limit=1,
        methods=["REINFORCE e0002", "self-improvement e0002"],
        set_names=["N20A2"],
        overrides=["n_preferences=5"],
    )

    class InProcess:
        def run(self, tasks):
            return map(run_task, tasks)

    solve_plan(plan, InProcess(), progress=False)
    table = table_rows(plan, collect(plan), None)
    files, section = write_learning(plan, table, tmp_path / "out", runs, ablations={})
    assert [f.name for f in files] == ["learning.png", "learning_curves.csv"] and files[0].stat().st_size > 10_000
    with open(files[1]) as f:
        rows = list(csv.DictReader(f))
    assert [(r["run"], r["epoch"], r["cpu_h"]) for r in rows] == [
        ("REINFORCE", "0", "0.0"),
        ("REINFORCE", "1", "0.097"),
        ("REINFORCE", "2", "0.194"),
        ("self-improvement", "0", "0.0"),
        ("self-improvement", "1", "0.097"),
        ("self-improvement", "2", "0.194"),
    ]
    gaps = {r["run"]: r["gap_best_N20A2"] for r in rows if r["epoch"] == "2"}
    expected = {d["method"].split(" ")[0]: d["gap_to_best"] for d in table}
    assert {k: float(v) for k, v in gaps.items()} == pytest.approx(expected, abs=1e-3)
    assert min(expected.values()) == 0 < max(expected.values())  # the best-known front is their union
    assert "| self-improvement | 2 | 128 | 0 | 0.19 |" in section


def test_a_run_in_phases_is_one_curve_and_its_snapshots_count_all_epochs(tmp_path):
    from experiments.artefacts.learning import LearningRun, Phase, phase_snapshots
    from experiments.artefacts.learning import learning_curves

    header = "epoch,instances,wall_s,cpu_s,val_hv_N20A2,val_hv_N50A3,val_hv_N100A4\n"
    first, second = tmp_path / "a", tmp_path / "b"
    for run, rows in (
        (first, ["0,100,10,9,0.2,0.4,0.5", "1,200,20,18,0.21,0.41,0.51"]),
        (second, ["0,100,30,27,0.22,0.42,0.52", "1,200,60,54,0.23,0.43,0.53", "2,300,90,81,0.24,0.44,0.54"]),
    ):
        (run / "snapshots").mkdir(parents=True)
        (run / "log.csv").write_text(header + "\n".join(rows) + "\n")
    from camo.checkpoint import save_checkpoint
    from camo.config import CAMOConfig

    def weights(path, epoch: int, step: int = 0) -> None:  # exported weights know how far their run was
        save_checkpoint(
            path, {"model_config": CAMOConfig().to_dict(), "model": {}, "progress": {"epoch": epoch, "step": step}}
        )

    weights(first / "weights.pt", 2)  # the first phase's final weights
    weights(second / "weights.pt", 2)  # exported after two epochs; the run then went on and logged a third
    (second / "snapshots" / "e0003.pt").write_bytes(b"")
    run = LearningRun("camo", (Phase(first), Phase(second, after=0)))  # the second's epoch 0 is dropped
    (curve,) = learning_curves({"x": run}).values()
    assert [(p["epoch"], p["instances"], p["cpu_h"] * 3600) for p in curve[1:]] == [
        (1, 100, 9),
        (2, 200, 18),
        (3, 300, pytest.approx(45)),
        (4, 400, pytest.approx(72)),
    ]
    assert curve[-1]["val_hv"] == pytest.approx((0.24 + 0.44 + 0.54) / 3)
    # the second phase's weights.pt is the weights after its rows 0 and 1 (the curve's epoch 3), e0003 after row 2
    assert phase_snapshots(run) == [
        (2, first / "weights.pt"),
        (3, second / "weights.pt"),
        (4, second / "snapshots" / "e0003.pt"),
    ]
    weights(second / "weights.pt", 2, step=25)  # exported mid-epoch: no epoch to place it at
    assert phase_snapshots(run) == [(2, first / "weights.pt"), (4, second / "snapshots" / "e0003.pt")]
    # a next phase started from the first's snapshot after its row 0: its row 1 and weights.pt leave the curve
    (first / "snapshots" / "e0001.pt").write_bytes(b"")
    run = LearningRun("camo", (Phase(first, until=0), Phase(second)))
    (curve,) = learning_curves({"x": run}).values()
    assert [(p["epoch"], p["instances"], p["cpu_h"] * 3600) for p in curve[1:]] == [
        (1, 100, 9),
        (2, 200, pytest.approx(36)),
        (3, 300, pytest.approx(63)),
        (4, 400, pytest.approx(90)),
    ]
    assert phase_snapshots(run) == [(1, first / "snapshots" / "e0001.pt"), (4, second / "snapshots" / "e0003.pt")]


def test_a_checkpoint_counts_by_its_contents_not_its_path(tmp_path):
    """The committed cache must work from a clone at any path: a copy of a checkpoint elsewhere has the
    same shard and keys; other weights at the same path do not."""
    import shutil

    from experiments.harness.spec import Artefact, Method
    from experiments.scripts.rekey_cache import rekey
    from experiments.store import Entry, ShardName

    ckpt = ROOT / "camo" / "checkpoints" / "camo.pt"
    copy = tmp_path / "elsewhere" / "camo.pt"
    copy.parent.mkdir()
    shutil.copy(ckpt, copy)

    def cell(path):
        art = Artefact("t", "t", ("N20A2",), (Method("CAMO", "camo", {"checkpoint": str(path)}),), {"CAMO": 2}, "")
        return build_plan(art, out=tmp_path / "out").cells[0]

    here, there = cell(ckpt), cell(copy)
    assert (here.shard, here.keys) == (there.shard, there.keys)
    changed = tmp_path / "changed.pt"
    changed.write_bytes(ckpt.read_bytes() + b"\0")
    assert cell(changed).shard != here.shard
    # a shard keyed the old way (another name, other keys) gets this cell's name and keys
    cache = Store(tmp_path / "out" / "cache")
    old = str(ShardName("camo", "N20A2", "0123456789ab"))
    for seed in range(2):
        cache.add(old, Entry(f"old{seed}", f"N20A2#{seed}", seed, 1.0, np.ones((1, 2)) * seed, {}), here.meta)
    assert rekey(cache) == [(old, here.shard)]
    assert sorted(cache.load(here.shard)) == sorted(here.keys) and not cache.path(old).exists()
    assert rekey(cache) == []


def test_results_name_project_checkpoints_relative_to_the_project(tmp_path):
    from experiments.provenance import ROOT as PROJECT, portable_config

    inside = {"checkpoint": str(PROJECT / "camo" / "checkpoints" / "camo.pt"), "starts": 0}
    assert portable_config(inside) == {"checkpoint": "camo/checkpoints/camo.pt", "starts": 0}
    outside = {"checkpoint": str(tmp_path / "model.pt")}
    assert portable_config(outside) == outside and portable_config({"n_gen": 5}) == {"n_gen": 5}


@pytest.mark.parametrize("damage", ["empty", "cut in half", "tail cut", "random bytes"])
def test_a_damaged_shard_is_an_error_naming_it_in_every_mode(tmp_path, damage, capsys):
    from experiments.cli import main
    from experiments.store import Entry

    args = [
        "reproduce",
        "table1",
        "--limit",
        "1",
        "--methods",
        "NSGA-II",
        "--sets",
        "N20A2",
        "--set",
        "n_gen=3",
        "--workers",
        "1",
        "--out",
        str(tmp_path),
    ]
    plan = build_plan(
        get_artefact("table1"), out=tmp_path, limit=1, methods=["NSGA-II"], set_names=["N20A2"], overrides=["n_gen=3"]
    )
    cell = plan.cells[0]
    plan.cache.add(cell.shard, Entry(cell.keys[0], "N20A2#0", 0, 1.0, np.ones((3, 2)), {}), cell.meta)
    shard = plan.cache.path(cell.shard)
    data = shard.read_bytes()
    shard.write_bytes(
        {
            "empty": b"",
            "cut in half": data[: len(data) // 2],
            "tail cut": data[:-30],
            "random bytes": np.random.default_rng(0).bytes(len(data)),
        }[damage]
    )
    for mode in (["--dry-run"], ["--cached-only"], []):
        with pytest.raises(SystemExit) as stop:
            main(args + mode)
        assert stop.value.code == 2 and f"{shard}: not a readable cache shard" in capsys.readouterr().err, mode


def test_the_papers_numbers_print_as_the_paper_prints_them():
    from experiments.harness.report import _fmt

    hv = paper_numbers()[("table4", "camo-sampled", "N200A4", "hv")]
    assert hv == pytest.approx(0.734) and str(hv) == "0.7340" and _fmt(hv, ".3f") == "0.7340"
    assert (
        _fmt(paper_numbers()[("table1", "camo", "N20A2", "hv")], ".3f") == "0.240" and _fmt(0.73404, ".3f") == "0.734"
    )


def test_every_solve_records_a_speed_index_and_the_tables_normalise_by_it(tmp_path):
    from experiments.harness.estimate import _seconds
    from experiments.harness.report import table_rows
    from experiments.harness.scores import collect
    from experiments.speed import REFERENCE_SECONDS, speed_index

    index = speed_index()
    assert 0.05 < index < 50 and speed_index() == index  # measured once per process
    assert REFERENCE_SECONDS > 0
    plan = build_plan(
        get_artefact("table1"),
        out=tmp_path,
        limit=2,
        methods=["NSGA-II"],
        set_names=["N20A2"],
        overrides=["n_gen=3", "pop_size=10"],
    )
    solve_plan(plan, LocalBackend(1), progress=False)
    cell = plan.cells[0]
    entries = plan.cache.load(cell.shard)
    assert all(e.info["speed"] == round(index, 4) for e in entries.values())
    (row,) = table_rows(plan, collect(plan), None)
    want = np.mean([e.seconds * e.info["speed"] for e in entries.values()])
    assert row["time_per_instance_ref_s"] == pytest.approx(want) and row["timed_with_index"] == 2
    # an entry timed at half the speed took twice as long: the estimate here is the same
    slow = {k: e for k, e in entries.items()}
    for e in slow.values():
        e.seconds, e.info["speed"] = 2 * e.seconds, e.info["speed"] / 2
        plan.cache.add(cell.shard, e, cell.meta)
    assert _seconds(plan, cell.shard) == pytest.approx([e.seconds * e.info["speed"] / index for e in slow.values()])
    assert np.mean(_seconds(plan, cell.shard)) == pytest.approx(want / index)


def test_scaling_artefact_fits_exponents_records_memory_and_finds_the_crossing(tmp_path):
    methods = ["NSGA-II", "CAMO", "NSGA-II @ 1 s", "CAMO-LS @ 1 s"]
    plan = build_plan(
        get_artefact("scaling"),
        out=tmp_path,
        limit=1,
        methods=methods,
        set_names=["N20A2", "N50A3", "N100A4"],
        overrides=["n_gen=30", "n_preferences=5", "starts=1"],
    )
    solve_plan(plan, LocalBackend(1), progress=False)
    files = {p.name for p in write_artefact(plan)}
    assert {"scaling.md", "scaling.csv", "scaling_time.png", "scaling_hv.png"} <= files
    md = (tmp_path / "scaling.md").read_text()
    row = next(line for line in md.splitlines() if line.startswith("| NSGA-II | ") and "ref" in line)
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert (
        cells[4] == "ref" and -1.0 < float(cells[5]) < 4.0 and cells[7] == "1-2"
    )  # an exponent beside the expected one
    assert cells[8] == ("yes" if float(cells[5]) <= 2.1 else f"no ({float(cells[5]):.2f} > 2)")
    best = md.split("## The best method within 60 s per instance")[1].split("##")[0]
    assert [line.split("|")[1].strip() for line in best.splitlines() if line.startswith("| N")] == [
        "N20A2",
        "N50A3",
        "N100A4",
    ]
    memory = md.split("## Peak memory per solve (MiB)")[1].split("##")[0]
    cells = next(line for line in memory.splitlines() if line.startswith("| CAMO |")).split("|")[2:-1]
    peaks = [float(c.split("(")[0]) for c in cells]
    own = [float(c.split("(+")[1].rstrip(") ")) for c in cells]
    assert len(peaks) == 3 and all(100 < p < 8192 for p in peaks) and all(0 <= o < p for o, p in zip(own, peaks))
    limits = memory.split("Under the wall-clock limits")[1]
    cells = next(line for line in limits.splitlines() if line.startswith("| CAMO-LS |")).split("|")[2:-1]
    assert len(cells) == 3 and all(100 < float(c.split("(")[0]) < 8192 for c in cells)
    assert "## Where a neural or hybrid method is ahead of NSGA-II at equal time" in md
    assert ("The smallest n (then limit) measured" in md) != ("None: at no size measured" in md)


def test_scaling_crossing_takes_the_smallest_n_then_limit_within_the_limit():
    from experiments.artefacts.scaling import crossing, fit_exponent

    at = {
        ("N50A3", "NSGA-II", 1.0): (0.40, 1.0),
        ("N50A3", "CAMO", 1.0): (0.41, 1.5),  # over 1.1 x its limit
        ("N200A4", "NSGA-II", 10.0): (0.70, 10.0),
        ("N200A4", "CAMO-LS", 10.0): (0.71, 9.0),
        ("N100A4", "NSGA-II", 60.0): (0.60, 60.0),
        ("N100A4", "MO-PARCO", 60.0): (0.61, 30.0),
        ("N1000A20", "NSGA-II", 1.0): (0.20, 1.4),
        ("N1000A20", "CAMO", 1.0): (0.70, 1.3),  # both overran: CAMO less
        ("N1000A20", "CAMO-LS", 1.0): (0.75, 1.5),
    }  # longer than both 1.1 s and NSGA-II's 1.4 s
    found = crossing(at, ["N200A4", "N50A3", "N1000A20", "N100A4"])
    assert [(s, t, f) for s, t, f, _, _ in found] == [
        ("N100A4", 60.0, "MO-PARCO"),
        ("N200A4", 10.0, "CAMO-LS"),
        ("N1000A20", 1.0, "CAMO"),
    ]
    assert fit_exponent([10, 100, 1000], [1.0, 100.0, 10000.0]) == pytest.approx(2.0)
    assert fit_exponent([10, 100], [1.0, 2.0]) is None


def test_scaling_verdicts_compare_exponents_and_pick_the_best_row_within_the_limit():
    from experiments.artefacts.scaling import best_within, within_expected
    from experiments.harness.scores import Row

    assert within_expected([0.9, 1.08], "1") == "yes"
    assert within_expected([0.9, 1.3], "1") == "no (1.30 > 1)"
    assert within_expected([1.9, None], "0-2") == "yes" and within_expected([None], "3") == ""
    assert within_expected([5.0], "exp") == ""

    from experiments.store import Entry

    def row(label: str, hv: float, seconds: float, set_name: str = "N50A3") -> Row:
        entry = Entry(key=label, instance="x", seed=0, seconds=seconds, points=np.ones((1, 2)))
        return Row(label=label, set_name=set_name, status=None, entries=[entry], hv=np.array([hv]))

    rows = [row("A", 0.40, 50.0), row("B", 0.45, 70.0), row("C", 0.42, 65.0), row("D", 0.9, 1.0, "N20A2")]
    assert best_within(rows, "N50A3", 60.0).label == "C"  # B is over 1.1 x 60 s; D another set
    assert best_within(rows, "N100A4", 60.0) is None


def test_a_field_added_later_keeps_older_cache_keys_at_its_neutral_value():
    from experiments.store import asdict_config, config_fingerprint
    from solvers import solver_config

    config = asdict_config(solver_config("camo"))
    before = {k: v for k, v in config.items() if k != "time_limit"}  # a config cached before time_limit existed
    assert config_fingerprint("camo", config, "sha") == config_fingerprint("camo", before, "sha")
    limited = asdict_config(solver_config("camo", time_limit=5.0))
    assert config_fingerprint("camo", limited, "sha") != config_fingerprint("camo", config, "sha")
    nsga = asdict_config(solver_config("nsga2"))  # no LATER_FIELDS: every field counts, None included
    assert config_fingerprint("nsga2", nsga, None) != config_fingerprint(
        "nsga2", {k: v for k, v in nsga.items() if k != "time_limit"}, None
    )


def test_a_warm_started_solve_is_keyed_by_the_model_it_starts_from(tmp_path, monkeypatch):
    """NSGA-II from CAMO-LS decodes with camo-ls's default checkpoint: new weights there are another solve
    (a cache keyed without them served the old model's warm starts after camo.pt changed)."""
    import hashlib
    import types

    import camo.solver
    import solvers
    from experiments.store import checkpoint_sha256, solve_keys
    from momtsp_env import uniform

    inst = [uniform(6, 2, seed=0)]
    config = {"time_limit": 1.0, "init": "camo-ls"}
    shipped = camo.solver.DEFAULT_CHECKPOINT
    assert checkpoint_sha256(config) == hashlib.sha256(shipped.read_bytes()).hexdigest()
    before = solve_keys("nsga2", config, "N6A2", inst)[1]
    other = tmp_path / "camo.pt"
    other.write_bytes(shipped.read_bytes() + b"another model")
    real = solvers.solver_config
    fake = types.SimpleNamespace(checkpoint=str(other))
    monkeypatch.setattr(solvers, "solver_config", lambda name, **kw: fake if name == "camo-ls" else real(name, **kw))
    assert solve_keys("nsga2", config, "N6A2", inst)[1] != before
    assert checkpoint_sha256({"time_limit": 1.0}) is None and checkpoint_sha256({"init": None}) is None


def test_an_unmeasured_snapshot_is_estimated_from_the_other_snapshots_of_its_model(tmp_path, monkeypatch):
    """The learning artefact's unmeasured snapshots took the mean of every MO-PARCO config on the set, time-
    limited rows among them; the estimate now takes the configs that differ in the checkpoint alone."""
    from types import SimpleNamespace

    from experiments.harness import estimate
    from experiments.store import Entry

    monkeypatch.setattr(estimate, "speed_index", lambda: 1.0)
    store = Store(tmp_path / "cache")
    base = {"starts": 0, "time_limit": None, "checkpoint": "a.pt"}
    one = np.ones((1, 2))
    store.add("mo-parco__N100A4__aaaaaaaaaaaa", Entry("k1", "N100A4#0", 0, 60.0, one, {"speed": 1.0}), {"config": base})
    store.add(
        "mo-parco__N100A4__bbbbbbbbbbbb",
        Entry("k2", "N100A4#0", 0, 1.0, one, {"speed": 1.0}),
        {"config": {**base, "time_limit": 1.0}},
    )
    plan = SimpleNamespace(cache=store)
    assert estimate._solver_rate(plan, "mo-parco", "N100A4", 100, {**base, "checkpoint": "b.pt"}) == 60.0
    assert estimate._solver_rate(plan, "mo-parco", "N100A4", 100, {**base, "starts": 1}) == 30.5  # none alike: all


def test_an_earlier_models_row_is_tested_against_the_shipped_models_row():
    """Tables I and II test "CAMO (REINFORCE)" against "CAMO" pair by pair, each test once per row."""
    from experiments.artefacts.methods import SUCCESSORS, TABLE_METHODS, table_versus

    labels = {m.label for m in TABLE_METHODS}
    assert SUCCESSORS and all(old in labels and new in labels for old, new in SUCCESSORS.items())
    assert table_versus("CAMO (REINFORCE)") == ("CAMO-IA", "NSGA-II", "CAMO")
    assert table_versus("CAMO-IA (REINFORCE)") == ("CAMO-IA", "NSGA-II")  # its successor is already the first
    assert table_versus("CAMO") == table_versus("NSGA-II") == ("CAMO-IA", "NSGA-II")


def test_runs_artefact_judges_each_instance_across_seeded_runs(tmp_path):
    from experiments.artefacts.runs import RUN_SEED

    methods = [f"{m} run {r}" for m in ("NSGA-II", "MOGLS") for r in range(4)]
    plan = build_plan(
        get_artefact("runs"),
        out=tmp_path,
        limit=2,
        methods=methods,
        set_names=["N20A2"],
        overrides=["n_gen=3", "n_iter=3", "pop_size=20"],
    )
    # run r solves instance i with seed r * RUN_SEED + i: other keys than run 0's
    seeds = [t.seed for t, _ in todo(plan)]
    assert sorted(seeds) == sorted(r * RUN_SEED + i for r in range(4) for i in range(2) for _ in range(2))
    solve_plan(plan, LocalBackend(1), progress=False)
    files = write_artefact(plan)
    assert {p.name for p in files} == {"runs.md", "runs.csv", "runs.json"}
    data = json.loads((tmp_path / "runs.json").read_text())
    mogls = data["sets"]["N20A2"]["MOGLS"]
    assert mogls["instances"] == 2 and mogls["runs"] == 4
    assert sum(mogls["counts"].values()) == 2  # every instance judged: 4 runs against 4
    per = mogls["per_instance"]["N20A2#0"]["runs"]
    assert len(per) == 4 and mogls["seed_sd"] == pytest.approx(
        np.mean([np.std(v["runs"], ddof=1) for v in mogls["per_instance"].values()])
    )
    md = (tmp_path / "runs.md").read_text()
    assert "| MOGLS | 2 | 4 |" in md and "| NSGA-II | 2 | 4 |" in md and "baseline" in md
    assert not todo(plan)  # resumable: everything it wrote came from the cache


def test_symmetry_eval_reads_what_the_best_checkpoint_had_seen(tmp_path):
    from experiments.scripts.symmetry_eval import FRESH_SEED, training_at_best

    from camo.config import VALIDATION
    from momtsp_env.datasets import STANDARD_DATASETS

    run = tmp_path / "run"
    run.mkdir()
    (run / "log.csv").write_text(
        "epoch,instances,wall_s,cpu_s,loss,reward,val_hv_N20A2\n0,100,10,9,0,0,0.20\n1,200,20,18,0,0,0.22\n"
        "2,300,30,27,0,0,0.21\n"
    )
    assert training_at_best(run / "best.pt") == {"epoch": 1, "instances": 200, "cpu_s": 18.0}
    assert training_at_best(tmp_path / "shipped.pt") == {}
    # the fresh seed is no standard set's, no validation set's
    assert FRESH_SEED not in {spec.seed for spec in STANDARD_DATASETS.values()} | {seed for *_, seed in VALIDATION}
