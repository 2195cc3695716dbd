"""The one solve store (``momtsp reproduce``'s cache, ``momtsp solve``'s store): one entry per (method,
full config, checkpoint contents, instance contents, seed), kept in one shard file per (method config,
instance set).

Entries hold what every artefact needs: the front's objective vectors (replayed through the env by
the solver interface), seconds and solver info (with the routes as giant tours where the caller
asked for them). The driver is the only writer: each write takes an
exclusive ``flock`` on the shard, reloads it, adds the entry and replaces the file atomically, so
two drivers on one cache never lose each other's entries and a killed driver loses at most what
was in flight.

Shard file (``.npz``): ``keys (k,)``, ``instances (k,)``, ``seeds (k,)``, ``seconds (k,)``,
``offsets (k+1,)``, ``points (K, 2)`` and ``meta`` (JSON: method, config, checkpoint sha256, and per
entry the solver info).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from momtsp_env import Instance, Situation, non_dominated
from momtsp_env.atomic import atomic_write

__all__ = [
    "Entry",
    "Store",
    "ShardName",
    "task_key",
    "key_config",
    "instance_fingerprint",
    "config_fingerprint",
    "asdict_config",
    "checkpoint_sha256",
    "solve_keys",
    "shard_safe",
    "situation_fingerprint",
]


def instance_fingerprint(instance: Instance) -> str:
    """sha256 of an instance's coordinates and agent count (its name does not count)."""
    digest = hashlib.sha256(np.ascontiguousarray(instance.coords, dtype=np.float64).tobytes())
    digest.update(str(instance.n_agents).encode())
    return digest.hexdigest()


def situation_fingerprint(situation: Situation | None) -> str:
    """sha256 of what a re-plan starts from (every field of a :class:`momtsp_env.Situation`); "" for a fresh plan."""
    if situation is None:
        return ""
    digest = hashlib.sha256(instance_fingerprint(situation.instance).encode())
    for array in (situation.node, situation.point, situation.travelled, situation.failed):
        digest.update(np.ascontiguousarray(array).tobytes())
    digest.update(json.dumps([situation.executed, situation.added, situation.planned]).encode())
    return digest.hexdigest()


def config_fingerprint(solver: str, config: dict, checkpoint_sha256: str | None) -> str:
    """sha256 of what a solver computes with: registry name, full config, checkpoint contents (a
    checkpoint counts by its sha256, not its path: the same file in another clone is the same solve)."""
    if checkpoint_sha256 is not None:
        config = {k: v for k, v in config.items() if k != "checkpoint"}
    config = without_later_fields(solver, config)
    text = json.dumps(
        {"solver": solver, "config": config, "checkpoint": checkpoint_sha256}, sort_keys=True, default=str
    )
    return hashlib.sha256(text.encode()).hexdigest()


def without_later_fields(solver: str, config: dict) -> dict:
    """``config`` without the fields its class added after results were cached (``LATER_FIELDS``) where they
    hold the value that computes as before they existed: older cache entries stay the same solves."""
    from solvers import solver_config

    try:
        later = getattr(type(solver_config(solver)), "LATER_FIELDS", {})
    except ValueError:  # not a registered solver (refused where the plan is built)
        return config
    return {k: v for k, v in config.items() if not (k in later and v == later[k])}


def key_config(solver: str, config: dict, n: int | None) -> dict:
    """The config a solve of instances of ``n`` targets (None: of several sizes) is keyed by: a "scaled"
    evolutionary budget as the "paper" budget that computes the same, and a ``crossover="auto"`` as the crossover
    it runs (:func:`solvers.stop.as_paper_budget`), so that a default run shares the cached solves of the paper's
    counts; any other config as it is."""
    if config.get("budget") != "scaled" and config.get("crossover") != "auto":
        return config
    from solvers import solver_config
    from solvers.stop import as_paper_budget

    return asdict_config(as_paper_budget(solver_config(solver, **config), n))


def task_key(config_fp: str, instance: Instance, seed: int, situation: Situation | None = None) -> str:
    """The cache key of one solve (of a re-plan from ``situation`` when given)."""
    text = f"{config_fp}:{instance_fingerprint(instance)}:{seed}"
    if situation is not None:
        text += f":{situation_fingerprint(situation)}"
    return hashlib.sha256(text.encode()).hexdigest()[:32]


@dataclass
class Entry:
    """One cached solve."""

    key: str
    instance: str
    seed: int
    seconds: float
    points: np.ndarray
    info: dict = field(default_factory=dict)


def _front_only(entry: Entry) -> Entry:
    """``entry`` with only its non-dominated points (ties kept once, :func:`momtsp_env.non_dominated`), in
    their stored order, and the routes of those (``info["routes"]``): entries stored before every front was
    filtered held tie-dominated points, which count nothing in the HV."""
    keep = np.sort(non_dominated(entry.points)) if len(entry.points) else np.zeros(0, dtype=np.int64)
    if len(keep) == len(entry.points):
        return entry
    info = dict(entry.info)
    if isinstance(info.get("routes"), list) and len(info["routes"]) == len(entry.points):
        info["routes"] = [info["routes"][i] for i in keep]
    return dataclasses.replace(entry, points=entry.points[keep], info=info)


@dataclass(frozen=True)
class ShardName:
    """The one shard name format: ``{solver}__{set}__{first 12 hex digits of the config fingerprint}``."""

    solver: str
    set_name: str
    config: str

    def __str__(self) -> str:
        return f"{self.solver}__{self.set_name}__{self.config}"

    @classmethod
    def make(cls, solver: str, set_name: str, fingerprint: str) -> ShardName:
        return cls(solver, set_name, fingerprint[:12])

    @classmethod
    def parse(cls, stem: str) -> ShardName:
        parts = stem.split("__")
        if len(parts) != 3:
            raise ValueError(f"{stem!r} is not a shard name (solver__set__config)")
        return cls(*parts)


#: what reading a damaged shard raises: unreadable, truncated (a zip without its directory, a cut
#: member), random bytes, a missing array
_DAMAGED = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile)


def _damaged(path: Path, exc: Exception) -> ValueError:
    return ValueError(
        f"{path}: not a readable cache shard ({type(exc).__name__}: {exc}); move it away to recompute its entries"
    )


class Store:
    """A folder of shards; ``shard`` names one (method config, instance set)."""

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)

    def shards(
        self, solver: str | None = None, set_name: str | None = None, config: str | None = None
    ) -> list[ShardName]:
        """The shards present, those of ``solver`` / ``set_name`` / ``config`` where given."""
        names = []
        for path in sorted(self.root.glob("*__*__*.npz")):
            name = ShardName.parse(path.stem)
            if (
                (solver or name.solver) == name.solver
                and (set_name or name.set_name) == name.set_name
                and (config or name.config) == name.config
            ):
                names.append(name)
        return names

    def path(self, shard: str) -> Path:
        return self.root / f"{shard}.npz"

    def load(self, shard: str) -> dict[str, Entry]:
        """Entries of ``shard`` by key (empty if the shard does not exist)."""
        path = self.path(shard)
        if not path.exists():
            return {}
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                off, points = data["offsets"], data["points"]  # each data[...] reads the array again
                return {
                    str(k): _front_only(
                        Entry(
                            str(k),
                            str(name),
                            int(seed),
                            float(sec),
                            points[off[i] : off[i + 1]].copy(),
                            meta["info"][i],
                        )
                    )
                    for i, (k, name, seed, sec) in enumerate(
                        zip(data["keys"], data["instances"], data["seeds"], data["seconds"])
                    )
                }
        except _DAMAGED as exc:
            raise _damaged(path, exc) from exc

    def meta(self, shard: str) -> dict:
        """The metadata ``shard`` was written with (method, set, config, checkpoint sha256), without the
        per-entry info."""
        try:
            with np.load(self.path(shard), allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
        except _DAMAGED as exc:
            raise _damaged(self.path(shard), exc) from exc
        meta.pop("info", None)
        return meta

    def move(self, shard: str, new: str, entries: list[Entry]) -> None:
        """Replace ``shard`` by ``new`` holding ``entries`` (new keys of the same solves) beside what ``new``
        already holds; the new one is written before the old one is removed."""
        meta = self.meta(shard)
        with self._locked(new):
            held = self.load(new)
            held.update({e.key: e for e in entries})
            self._write(new, list(held.values()), meta)
        self.path(shard).unlink()

    @contextlib.contextmanager
    def _locked(self, shard: str):
        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / f".{shard}.lock", "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def add(self, shard: str, entry: Entry, meta: dict) -> None:
        """Add ``entry`` to ``shard`` (``meta``: the shard's method and config, stored once)."""
        with self._locked(shard):
            entries = self.load(shard)
            entries[entry.key] = entry
            self._write(shard, list(entries.values()), meta)

    def _write(self, shard: str, entries: list[Entry], meta: dict) -> None:
        offsets = np.cumsum([0] + [len(e.points) for e in entries])
        arrays = {
            "keys": np.array([e.key for e in entries]),
            "instances": np.array([e.instance for e in entries]),
            "seeds": np.array([e.seed for e in entries], dtype=np.int64),
            "seconds": np.array([e.seconds for e in entries], dtype=np.float64),
            "offsets": offsets,
            "points": np.concatenate([e.points for e in entries]) if entries else np.zeros((0, 2)),
            "meta": np.array(json.dumps(dict(meta, info=[e.info for e in entries]), default=str)),
        }
        atomic_write(self.path(shard), lambda f: np.savez_compressed(f, **arrays))


def asdict_config(config) -> dict:
    """A solver config as a JSON-able dict, without display-only fields."""
    data = dataclasses.asdict(config)
    data.pop("progress", None)
    return json.loads(json.dumps(data, default=str))


def checkpoint_sha256(config: dict) -> str | None:
    """sha256 of the model file a solve computes with, else None: the ``checkpoint`` a model-based solver's
    config names, or the default checkpoint of the solver its ``init`` warm-starts from (an MOEA from
    ``camo-ls``); new weights at the same path are another run."""
    path = config.get("checkpoint")
    if not path and config.get("init"):
        from solvers import available_solvers, solver_config

        if config["init"] in available_solvers():
            path = getattr(solver_config(config["init"]), "checkpoint", None)
    return hashlib.sha256(Path(path).read_bytes()).hexdigest() if path else None


def shard_safe(label: str) -> str:
    """``label`` as the set part of a shard name: the one file-name rule
    (:func:`experiments.options.file_part`), with ``_`` as ``-`` too, so that a site's file name can
    break neither the folder nor the ``__`` separators."""
    from experiments.options import file_part

    return file_part(label).replace("_", "-")


def solve_keys(
    solver: str,
    config: dict,
    set_name: str,
    instances: list[Instance],
    first_seed: int = 0,
    situations: list[Situation] | None = None,
) -> tuple[str, list[str], dict]:
    """The identity of solving ``instances`` (re-planning ``situations`` of them, when given) with
    ``solver``'s full ``config``, instance ``i`` with seed ``first_seed + i``: the shard name, the
    per-instance keys and the shard's metadata."""
    sha = checkpoint_sha256(config)
    sizes = {inst.n for inst in instances}
    fp = config_fingerprint(solver, key_config(solver, config, sizes.pop() if len(sizes) == 1 else None), sha)
    shard = str(ShardName.make(solver, shard_safe(set_name), fp))
    states = situations if situations is not None else [None] * len(instances)
    keys = [task_key(fp, inst, first_seed + i, state) for i, (inst, state) in enumerate(zip(instances, states))]
    return shard, keys, {"solver": solver, "set": set_name, "config": config, "checkpoint_sha256": sha}
