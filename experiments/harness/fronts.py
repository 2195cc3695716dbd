"""The best-known fronts every table and ``momtsp compare`` measure Gap best, IGD+ and epsilon against, frozen.

A store's best-known front of an instance is the non-dominated union (:func:`momtsp_env.non_dominated`: values
within a relative :data:`momtsp_env.TIE_RTOL` are equal, a point tied with another is kept once) of every front
of it in the store, any method or config. Left to the store, it moves whenever a shard is added; so a store's
fronts are frozen beside it (``results/paper/cache`` -> ``results/paper/reference_fronts/``), one pair of files
per instance set:

- ``{set}.npz``: ``names (k,)``, ``offsets (k+1,)``, ``points (P, 2)`` (instance ``i``'s front is
  ``points[offsets[i]:offsets[i + 1]]``, f1 ascending);
- ``{set}.json``: when it was frozen, the sha256 of every shard it was made from, and per instance its number of
  points, its normalized HV (the set's reference point) and the shards whose points are on it.

:func:`best_known` reads the frozen fronts where they exist (the store's union where they do not), and
:func:`freeze` (``momtsp fronts``) is the one way to write them: it prints what changed.
"""

from __future__ import annotations

import datetime
import hashlib
import io
import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from momtsp_env import non_dominated, normalized_hv, standard_reference_point
from momtsp_env.atomic import atomic_write, atomic_write_text

from experiments.options import file_part
from experiments.store import Store

__all__ = ["Frozen", "frozen_dir", "union_fronts", "load_frozen", "best_known", "fronts_source", "freeze", "Change"]


def frozen_dir(store: Store) -> Path:
    """Where ``store``'s frozen fronts live: ``reference_fronts/`` beside its folder."""
    return store.root.parent / "reference_fronts"


def _files(store: Store, set_name: str) -> tuple[Path, Path]:
    """The npz and json of ``set_name``'s frozen fronts."""
    stem = frozen_dir(store) / file_part(set_name)
    return stem.with_suffix(".npz"), stem.with_suffix(".json")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def union_fronts(store: Store, set_name: str) -> tuple[dict[str, np.ndarray], dict[str, list[str]], dict[str, str]]:
    """Per instance name of ``set_name``: the non-dominated union of every front of it in ``store``; per instance
    the shards with points on that front; per shard its sha256."""
    fronts: dict[str, list[np.ndarray]] = defaultdict(list)
    owners: dict[str, list[str]] = defaultdict(list)
    shas = {}
    for shard in store.shards(set_name=set_name):
        shas[str(shard)] = _sha256(store.path(str(shard)))
        for entry in store.load(str(shard)).values():
            fronts[entry.instance].append(entry.points)
            owners[entry.instance].append(str(shard))
    best, made_by = {}, {}
    for name in sorted(fronts):
        pts = np.concatenate(fronts[name])
        keep = non_dominated(pts)
        best[name] = pts[keep]
        sizes = np.cumsum([0] + [len(f) for f in fronts[name]])
        owner = np.searchsorted(sizes, keep, side="right") - 1
        made_by[name] = sorted({owners[name][k] for k in owner})
    return best, made_by, shas


@dataclass(frozen=True)
class Frozen:
    """One set's frozen fronts: per instance name its front ``(k, 2)``; the npz file's sha256, and the json."""

    set_name: str
    fronts: dict[str, np.ndarray]
    sha256: str
    manifest: dict


def load_frozen(store: Store, set_name: str) -> Frozen | None:
    """The frozen fronts of ``set_name`` beside ``store``, None where there are none."""
    npz, meta = _files(store, set_name)
    if not npz.is_file():
        return None
    with np.load(npz, allow_pickle=False) as data:
        names, offsets, points = data["names"].tolist(), data["offsets"], data["points"]
    fronts = {name: points[offsets[i] : offsets[i + 1]] for i, name in enumerate(names)}
    manifest = json.loads(meta.read_text()) if meta.is_file() else {}
    return Frozen(set_name, fronts, _sha256(npz), manifest)


def best_known(store: Store, set_name: str) -> dict[str, np.ndarray]:
    """Per instance name of ``set_name``: its best-known front, the frozen one where ``store`` has them
    (:func:`load_frozen`), else the union of the store's fronts (:func:`union_fronts`)."""
    frozen = load_frozen(store, set_name)
    return frozen.fronts if frozen is not None else union_fronts(store, set_name)[0]


def fronts_source(store: Store, set_name: str) -> dict:
    """What :func:`best_known` read for ``set_name`` (a table's json records it): the frozen file, its sha256 and
    date, or that it took the store's union."""
    frozen = load_frozen(store, set_name)
    if frozen is None:
        return {"frozen": False, "from": str(store.root)}
    return {
        "frozen": True,
        "file": str(_files(store, set_name)[0].relative_to(store.root.parent)),  # beside the store's folder
        "sha256": frozen.sha256,
        "date": frozen.manifest.get("frozen"),
    }


@dataclass(frozen=True)
class Change:
    """What a rebuild changed in one set: instances added, dropped and whose front moved, with the change of
    their best-known front's normalized HV (new - old; None without a standard reference point)."""

    set_name: str
    added: list[str]
    dropped: list[str]
    moved: dict[str, float | None]

    def line(self) -> str:
        if not (self.added or self.dropped or self.moved):
            return f"{self.set_name}: unchanged"
        parts = [f"{len(self.added)} added", f"{len(self.dropped)} dropped", f"{len(self.moved)} moved"]
        deltas = [d for d in self.moved.values() if d is not None]
        if deltas:
            parts.append(
                f"ΔHV of the moved: max {max(deltas):+.3g}, min {min(deltas):+.3g}, mean {np.mean(deltas):+.3g}"
            )
        return f"{self.set_name}: " + ", ".join(parts)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a, b))


def freeze(store: Store, sets: list[str] | None = None, write: bool = True) -> list[Change]:
    """Rebuild the frozen fronts of ``sets`` (default: every set of ``store``) from ``store``'s union and say
    what changed against the frozen ones (every instance added where there were none); ``write=False``
    compares without writing."""
    names = sets or sorted({s.set_name for s in store.shards()})
    changes = []
    for set_name in names:
        best, made_by, shas = union_fronts(store, set_name)
        if not best:
            raise ValueError(f"{store.root} has no front of set {set_name!r} to freeze")
        old = load_frozen(store, set_name)
        before = old.fronts if old is not None else {}
        ref = standard_reference_point(set_name)
        moved = {
            k: (normalized_hv(best[k], ref) - normalized_hv(before[k], ref)) if ref is not None else None
            for k in best
            if k in before and not _same(best[k], before[k])
        }
        change = Change(set_name, sorted(set(best) - set(before)), sorted(set(before) - set(best)), moved)
        changes.append(change)
        if write and (change.added or change.dropped or change.moved or old is None):
            keys = sorted(best)
            offsets = np.cumsum([0] + [len(best[k]) for k in keys])
            buffer = io.BytesIO()
            np.savez(buffer, names=np.array(keys), offsets=offsets, points=np.concatenate([best[k] for k in keys]))
            npz, meta = _files(store, set_name)
            npz.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(npz, lambda f: f.write(buffer.getvalue()))
            manifest = {
                "set": set_name,
                "frozen": datetime.datetime.now(datetime.timezone.utc).date().isoformat(),
                "store": store.root.name,
                "rule": "the non-dominated union of every front of the instance in the store (values within a "
                "relative 1e-9 equal, kept once: momtsp_env.non_dominated)",
                "shards": shas,
                "instances": {
                    k: {
                        "points": int(len(best[k])),
                        **({"hv": normalized_hv(best[k], ref)} if ref is not None else {}),
                        "shards": made_by[k],
                    }
                    for k in keys
                },
            }
            atomic_write_text(meta, json.dumps(manifest, indent=1) + "\n")
    return changes
