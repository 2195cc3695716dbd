"""The one place solves run: a local process pool or a Ray cluster, for ``momtsp reproduce``,
``momtsp solve``, the label workers of ``momtsp train`` and the scripts.

A task is a picklable :class:`Task`; :func:`run_task` solves it through the solver interface and
returns a :class:`Done`. Backends yield results as they finish; only the driver writes the store
(:func:`solve_into`).
"""

from __future__ import annotations

import multiprocessing
import os
import socket
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
from tqdm.auto import tqdm

from momtsp_env import Instance, Situation, giant_tour

from experiments.memory import peak_rss_mib, reset_peak, rss_mib
from experiments.provenance import git_commit, solve_record
from experiments.store import Entry, Store, asdict_config

__all__ = ["Task", "Done", "run_task", "solve_into", "LocalBackend", "RayBackend", "make_backend", "usable_cores"]


@dataclass(frozen=True)
class Task:
    """One solve: ``solver`` with ``overrides`` on ``instance`` with ``seed`` (a re-plan from ``situation``
    when given); ``key`` names its cache entry."""

    key: str
    shard: str
    solver: str
    overrides: dict
    instance: Instance
    seed: int
    keep_routes: bool = False
    situation: Situation | None = None
    progress: bool = False
    """show the solver's own progress bar (one solve at a time in this process: ``momtsp solve``)"""


@dataclass
class Done:
    key: str
    shard: str
    instance: str
    seed: int
    seconds: float
    points: np.ndarray
    info: dict = field(default_factory=dict)


def run_task(task: Task) -> Done:
    """Solve ``task`` (in whatever process runs it)."""
    from solvers import get_solver, solver_config

    shows = "progress" in asdict_config(solver_config(task.solver))  # a solver of another package may have no bar
    solver = get_solver(task.solver, **{**task.overrides, **({"progress": task.progress} if shows else {})})
    solver.prepare()  # kernels compiled, models loaded: the clock measures solving
    reset, before = reset_peak(), rss_mib()
    start = time.perf_counter()
    front = solver.solve(task.instance, seed=task.seed, situation=task.situation)
    seconds = time.perf_counter() - start
    info = {k: v for k, v in front.info.items() if isinstance(v, (int, float, str, bool))}
    info.update(solve_record())
    info.update(peak_rss_mib=round(peak_rss_mib(), 1), peak_reset=reset)
    if before is not None:
        info["start_rss_mib"] = round(before, 1)  # resident when the solve began: the peak less this is its own
    if task.keep_routes:
        info["routes"] = [giant_tour(r).tolist() for r in front.routes]
    return Done(task.key, task.shard, task.instance.name, task.seed, seconds, np.asarray(front.points), info)


def _init_worker(threads: int) -> None:
    os.environ["OMP_NUM_THREADS"] = str(threads)
    try:
        import torch

        torch.set_num_threads(threads)
    except ImportError:
        pass


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity, e.g. under ``taskset``), else all of them."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # no affinity call on this platform
        return os.cpu_count() or 1


class LocalBackend:
    """A process pool of ``workers`` on this machine (each with ``usable cores // workers`` torch threads);
    one worker solves in this process."""

    def __init__(self, workers: int | None = None) -> None:
        cores = usable_cores()
        self.workers = workers or cores
        if self.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {self.workers}")
        self.threads = max(1, cores // self.workers)

    def describe(self) -> str:
        return f"local process pool, {self.workers} worker(s) x {self.threads} thread(s)"

    def run(self, tasks: Iterable[Task]) -> Iterator[Done]:
        return self.map(run_task, tasks)

    def map(self, fn, items: Iterable) -> Iterator:
        """``fn(item)`` for every item in the pool, yielded as they finish (``fn`` must be picklable)."""
        items = list(items)
        if not items:
            return
        if self.workers == 1:  # one worker: in this process (no start-up, no second numba load)
            yield from map(fn, items)
            return
        # spawn, not fork: a fork of a process whose torch/OpenMP threads already ran can deadlock.
        # Leaving the block (done, an error, or the driver stopped) terminates the workers, so no
        # solve outlives its driver.
        context = multiprocessing.get_context("spawn")
        with context.Pool(self.workers, initializer=_init_worker, initargs=(self.threads,)) as pool:
            yield from pool.imap_unordered(fn, items)


class RayBackend:
    """One Ray task per solve on a running cluster (``address``) or a local one."""

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        try:
            import ray
        except ImportError as exc:
            raise ValueError('--backend ray needs Ray: pip install -e ".[distributed]"') from exc
        self.ray = ray
        kwargs = {"ignore_reinit_error": True, "include_dashboard": False, "log_to_driver": False}
        if address:
            _check_reachable(address)
            kwargs["address"] = address
        else:  # a local cluster, on the loopback interface only
            kwargs["_node_ip_address"] = "127.0.0.1"
            if workers:
                kwargs["num_cpus"] = workers
        try:
            ray.init(**kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise ValueError(f"cannot reach the Ray cluster at {address!r}: {exc}") from exc
        self.address = address

    def describe(self) -> str:
        cpus = self.ray.cluster_resources().get("CPU", 0)
        return f"Ray cluster {self.address or '(local)'} with {cpus:g} CPUs"

    def run(self, tasks: Iterable[Task]) -> Iterator[Done]:
        return self.map(run_task, tasks)

    def map(self, fn, items: Iterable) -> Iterator:
        """``fn(item)`` as one Ray task per item, yielded as they finish."""
        remote = self.ray.remote(num_cpus=1)(fn)
        pending = [remote.remote(item) for item in items]
        while pending:
            finished, pending = self.ray.wait(pending, num_returns=1)
            for ref in finished:
                yield self.ray.get(ref)

    def close(self) -> None:
        self.ray.shutdown()


def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """Refuse a Ray ``HOST:PORT`` that takes no TCP connection within ``timeout`` seconds (before
    ``ray.init``, which would otherwise wait a long time); ``auto`` is left to Ray."""
    if address == "auto":
        return
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"--address must be HOST:PORT (as `ray start --head` prints it) or auto, got {address!r}")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        raise ValueError(
            f"cannot reach the Ray cluster at {address!r}: {exc} (start one with `ray start --head`)"
        ) from exc


def make_backend(name: str, workers: int | None, address: str | None):
    """The backend ``name`` ("local" or "ray")."""
    if name == "local":
        if address:
            raise ValueError("--address is for --backend ray")
        return LocalBackend(workers)
    if name == "ray":
        return RayBackend(address, workers)
    raise ValueError(f"unknown backend {name!r}; valid are ['local', 'ray']")


def solve_into(
    store: Store,
    tasks: list[tuple[Task, float]],
    metas: dict[str, dict],
    backend,
    *,
    desc: str,
    unit: str = "est. s",
    progress: bool = True,
) -> float:
    """Solve ``tasks`` (each with its estimated seconds) on ``backend`` and add each result to ``store``
    as it arrives (``metas``: each shard's metadata, stored with it); returns wall seconds. The bar
    counts the estimates (in ``unit``: estimated seconds move it as much as each task costs)."""
    estimate = {task.key: est for task, est in tasks}
    start = time.perf_counter()
    commit = git_commit()
    # the bar counts estimated seconds in floats: rounding each task would overrun the rounded total
    with tqdm(
        total=sum(estimate.values()),
        unit="s",
        desc=desc,
        disable=not progress or not tasks,
        bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} " + unit + " [{elapsed}<{remaining}]",
    ) as bar:
        for done in backend.run([t for t, _ in tasks]):
            info = dict(done.info, git_commit=commit)
            store.add(
                done.shard,
                Entry(done.key, done.instance, done.seed, done.seconds, done.points, info),
                metas[done.shard],
            )
            bar.update(estimate[done.key])
    return time.perf_counter() - start
