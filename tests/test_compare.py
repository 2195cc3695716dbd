"""``momtsp compare``: methods of a store or of run files, on the instances they share, against a baseline."""

from __future__ import annotations

import csv

import pytest
import scipy.stats

from experiments.cli import main
from experiments.run_files import load_run

FAST = ["--set", "n_gen=4", "pop_size=16"]
PLAIN = "NSGA-II (n_gen=4, pop_size=16)"
NO_LS = "NSGA-II (ls_prob=0.0, n_gen=4, pop_size=16)"


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """Two nsga2 configs on the first 6 N20A2 instances and a third on one, in one store, with their run files."""
    root = tmp_path_factory.mktemp("compare")
    store = root / "store"
    for name, extra, limit in (("plain", [], 6), ("nols", ["ls_prob=0.0"], 6), ("one", ["ls_prob=0.5"], 1)):
        argv = [
            "solve",
            "--method",
            "nsga2",
            "--dataset",
            "N20A2",
            "--limit",
            str(limit),
            *FAST,
            *extra,
            "--store",
            str(store),
            "--out",
            str(root / f"{name}.npz"),
        ]
        assert main(argv) == 0
    return root


def test_compare_a_store_against_a_baseline(solved, capsys):
    out = solved / "out"
    argv = [
        "compare",
        "--store",
        str(solved / "store"),
        "--methods",
        PLAIN,
        NO_LS,
        "--baseline",
        PLAIN,
        "--eaf",
        NO_LS,
        PLAIN,
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "vs NSGA-II (n_gen=4, pop_size=16)" in printed and "baseline" in printed
    rows = {r["method"]: r for r in csv.DictReader((out / "compare.csv").open())}
    plain, nols = load_run(solved / "plain.npz"), load_run(solved / "nols.npz")
    expected = scipy.stats.wilcoxon(nols.hv, plain.hv).pvalue
    assert float(rows[NO_LS][f"vs {PLAIN}: p"]) == pytest.approx(expected)
    assert int(rows[NO_LS][f"vs {PLAIN}: n"]) == 6 and rows[NO_LS][f"vs {PLAIN}: marker"] in "+-≈"
    assert float(rows[PLAIN]["hv"]) == pytest.approx(plain.hv.mean())
    assert {p.name for p in out.iterdir()} >= {"compare.md", "compare.tex", "eaf_N20A2.png"}
    assert r"\toprule" in (out / "compare.tex").read_text()


def test_compare_refuses_methods_sharing_fewer_than_two_instances(solved, capsys):
    argv = ["compare", "--store", str(solved / "store"), "--baseline", PLAIN, "--out", str(solved / "out2")]
    with pytest.raises(SystemExit):
        main(argv)
    err = capsys.readouterr().err
    assert "share fewer than 2 instances" in err and "ls_prob=0.5" in err and "(1)" in err


def test_compare_run_files_and_bad_arguments(solved, capsys):
    runs = [str(solved / "plain.npz"), str(solved / "nols.npz")]
    assert main(["compare", "--runs", *runs, "--baseline", "plain", "--out", str(solved / "out3")]) == 0
    assert "vs plain" in capsys.readouterr().out  # two runs of one solver: named by their files
    for argv, message in (
        (["compare", "--runs", *runs, "--baseline", "mine"], "--baseline 'mine' is not among"),
        (["compare", "--runs", *runs, "--eaf", "plain", "theirs"], "give two of the compared methods"),
        (["compare"], "give --store DIR or --runs FILE"),
    ):
        with pytest.raises(SystemExit):
            main(argv + ["--out", str(solved / "out4")])
        assert message in capsys.readouterr().err


def _own_dataset(root, name, names, shift=0.0):
    """A dataset file of 6 N20A2-shaped instances named ``names[k]``, the standard coordinates moved by ``shift``."""
    import numpy as np

    from momtsp_env import Instance, dataset, save_dataset

    instances = [
        Instance(np.clip(inst.coords + shift, 0.0, 1.0), inst.n_agents, name=names[k])
        for k, inst in enumerate(dataset("N20A2", 6))
    ]
    return save_dataset(root / name, instances)


def _solve_file(root, data, name, *extra):
    argv = ["solve", "--method", "nsga2", "--dataset", str(data), *FAST, *extra]
    assert main(argv + ["--store", str(root / "store"), "--out", str(root / name)]) == 0
    return root / name


def test_compare_refuses_own_instances_named_like_the_standard_ones_and_negative_objectives(solved, capsys):
    data = _own_dataset(solved, "own_data.npz", [f"N20A2#{k}" for k in range(6)], shift=0.05)
    own = _solve_file(solved, data, "own.npz")
    with pytest.raises(SystemExit) as stop:
        main(["compare", "--runs", str(own), str(solved / "plain.npz"), "--out", str(solved / "own_out")])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "instance 'N20A2#0' has other coordinates or agents" in err and "the standard N20A2" in err, err
    # the same instance names and contents in two folders: two labels, not one
    other = solved / "elsewhere"
    other.mkdir(exist_ok=True)
    twin = other / "plain.npz"
    twin.write_bytes((solved / "plain.npz").read_bytes())
    runs = [str(solved / "plain.npz"), str(twin)]
    assert main(["compare", "--runs", *runs, "--baseline", "compare0/plain", "--out", str(solved / "twin_out")]) == 0
    assert "elsewhere/plain" in capsys.readouterr().out
    # a negative objective is refused
    import numpy as np

    with np.load(solved / "plain.npz") as f:
        arrays = dict(f)
    arrays["front_points"] = arrays["front_points"].copy()
    arrays["front_points"][0, 0] = -1.0
    bad = solved / "negative.npz"
    np.savez(bad, **arrays)
    with pytest.raises(SystemExit):
        main(["compare", "--runs", str(bad), str(solved / "nols.npz"), "--out", str(solved / "neg_out")])
    assert "negative or non-finite objective" in capsys.readouterr().err


def test_compare_writes_every_picture_inside_out_whatever_the_instance_names(solved, tmp_path):
    data = _own_dataset(solved, "escaping_data.npz", [f"x/../../../escaped#{k}" for k in range(6)])
    runs = [_solve_file(solved, data, f"esc_{k}.npz", "--seed", str(k)) for k in range(3)]
    out = tmp_path / "a" / "b" / "out"
    argv = ["compare", "--runs", *map(str, runs), "--baseline", "esc_0", "--eaf", "esc_0", "esc_1", "--out", str(out)]
    assert main(argv) == 0
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*.png"))
    assert written and all(p.parts[:3] == ("a", "b", "out") for p in written), written


def test_compare_keeps_sources_apart_puts_run_files_in_the_best_known_front_and_asks_for_a_baseline(solved, capsys):
    import numpy as np

    # a run file better than the store: its own NSGA-II at many more generations, under the store's label
    better = solved / "better.npz"
    argv = ["solve", "--method", "nsga2", "--dataset", "N20A2", "--limit", "6", "--set", "n_gen=200"]
    assert main(argv + ["--out", str(better), "--store", str(solved / "store_better")]) == 0
    # another seed of the same config in the store (an independent run): the row keeps one solve per instance
    more = ["--out", str(solved / "seed5.npz"), "--store", str(solved / "store_better"), "--seed", "5", "--limit", "2"]
    assert main(argv[:5] + argv[7:] + more) == 0
    # the same solves from the store and from the run file: two rows, tied on every instance
    twin_argv = ["compare", "--store", str(solved / "store_better"), "--runs", str(better), "--out", str(solved / "t")]
    assert main(twin_argv) == 0
    twins = {r["method"]: r for r in csv.DictReader((solved / "t" / "compare.csv").open())}
    assert set(twins) == {"NSGA-II", "NSGA-II (run file)"} and twins["NSGA-II"]["instances"] == "6"
    assert (
        twins["NSGA-II (run file)"]["vs NSGA-II: ties"] == "6" and twins["NSGA-II (run file)"]["vs NSGA-II: p"] == "1.0"
    )
    store = ["--store", str(solved / "store"), "--sets", "N20A2"]
    # --list follows --methods; a solver's name picks its row of the tables' name where there is one
    capsys.readouterr()
    assert main(["compare", *store, "--runs", str(better), "--methods", PLAIN, NO_LS, "--list"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert len(listed) == 2 and PLAIN in listed[0] + listed[1] and NO_LS in listed[0] + listed[1]
    assert main(["compare", *store, "--runs", str(better), "--methods", "nsga2", "--list"]) == 0
    assert capsys.readouterr().out.split() == ["N20A2", "6", "instances", "NSGA-II"]  # the run file's row
    with pytest.raises(SystemExit):  # no row is plain NSGA-II: which baseline is meant is not said
        main(["compare", *store, "--methods", PLAIN, NO_LS, "--out", str(solved / "o")])
    assert "give --baseline" in capsys.readouterr().err
    argv = ["compare", *store, "--runs", str(better), "--methods", PLAIN, NO_LS, "NSGA-II", "--out", str(solved / "o")]
    assert main(argv + ["--baseline", PLAIN]) == 0
    rows = {r["method"]: r for r in csv.DictReader((solved / "o" / "compare.csv").open())}
    assert set(rows) == {PLAIN, NO_LS, "NSGA-II"}  # the run file's own label: not merged with a store row
    run = rows["NSGA-II"]
    assert float(run["gap_to_best"]) >= 0 and float(run["eps_additive"]) >= -1e-12  # it is in the best-known front
    assert float(rows[PLAIN]["gap_to_best"]) >= float(run["gap_to_best"])
    # ranks on the instances every compared method shares, the post-hoc tests against the baseline
    assert all(r["rank"] for r in rows.values())
    tex = (solved / "o" / "compare.tex").read_text()
    assert r"\multicolumn{5}{l}{\textit{N20A2}}" in tex and tex.count(r"\cellcolor") == 2
    best = max(rows.values(), key=lambda r: float(r["hv"]))
    assert np.isclose(float(best["hv"]), max(float(r["hv"]) for r in rows.values()))
