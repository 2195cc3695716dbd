"""Solve a set of instances with one method and keep the fronts: the engine behind ``momtsp solve``
and the table scripts.

Results go to one ``.npz`` per run, rewritten atomically after every instance; a run that is
started again with the same file, method, seed and config skips the instances already done (so an
interrupted experiment resumes where it stopped). Instances are identified by contents, as in the
reproduce cache (``keys``: :func:`experiments.cache.task_key`): a file whose instance has the same
name but other coordinates or agents is refused, never reused. Instances run in parallel on
:class:`experiments.backends.LocalBackend`, the pool of ``momtsp reproduce``.

File arrays: ``names``, ``keys``, ``hv`` (normalized, per instance; NaN without a reference point),
``seconds``, ``front_offsets`` (k+1,), ``front_points`` (K, 2), ``front_routes`` (K, n+A+1) giant
tours, ``meta`` (JSON: method, seed, config, ref) and ``provenance`` (JSON: git commit, packages,
host, CPU, GPU of the process that wrote it: :mod:`experiments.provenance`).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import zipfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from momtsp_env import REFERENCE_POINTS, Instance, giant_tour, normalized_hv, open_npz, routes_from_giant_tour
from momtsp_env.atomic import atomic_write
from solvers import ParetoSet, get_solver

from .backends import LocalBackend
from .cache import asdict_config, checkpoint_sha256, config_fingerprint, task_key
from .provenance import environment, solve_record

__all__ = ["RunResult", "standard_reference_point", "solve_instances", "load_run"]


@dataclass
class RunResult:
    """Fronts of one method on a list of instances (same order); ``keys`` are their cache keys
    (:func:`experiments.cache.task_key`: solver config, instance contents, seed)."""

    names: list[str]
    fronts: list[np.ndarray]
    routes: list[list]
    hv: np.ndarray
    seconds: np.ndarray
    meta: dict
    keys: list[str] = field(default_factory=list)


def standard_reference_point(label: str, instances: list[Instance]) -> tuple[float, float] | None:
    """The paper's reference point for a standard configuration (``N20A2``...), else ``None``."""
    key = f"N{instances[0].n}A{instances[0].n_agents}"
    return REFERENCE_POINTS.get(label.split("_")[0], REFERENCE_POINTS.get(key))


def _solve_one(args) -> tuple[int, ParetoSet, float]:
    index, method, overrides, instance, seed = args
    solver = get_solver(method, **{**overrides, "progress": False})
    start = time.perf_counter()
    result = solver.solve(instance, seed=seed)
    return index, result, time.perf_counter() - start


def _save(path: Path, result: RunResult) -> None:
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
        raise ValueError(f"{path}: not a readable run file ({type(exc).__name__}: {exc}); move it away to start over") from exc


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
        return RunResult(list(data["names"].tolist()), fronts, routes, data["hv"].copy(), data["seconds"].copy(), meta,
                         keys)


def solve_instances(
    method: str,
    instances: list[Instance],
    *,
    seed: int = 0,
    overrides: dict | None = None,
    ref: tuple[float, float] | None = None,
    out: str | os.PathLike | None = None,
    workers: int = 1,
    progress: bool = True,
) -> RunResult:
    """Solve every instance (seed ``seed + i`` for instance ``i``), score it, save after each one."""
    overrides = dict(overrides or {})
    config = asdict_config(get_solver(method, **overrides).config)
    meta = {"method": method, "seed": seed, "config": config, "ref": list(ref) if ref else None}
    sha = checkpoint_sha256(config)
    if config.get("checkpoint"):
        meta["checkpoint_sha256"] = sha
    fp = config_fingerprint(method, config, sha)
    keys = [task_key(fp, inst, seed + i) for i, inst in enumerate(instances)]
    result = RunResult([], [], [], np.zeros(0), np.zeros(0), meta)
    path = Path(out) if out else None
    with _exclusive(path):
        return _solve(method, instances, keys, seed, overrides, ref, path, workers, progress, meta, result)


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
            raise ValueError(f"{path} is being written by another run right now; wait for it or choose another --out") from None
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _solve(method, instances, keys, seed, overrides, ref, path, workers, progress, meta, result) -> RunResult:
    if path is not None and path.exists():
        result = _resumable(path, meta, instances, keys)
    todo = list(range(len(result.names), len(instances)))
    jobs = [(i, method, overrides, instances[i], seed + i) for i in todo]
    bar = tqdm(total=len(instances), initial=len(result.names), desc=method, disable=not progress)
    arrived: dict[int, tuple[ParetoSet, float]] = {}
    outputs = LocalBackend(workers).map(_solve_one, jobs) if workers > 1 else map(_solve_one, jobs)
    try:
        for i, front, seconds in outputs:  # the pool's order; kept in instance order
            arrived[i] = (front, seconds)
            while len(result.names) in arrived:
                j = len(result.names)
                front, seconds = arrived.pop(j)
                result.names.append(instances[j].name)
                result.keys.append(keys[j])
                result.fronts.append(front.points)
                result.routes.append(front.routes)
                result.hv = np.append(result.hv, normalized_hv(front.points, ref) if ref else float("nan"))
                result.seconds = np.append(result.seconds, seconds)
                if path is not None:
                    _save(path, result)
                bar.update(1)
    finally:
        bar.close()
    return result


def _resumable(path: Path, meta: dict, instances: list[Instance], keys: list[str]) -> RunResult:
    """The run in ``path`` when it is this run's beginning: the same settings and, instance by
    instance, the same contents (an instance is identified by its coordinates and agent count, not
    its name, so a moved point or another agent count is not given the old front)."""
    done = load_run(path)
    if done.meta != json.loads(json.dumps(meta)):
        raise ValueError(f"{path} holds a run with other settings ({done.meta}); remove it or choose another --out")
    if done.names != [inst.name for inst in instances[: len(done.names)]]:
        raise ValueError(f"{path} holds other instances ({done.names[:3]}...); remove it or choose another --out")
    for name, old, new in zip(done.names, done.keys or [None] * len(done.names), keys):
        if old != new:
            raise ValueError(f"{path} holds a front of another {name!r} (its coordinates or agent count differ, or the "
                             f"file predates content keys); remove it or choose another --out")
    return done
