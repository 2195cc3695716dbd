"""``momtsp replan``: solve --export, then re-plan after events; every bad input named before solving."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from experiments.cli import main

SITE = "id,x,y\ndock,0,0\nT1,10,0\nT2,20,5\nT3,20,15\nT4,5,20\nT5,0,10\nT6,12,12\nT7,30,10\n"


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    """A site and the plan ``momtsp solve --export`` wrote for it (exact front, pick at (0.5, 0.5))."""
    root = tmp_path_factory.mktemp("replan")
    site = root / "site.csv"
    site.write_text(SITE)
    assert (
        main(
            [
                "solve",
                "--method",
                "exact",
                "--instance",
                str(site),
                "--agents",
                "2",
                "--export",
                str(root / "plan"),
                "--preference",
                "0.5,0.5",
                "--out",
                str(root / "run.npz"),
            ]
        )
        == 0
    )
    return root, site


def _events(root, doc, name="events.json"):
    path = root / name
    path.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return path


def _replan(root, site, events, *extra, plan="plan/pick.json"):
    return main(
        [
            "replan",
            "--instance",
            str(site),
            "--agents",
            "2",
            "--plan",
            str(root / plan),
            "--events",
            str(events),
            "--method",
            "exact",
            *extra,
        ]
    )


def test_replan_after_a_failure_and_new_targets(plan, capsys):
    root, site = plan
    events = _events(
        root,
        {
            "events": [
                {"fraction": 0.4, "fail": 0},
                {"fraction": 0.5, "add": [{"id": "N1", "x": 25, "y": 25}, {"id": "N2", "x": 2, "y": 30}]},
            ]
        },
    )
    assert _replan(root, site, events, "--export", str(root / "new"), "--preference", "0.5,0.5") == 0
    out = capsys.readouterr().out
    assert "robot 0: FAILED" in out and "targets left" in out and "added: N1, N2" in out
    doc = json.loads((root / "new" / "routes.json").read_text())
    old = json.loads((root / "plan" / "pick.json").read_text())
    for solution in doc["solutions"]:
        robot0 = solution["agents"][0]  # failed: its stops end where it stopped, it never drives home
        assert robot0["failed"] and robot0["stops"] == old["agents"][0]["stops"][: 1 + robot0["executed"]]
        # the executed stops are the old plan's first ones
        for agent, before in zip(solution["agents"], old["agents"]):
            done = agent["stops"][1 : 1 + agent["executed"]]
            assert done == before["stops"][1 : 1 + agent["executed"]]
        visited = [s for a in solution["agents"] for s in a["stops"] if s != "dock"]
        assert sorted(visited) == sorted(["T1", "T2", "T3", "T4", "T5", "T6", "T7", "N1", "N2"])
        # f2 is the largest robot length, f1 their sum (file units)
        lengths = [a["length"] for a in solution["agents"]]
        assert np.isclose(solution["f1"], sum(lengths)) and np.isclose(solution["f2"], max(lengths))
    assert (root / "new" / "pick.json").is_file() and (root / "new" / "front.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "doc, message",
    [
        ({"events": [{"time": 1.0, "fail": 5}]}, "event 0: robot 5 is unknown; robots are 0..1"),
        (
            {"events": [{"time": 1.0, "fail": 1}, {"time": 2.0, "fail": 1}]},
            "event 1: robot 1 fails twice \\(first at time 1 in file units\\)",
        ),
        ({"events": [{"fraction": 1.5, "fail": 0}]}, "event 0 at time .* in file units is after the plan has ended"),
        (
            '{"events": [{"time": 1.0, "add": [{"id": "N1", "x": NaN, "y": 3}]}]}',
            "event 0, target 'N1': \"x\" must be finite, got nan",
        ),
        (
            {"events": [{"time": 1.0, "add": [{"id": None, "x": 1, "y": 3}]}]},
            "target 0: an id must be a non-empty string or a whole number, got None",
        ),
        (
            {"events": [{"time": 1.0, "add": [{"id": {"a": 1}, "x": 1, "y": 3}]}]},
            "an id must be a non-empty string or a whole number, got \\{'a': 1\\}",
        ),
        ({"events": [{"time": 1.0, "add": [{"id": " ", "x": 1, "y": 3}]}]}, "target 0: an id must not be empty"),
        ('{"events": [{"time": 1%s, "fail": 0}]}' % ("0" * 400), '"time" must be finite, got an integer of 401 digits'),
        (
            '{"events": [{"time": 1.0, "add": [{"id": "N9", "x": 1%s, "y": 3}]}]}' % ("0" * 400),
            '"x" must be finite, got an integer of 401 digits',
        ),
        (
            {"events": [{"time": 1.0, "add": [{"id": "T3", "x": 1, "y": 3}]}]},
            "new target 0: the id 'T3' is already used",
        ),
        (
            {"events": [{"time": 1.0, "add": [{"id": "N1", "x": 1, "y": 3}, {"id": "N1", "x": 2, "y": 3}]}]},
            "new target 1: the id 'N1' is already used",
        ),
        ({"events": [{"time": 1.0}]}, 'give exactly one of "fail" \\(a robot index\\) and "add"'),
        ({"events": [{"fail": 0}]}, 'give exactly one of "time" \\(file units\\) and "fraction"'),
        ({"events": []}, "with at least one event"),
        ("{not json", "is not valid JSON"),
    ],
)
def test_bad_events_are_refused_before_solving(plan, capsys, doc, message):
    root, site = plan
    with pytest.raises(SystemExit) as stop:
        _replan(root, site, _events(root, doc, "bad.json"), "--export", str(root / "never"))
    assert stop.value.code == 2
    assert re.search(message, capsys.readouterr().err), message
    assert not (root / "never").exists()


def test_a_plan_that_does_not_match_the_site(plan, capsys):
    root, site = plan
    events = _events(root, {"events": [{"time": 1.0, "fail": 0}]})
    pick = json.loads((root / "plan" / "pick.json").read_text())
    cases = []
    wrong = json.loads(json.dumps(pick))
    wrong["agents"][0]["stops"].insert(1, "T99")
    cases.append((wrong, "stop 'T99' is not a target of the site"))
    short = json.loads(json.dumps(pick))
    short["agents"] = short["agents"][:1]
    cases.append((short, "the plan has 1 agents but the site is solved with 2"))
    dropped = json.loads(json.dumps(pick))
    route = next(a for a in dropped["agents"] if len(a["stops"]) > 2)
    route["stops"].pop(1)
    cases.append((dropped, "the plan does not match the site .* are not visited"))
    for i, (doc, message) in enumerate(cases):
        path = root / f"wrong{i}.json"
        path.write_text(json.dumps(doc))
        with pytest.raises(SystemExit):
            _replan(root, site, events, plan=path.name)
        assert re.search(message, capsys.readouterr().err), message
    with pytest.raises(SystemExit):
        _replan(root, site, events, plan="plan/routes.json")
    assert "say which one was executed (--solution I)" in capsys.readouterr().err


def _solve_export(root, site, folder, *extra):
    return main(
        [
            "solve",
            "--method",
            "exact",
            "--instance",
            str(site),
            "--agents",
            "2",
            "--export",
            str(folder),
            "--out",
            str(root / "run.npz"),
            *extra,
        ]
    )


def test_an_export_killed_midway_is_refused_and_the_next_one_is_whole(plan, monkeypatch, capsys):
    import experiments.export as export

    root, site = plan
    folder = root / "killed"
    assert _solve_export(root, site, folder, "--preference", "0.5,0.5") == 0
    assert json.loads((folder / "export.json").read_text())["files"].keys() >= {"front.csv", "routes.json", "pick.json"}
    calls = []
    real = export.atomic_write

    def dies_on_the_third(path, write):
        calls.append(path.name)
        if len(calls) == 3:  # the marker, front.csv, then killed while writing routes.json
            raise KeyboardInterrupt
        return real(path, write)

    monkeypatch.setattr(export, "atomic_write", dies_on_the_third)
    with pytest.raises(KeyboardInterrupt):
        _solve_export(root, site, folder)  # no --preference this time
    monkeypatch.undo()
    assert (folder / ".export-unfinished").exists() and not (folder / "export.json").exists()
    assert not (folder / "pick.json").exists()  # the earlier export's pick is not left beside the new front.csv
    events = _events(root, {"events": [{"fraction": 0.4, "fail": 0}]}, "killed_events.json")
    with pytest.raises(SystemExit) as stop:
        _replan(root, site, events, "--solution", "0", plan="killed/routes.json")
    assert stop.value.code == 2 and "did not finish" in capsys.readouterr().err
    assert _solve_export(root, site, folder, "--preference", "0.5,0.5") == 0  # exporting again mends it
    assert not (folder / ".export-unfinished").exists()
    assert _replan(root, site, events, plan="killed/pick.json") == 0
    # a plan file that is not the one its folder's export wrote is refused too
    routes = folder / "routes.json"
    routes.write_text(routes.read_text().replace('"solution": 0', '"solution":  0'))
    with pytest.raises(SystemExit):
        _replan(root, site, events, "--solution", "0", plan="killed/routes.json")
    assert "is not the file the export" in capsys.readouterr().err


def test_an_export_into_a_folder_of_the_users_files_needs_force(plan, capsys):
    root, site = plan
    folder = root / "mine"
    folder.mkdir()
    (folder / "front.csv").write_text("my own numbers\n")
    (folder / "notes.txt").write_text("keep me\n")
    with pytest.raises(SystemExit) as stop:
        _solve_export(root, site, folder)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "holds files no momtsp export wrote there (front.csv, notes.txt)" in err and "--force" in err
    assert (folder / "front.csv").read_text() == "my own numbers\n"
    assert _solve_export(root, site, folder, "--force") == 0
    assert (folder / "front.csv").read_text() != "my own numbers\n" and (
        folder / "notes.txt"
    ).read_text() == "keep me\n"
    with pytest.raises(SystemExit):  # the export's own files are ours now; the notes are still the user's
        _solve_export(root, site, folder)
    assert "(notes.txt)" in capsys.readouterr().err


@pytest.mark.parametrize("listed", ["../victim.txt", "ABSOLUTE", "sub/front.csv", ".export-unfinished", ""])
@pytest.mark.parametrize("where", ["export.json", ".export-unfinished"])
def test_an_edited_manifest_never_removes_a_file_outside_the_exports_own_names(plan, capsys, listed, where):
    root, site = plan
    folder = root / f"edited_{abs(hash((listed, where)))}"
    assert _solve_export(root, site, folder, "--preference", "0.5,0.5") == 0
    victim = root / "victim.txt"
    victim.write_text("mine\n")
    listed = str(victim) if listed == "ABSOLUTE" else listed
    manifest = json.loads((folder / "export.json").read_text())
    doc = {"files": {**manifest["files"], listed: "0" * 64}}
    (folder / where).write_text(json.dumps(doc))
    for extra in ([], ["--force"]):
        with pytest.raises(SystemExit) as stop:
            _solve_export(root, site, folder, *extra)
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert f"lists {listed!r}, which is not a file an export writes" in err, err
        assert victim.read_text() == "mine\n" and (folder / "front.csv").exists()


def test_a_manifest_listing_a_users_plain_file_name_does_not_remove_it(plan, capsys):
    root, site = plan
    folder = root / "listed_notes"
    assert _solve_export(root, site, folder, "--preference", "0.5,0.5") == 0
    (folder / "notes.txt").write_text("keep me\n")
    manifest = json.loads((folder / "export.json").read_text())
    manifest["files"]["notes.txt"] = "0" * 64
    (folder / "export.json").write_text(json.dumps(manifest))
    with pytest.raises(SystemExit):  # the user's file is not the export's: it needs --force, as any other
        _solve_export(root, site, folder)
    assert "(notes.txt)" in capsys.readouterr().err
    assert _solve_export(root, site, folder, "--force") == 0  # no --preference: pick.json goes, notes.txt stays
    assert (folder / "notes.txt").read_text() == "keep me\n" and not (folder / "pick.json").exists()


@pytest.mark.parametrize(
    "where, text", [("export.json", '{"files": null}'), ("export.json", "[1, 2]"), (".export-unfinished", "")]
)
def test_a_malformed_manifest_or_marker_is_an_error_not_a_traceback_and_force_mends_it(plan, capsys, where, text):
    root, site = plan
    folder = root / f"malformed_{abs(hash((where, text)))}"
    assert _solve_export(root, site, folder, "--preference", "0.5,0.5") == 0
    (folder / where).write_text(text)
    events = _events(root, {"events": [{"fraction": 0.4, "fail": 0}]}, "malformed_events.json")
    with pytest.raises(SystemExit) as stop:  # the plan beside it is refused, with a reason
        _replan(root, site, events, plan=f"{folder.name}/pick.json")
    assert stop.value.code == 2
    assert re.search("did not finish|is not the file the export", capsys.readouterr().err)
    if where == "export.json":  # the manifest lists nothing readable: the files are not known to be ours
        with pytest.raises(SystemExit) as stop:
            _solve_export(root, site, folder, "--preference", "0.5,0.5")
        assert stop.value.code == 2 and "--force" in capsys.readouterr().err
    extra = ["--force"] if where == "export.json" else []  # an empty marker: its manifest still names the files
    assert _solve_export(root, site, folder, "--preference", "0.5,0.5", *extra) == 0
    assert not (folder / ".export-unfinished").exists()
    assert _replan(root, site, events, plan=f"{folder.name}/pick.json") == 0


@pytest.mark.skipif(
    not __import__("os").path.isdir("/sys/kernel"), reason="needs Linux's /sys (not writable, even by root)"
)
@pytest.mark.parametrize(
    "argv, flag",
    [
        (
            ["solve", "--method", "exact", "--dataset", "N20A2", "--limit", "1", "--out", "/sys/kernel/momtsp/run.npz"],
            "--out",
        ),
        (
            ["solve", "--method", "exact", "--dataset", "N20A2", "--limit", "1", "--store", "/sys/kernel/momtsp"],
            "--store",
        ),
        (["train", "--out", "/sys/kernel/momtsp", "--epochs", "1"], "--out"),
    ],
)
def test_an_unwritable_output_is_refused_before_the_work(tmp_path, capsys, argv, flag):
    if "--out" not in argv:
        argv = argv + ["--out", str(tmp_path / "run.npz")]
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    assert re.search(rf"{flag} /sys/kernel/momtsp\S*: cannot write in /sys/kernel", capsys.readouterr().err)


@pytest.mark.skipif(
    not __import__("os").path.isdir("/sys/kernel"), reason="needs Linux's /sys (not writable, even by root)"
)
def test_an_unwritable_export_is_refused_before_solving(plan, capsys):
    root, site = plan
    with pytest.raises(SystemExit):
        _solve_export(root, site, "/sys/kernel/momtsp")
    assert "--export /sys/kernel/momtsp: cannot write in /sys/kernel" in capsys.readouterr().err
    events = _events(root, {"events": [{"fraction": 0.4, "fail": 0}]}, "ro_events.json")
    with pytest.raises(SystemExit):
        _replan(root, site, events, "--export", "/sys/kernel/momtsp")
    assert "--export /sys/kernel/momtsp: cannot write in /sys/kernel" in capsys.readouterr().err


def test_a_plan_of_another_site_with_the_same_ids_is_refused(plan, capsys):
    root, site = plan
    other = root / "other_site.csv"
    other.write_text(SITE.replace("T7,30,10", "T7,35,18").replace("T2,20,5", "T2,24,3"))  # same ids, other places
    events = _events(root, {"events": [{"fraction": 0.4, "fail": 0}]}, "other_events.json")
    with pytest.raises(SystemExit) as stop:
        main(
            [
                "replan",
                "--instance",
                str(other),
                "--agents",
                "2",
                "--plan",
                str(root / "plan" / "pick.json"),
                "--events",
                str(events),
                "--method",
                "exact",
            ]
        )
    assert stop.value.code == 2
    assert re.search(
        r"pick\.json, agent \d: its length .* is not its stops' length on the site .*other_site\.csv",
        capsys.readouterr().err,
    )


def test_a_replan_can_be_replanned_from_its_files_alone(tmp_path, capsys):
    """Fail, then add, then fail: each re-plan reads the one before it (its site additions, its time, where
    each robot stood) from its pick.json, and the executed part only grows."""
    site = tmp_path / "site.csv"
    site.write_text(SITE)
    run = ["--agents", "3", "--method", "exact", "--preference", "0.5,0.5"]
    assert (
        main(
            ["solve", "--instance", str(site), *run, "--export", str(tmp_path / "p0"), "--out", str(tmp_path / "r.npz")]
        )
        == 0
    )
    steps = [
        {"events": [{"fraction": 0.3, "fail": 0}]},
        {"events": [{"offset": 1.0, "add": [{"id": "N1", "x": 25, "y": 25}]}]},
        {"events": [{"offset": 2.0, "fail": 2}]},
    ]
    for i, doc in enumerate(steps, start=1):
        before = json.loads((tmp_path / f"p{i - 1}" / "pick.json").read_text())
        if "offset" in doc["events"][0]:  # after the previous re-plan, on the same clock
            event = doc["events"][0]
            event["time"] = before["situation"]["time"] + event.pop("offset")
        events = _events(tmp_path, doc, f"events{i}.json")
        assert (
            main(
                [
                    "replan",
                    "--instance",
                    str(site),
                    "--plan",
                    str(tmp_path / f"p{i - 1}" / "pick.json"),
                    "--events",
                    str(events),
                    *run,
                    "--export",
                    str(tmp_path / f"p{i}"),
                ]
            )
            == 0
        ), capsys.readouterr().err
        after = json.loads((tmp_path / f"p{i}" / "pick.json").read_text())
        for old, new in zip(before["agents"], after["agents"]):
            done = old["stops"][1 : 1 + old.get("executed", 0)]
            assert new["stops"][1 : 1 + len(done)] == done  # what was driven stays driven
    final = after
    assert [a["failed"] for a in final["agents"]] == [True, False, True]
    stops = [s for a in final["agents"] for s in a["stops"] if s != "dock"]
    assert sorted(stops) == sorted(["T1", "T2", "T3", "T4", "T5", "T6", "T7", "N1"])
    assert final["situation"]["time"] > before["situation"]["time"]
    assert np.isclose(final["f2"], max(a["length"] for a in final["agents"]))


def _replanned_once(root, site, folder="chain1"):
    """``momtsp replan --export`` after robot 0 fails at 40 % of the plan: the first link of a chain."""
    events = _events(root, {"events": [{"fraction": 0.4, "fail": 0}]}, f"{folder}_events.json")
    assert _replan(root, site, events, "--export", str(root / folder), "--preference", "0.5,0.5") == 0
    return root / folder / "pick.json"


def test_a_chained_replan_is_checked_against_the_site_and_the_clock(plan, capsys):
    """Round five: a site with the same ids and every point moved halfway to the dock, and a situation with
    "travelled": 1e9 at time ~100 (robots drive at unit speed), were accepted for a chained step."""
    root, site = plan
    pick = _replanned_once(root, site)
    capsys.readouterr()
    nearer = root / "nearer_site.csv"
    rows = [line.split(",") for line in SITE.strip().splitlines()[1:]]
    nearer.write_text("id,x,y\n" + "".join(f"{i},{float(x) / 2},{float(y) / 2}\n" for i, x, y in rows))
    later = {
        "events": [
            {"time": json.loads(pick.read_text())["situation"]["time"] + 1.0, "add": [{"id": "M1", "x": 4, "y": 4}]}
        ]
    }
    events = _events(root, later, "chain_later.json")
    with pytest.raises(SystemExit) as stop:
        _replan(root, nearer, events, plan="chain1/pick.json")
    assert stop.value.code == 2
    assert re.search(r"pick\.json, agent \d: its length .* is not .* a plan of another site", capsys.readouterr().err)
    doc = json.loads(pick.read_text())
    doc["situation"]["robots"][1]["travelled"] = 1e9
    forged = root / "forged.json"  # a hand-made plan, outside any export folder
    forged.write_text(json.dumps(doc))
    with pytest.raises(SystemExit) as stop:
        main(["replan", "--instance", str(site), "--agents", "2", "--plan", str(forged), "--events", str(events)])
    assert stop.value.code == 2
    assert re.search(r"robot 1 has travelled 1e\+09 by time [\d.]+ \(the file's units\)", capsys.readouterr().err)


def test_a_robot_that_fails_at_the_dock_ends_its_stops_there(plan, capsys):
    """Round five: a failed robot already at home still ended its stops at its last target in routes.json."""
    root, site = plan
    doc = json.loads((root / "plan" / "pick.json").read_text())
    lengths = [a["length"] for a in doc["agents"]]
    short = int(np.argmin(lengths))
    assert min(lengths) < max(lengths)
    time = (min(lengths) + max(lengths)) / 2  # the shorter robot is home by then
    events = _events(root, {"events": [{"time": time, "fail": short}]}, "home_events.json")
    assert _replan(root, site, events, "--export", str(root / "home"), "--preference", "0.5,0.5") == 0
    routes = json.loads((root / "home" / "routes.json").read_text())
    assert routes["situation"]["robots"][short]["at"] == "dock"
    for solution in routes["solutions"]:
        robot = solution["agents"][short]
        assert robot["failed"] and robot["stops"][0] == robot["stops"][-1] == "dock", robot
    later = {"events": [{"time": time + 1.0, "add": [{"id": "N9", "x": 3, "y": 3}]}]}
    again = _events(root, later, "home_later.json")
    assert _replan(root, site, again, plan="home/pick.json") == 0  # the chain reads it back
