"""Solve a list of instances with one method: the engine behind ``momtsp solve`` and the table scripts.

Every solve goes through the one store and pool of ``momtsp reproduce``: tasks run on
:class:`experiments.execute.LocalBackend`, each result is added to a :class:`experiments.store.Store`
as it arrives (keyed by solver config, instance contents and seed), so an interrupted run resumes
where it stopped and a solve already in the store (also one ``momtsp reproduce`` made, given the
same cache folder) is not made again. The run's fronts, with their routes, are then written to one
``.npz`` (the run file), atomically; while a run writes a file, a second run on it is refused, and a
file holding a run of other settings or of another instance with the same name is never replaced.

Run file arrays: ``names``, ``keys``, ``contents`` (each instance's
:func:`experiments.store.instance_fingerprint`: coordinates and agent count, so that a reader pairs
instances by content, not by name), ``hv`` (normalized, per instance; NaN without a reference
point), ``seconds``, ``front_offsets`` (k+1,), ``front_points`` (K, 2), ``front_routes`` (K, n+A+1)
giant tours, ``meta`` (JSON: method, seed, config, ref) and ``provenance`` (JSON: git commit,
packages, host, CPU, GPU of the process that wrote it: :mod:`experiments.provenance`).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from momtsp_env import Instance, standard_reference_point, giant_tour, normalized_hv, open_npz, routes_from_giant_tour
from momtsp_env.atomic import atomic_write
from solvers import solver_config

from experiments.execute import LocalBackend, Task, solve_into
from experiments.store import Store, Entry, asdict_config, checkpoint_sha256, instance_fingerprint, solve_keys
from experiments.provenance import environment, solve_record

__all__ = [
    "RunResult",
    "DEFAULT_STORE",
    "run_reference_point",
    "solve_instances",
    "load_run",
    "save_run",
    "run_settings",
]

#: the store of ``momtsp solve`` when neither --store nor --out is given (scratch: git-ignored)
DEFAULT_STORE = "momtsp_runs/cache"


@dataclass
class RunResult:
    """Fronts of one method on a list of instances (same order); ``keys`` are their cache keys
    (:func:`experiments.store.task_key`: solver config, instance contents, seed), ``contents`` their
    instances' fingerprints (:func:`experiments.store.instance_fingerprint`; empty in files written before)."""

    names: list[str]
    fronts: list[np.ndarray]
    routes: list[list]
    hv: np.ndarray
    seconds: np.ndarray
    meta: dict
    keys: list[str] = field(default_factory=list)
    contents: list[str] = field(default_factory=list)


def run_reference_point(label: str, instances: list[Instance]) -> tuple[float, float] | None:
    """The paper's reference point of a run: of the standard configuration its label names
    (:func:`momtsp_env.standard_reference_point`), else of its instances' shape (``N{n}A{agents}``), else None."""
    return standard_reference_point(label) or standard_reference_point(f"N{instances[0].n}A{instances[0].n_agents}")


def save_run(path: Path, result: RunResult) -> None:
    """Write ``result`` as a run file at ``path``, atomically (the format of the module's docstring)."""
    offsets = np.cumsum([0] + [len(f) for f in result.fronts])
    points = np.concatenate(result.fronts) if result.fronts else np.zeros((0, 2))
    tours = [giant_tour(route_set) for fronts in result.routes for route_set in fronts]
    width = max((len(t) for t in tours), default=0)
    tour_arr = np.full((len(tours), width), -1, dtype=np.int32)
    for i, t in enumerate(tours):
        tour_arr[i, : len(t)] = t
    arrays = {
        "names": np.array(result.names),
        "keys": np.array(result.keys),
        "contents": np.array(result.contents),
        "hv": result.hv,
        "seconds": result.seconds,
        "front_offsets": offsets,
        "front_points": points,
        "front_routes": tour_arr,
        "meta": np.array(json.dumps(result.meta)),
        "provenance": np.array(json.dumps({**environment(), **solve_record()})),
    }
    atomic_write(path, lambda f: np.savez(f, **arrays))


def load_run(path: str | os.PathLike) -> RunResult:
    """Read a run file written by :func:`solve_instances` (a damaged file is an error naming it)."""
    try:
        return _load_run(path)
    except (KeyError, IndexError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise ValueError(
            f"{path}: not a readable run file ({type(exc).__name__}: {exc}); move it away to start over"
        ) from exc


def _load_run(path: str | os.PathLike) -> RunResult:
    with open_npz(path, "run file") as data:
        off = data["front_offsets"]
        pts = data["front_points"]
        tours = data["front_routes"]
        meta = json.loads(str(data["meta"]))
        fronts = [pts[off[i] : off[i + 1]] for i in range(len(off) - 1)]
        sets = [routes_from_giant_tour(t[t >= 0], int((t == 0).sum()) - 1) for t in tours]
        routes = [sets[off[i] : off[i + 1]] for i in range(len(off) - 1)]
        keys = list(data["keys"].tolist()) if "keys" in data else []
        contents = list(data["contents"].tolist()) if "contents" in data else []
        return RunResult(
            list(data["names"].tolist()),
            fronts,
            routes,
            data["hv"].copy(),
            data["seconds"].copy(),
            meta,
            keys,
            contents,
        )


def solve_instances(
    method: str,
    instances: list[Instance],
    *,
    label: str,
    seed: int = 0,
    overrides: dict | None = None,
    ref: tuple[float, float] | None = None,
    store: str | os.PathLike = DEFAULT_STORE,
    out: str | os.PathLike | None = None,
    workers: int = 1,
    progress: bool = True,
) -> RunResult:
    """Solve every instance of the set ``label`` (seed ``seed + i`` for instance ``i``) into the store
    ``store`` (solves it holds are reused), score each front, write the run file ``out``."""
    overrides = dict(overrides or {})
    meta = run_settings(method, seed, overrides, ref)
    config = meta["config"]
    shard, keys, shard_meta = solve_keys(method, config, label, instances, first_seed=seed)
    path = Path(out) if out else None
    with _exclusive(path):
        if path is not None and path.exists():
            _check_replaceable(path, meta, instances, keys)
        cache = Store(store)
        held = cache.load(shard)
        # one worker solves in this process: the solver's own bar shows under the instances' bar
        bar = progress and workers == 1
        tasks = [
            (Task(key, shard, method, overrides, inst, seed + i, keep_routes=True, progress=bar), 1.0)
            for i, (inst, key) in enumerate(zip(instances, keys))
            if key not in held or "routes" not in held[key].info
        ]  # one made without routes is made again
        solve_into(
            cache, tasks, {shard: shard_meta}, LocalBackend(workers), desc=method, unit="instances", progress=progress
        )
        held = cache.load(shard)
        result = _result(instances, [held[k] for k in keys], keys, ref, meta)
        if path is not None:
            save_run(path, result)
        return result


def run_settings(method: str, seed: int, overrides: dict | None, ref: tuple[float, float] | None) -> dict:
    """What a run file's ``meta`` records of a run's settings (method, first seed, full config, reference
    point, the checkpoint's contents); a run file holds one such set (the default file names carry their
    digest)."""
    config = asdict_config(solver_config(method, **dict(overrides or {})))
    meta = {"method": method, "seed": seed, "config": config, "ref": list(ref) if ref else None}
    if config.get("checkpoint"):  # new weights at the same path are other settings
        meta["checkpoint_sha256"] = checkpoint_sha256(config)
    return meta


def _result(instances: list[Instance], entries: list[Entry], keys: list[str], ref, meta: dict) -> RunResult:
    routes = [
        [routes_from_giant_tour(t, inst.n_agents) for t in e.info["routes"]] for inst, e in zip(instances, entries)
    ]
    hv = np.array([normalized_hv(e.points, ref) if ref else float("nan") for e in entries])
    return RunResult(
        [inst.name for inst in instances],
        [e.points for e in entries],
        routes,
        hv,
        np.array([e.seconds for e in entries]),
        meta,
        list(keys),
        [instance_fingerprint(inst) for inst in instances],
    )


@contextlib.contextmanager
def _exclusive(path: Path | None):
    """Hold an exclusive lock on ``path``'s lock file for the whole run: a second run on the same
    file is refused at once instead of overwriting the first one's results."""
    if path is None:
        yield
        return
    if path.is_dir():
        raise ValueError(f"--out {path} is a folder; give the result file's path (e.g. {path / 'run.npz'})")
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(f".{path.name}.lock"), "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(
                f"{path} is being written by another run right now; wait for it or choose another --out"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _check_replaceable(path: Path, meta: dict, instances: list[Instance], keys: list[str]) -> None:
    """Refuse to replace the run file ``path`` unless it holds a run of the same settings on a beginning
    of the same instances, instance by instance of the same contents (coordinates and agent count)."""
    done = load_run(path)
    if done.meta != json.loads(json.dumps(meta)):
        raise ValueError(f"{path} holds a run with other settings ({done.meta}); remove it or choose another --out")
    if done.names != [inst.name for inst in instances[: len(done.names)]]:
        raise ValueError(f"{path} holds other instances ({done.names[:3]}...); remove it or choose another --out")
    for name, old, new in zip(done.names, done.keys or [None] * len(done.names), keys):
        if old != new:
            raise ValueError(
                f"{path} holds a front of another {name!r} (its coordinates or agent count differ, or the "
                f"file predates content keys); remove it or choose another --out"
            )
