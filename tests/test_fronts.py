"""The frozen best-known fronts (experiments.harness.fronts, ``momtsp fronts``): what they are made of, that a
new shard moves nothing until a rebuild, and that the committed tables were made from the committed fronts."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from momtsp_env import normalized_hv

from experiments.cli import main
from experiments.harness.fronts import best_known, freeze, frozen_dir, load_frozen, union_fronts
from experiments.store import Entry, Store

ROOT = Path(__file__).resolve().parents[1]
META = {"solver": "nsga2", "config": {}, "checkpoint_sha256": None}


def _add(store: Store, shard: str, name: str, points) -> None:
    store.add(shard, Entry(f"{shard}-{name}", name, 0, 1.0, np.asarray(points, dtype=float)), META)


def test_a_new_shard_moves_no_frozen_front_until_the_rebuild_says_so(tmp_path, capsys):
    store = Store(tmp_path / "cache")
    _add(store, "nsga2__N20A2__aaaaaaaaaaaa", "N20A2#0", [[4.0, 3.0], [5.0, 2.5]])
    _add(store, "camo__N20A2__bbbbbbbbbbbb", "N20A2#0", [[4.5, 2.8], [4.0 * (1 + 1e-12), 3.0]])  # a tie: kept once
    best, made_by, _ = union_fronts(store, "N20A2")
    assert best["N20A2#0"].tolist() == [[4.0, 3.0], [4.5, 2.8], [5.0, 2.5]]
    assert made_by["N20A2#0"] == ["camo__N20A2__bbbbbbbbbbbb", "nsga2__N20A2__aaaaaaaaaaaa"]
    assert main(["fronts", "--store", str(store.root)]) == 0
    assert "N20A2: 1 added" in capsys.readouterr().out
    frozen = load_frozen(store, "N20A2")
    manifest = json.loads((frozen_dir(store) / "N20A2.json").read_text())
    assert set(manifest["shards"]) == {"camo__N20A2__bbbbbbbbbbbb", "nsga2__N20A2__aaaaaaaaaaaa"}
    assert manifest["instances"]["N20A2#0"]["points"] == 3
    # a better front arrives: the tables keep reading the frozen one, the check says what would move
    _add(store, "moead__N20A2__cccccccccccc", "N20A2#0", [[3.5, 2.0]])
    assert best_known(store, "N20A2")["N20A2#0"].tolist() == frozen.fronts["N20A2#0"].tolist()
    assert main(["fronts", "--store", str(store.root), "--check"]) == 1
    out = capsys.readouterr().out
    delta = normalized_hv([[3.5, 2.0]], (7.0, 6.0)) - normalized_hv(frozen.fronts["N20A2#0"], (7.0, 6.0))
    assert "N20A2: 0 added, 0 dropped, 1 moved" in out and f"N20A2#0: ΔHV {delta:+.3g}" in out
    assert load_frozen(store, "N20A2").sha256 == frozen.sha256  # --check wrote nothing
    (change,) = freeze(store)
    assert change.moved["N20A2#0"] == pytest.approx(delta)
    assert best_known(store, "N20A2")["N20A2#0"].tolist() == [[3.5, 2.0]]
    assert [c.line() for c in freeze(store, write=False)] == ["N20A2: unchanged"]
    with pytest.raises(ValueError, match="no front of set 'N50A3'"):
        freeze(store, ["N50A3"])


def test_the_committed_tables_were_made_from_the_committed_frozen_fronts():
    folder = ROOT / "results" / "paper"
    checked = 0
    for path in sorted(folder.glob("*.json")):
        data = json.loads(path.read_text())
        if "rows" not in data or "environment" not in data:
            continue  # not a table's json
        sources = data.get("reference_fronts")
        assert sources, f"{path.name} does not say which best-known fronts it was made from"
        for set_name, source in sources.items():
            assert source["frozen"], f"{path.name}: {set_name}'s best-known fronts were not the frozen ones"
            npz = folder / source["file"]  # the store results/paper/cache, its fronts beside it
            assert hashlib.sha256(npz.read_bytes()).hexdigest() == source["sha256"], (
                f"{path.name} was made from other {set_name} fronts than the committed {source['file']}"
            )
            checked += 1
    assert checked >= 3


def test_the_committed_frozen_fronts_are_the_committed_stores_union():
    assert main(["fronts", "--store", str(ROOT / "results" / "paper" / "cache"), "--check"]) == 0
