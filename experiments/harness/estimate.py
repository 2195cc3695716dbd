"""What a plan has left to solve and how long it will take: per cell the cached entries, the
remaining tasks, and their seconds estimated from the cache's own measurements (else built-in rates).
"""

from __future__ import annotations

import numpy as np

from momtsp_env import STANDARD_DATASETS
from solvers.stop import LIMIT_SLACK

from experiments.execute import Task
from experiments.harness.plan import Cell, Plan
from experiments.provenance import cpu_model
from experiments.speed import normalised_seconds, speed_index
from experiments.store import ShardName, without_later_fields

__all__ = ["BUILTIN_RATES", "builtin_rate", "todo", "describe"]

#: seconds per instance on this project's 2-core machine (one core) at n = 20 and n = 100 (measured:
#: results/moea, results/camo, results/reference), for estimates before the cache has measured a
#: (solver, set); other n by the power law through the two points
BUILTIN_RATES = {
    "nsga2": (8.5, 12.0),
    "nsga3": (9.0, 12.0),
    "moead": (8.0, 14.0),
    "mogls": (3.7, 7.0),
    "exact": (0.9, 0.9),
    "reference": (32.0, 38.0),
    "camo": (0.3, 6.8),
    "camo-ia": (2.2, 52.0),
    "camo-ls": (0.4, 8.0),
    "camo-ia-ls": (2.3, 54.0),
    "mo-parco": (0.3, 6.0),
}


def builtin_power(solver: str) -> float:
    """The exponent of :data:`BUILTIN_RATES`' power law in n through its two points."""
    s20, s100 = BUILTIN_RATES.get(solver, (2.0, 10.0))
    return float(np.log(s100 / s20) / np.log(5.0))


def builtin_rate(solver: str, n: int) -> float:
    """:data:`BUILTIN_RATES` at ``n`` nodes (10 s at n = 100 for an unknown solver)."""
    return float(BUILTIN_RATES.get(solver, (2.0, 10.0))[0] * (n / 20) ** builtin_power(solver))


def _seconds(plan: Plan, shard: str) -> list[float]:
    """Seconds the cached solves in ``shard`` would take here: those timed with a speed index scaled by
    it and this process's (:mod:`experiments.speed`); without an index, those that ran on this machine's
    CPU model, else all of them (the same config took 0.85-3.6x as long on one of this project's
    machines as on another)."""
    entries = plan.cache.load(shard).values()
    indexed = [r for e in entries if (r := normalised_seconds(e.seconds, e.info)) is not None]
    if indexed:
        here_speed = speed_index()
        return [s / here_speed for s in indexed]
    cpu = cpu_model()
    here = [e.seconds for e in entries if e.info.get("cpu") == cpu]
    return here or [e.seconds for e in entries]


def _solver_rate(plan: Plan, solver: str, set_name: str, n: int, config: dict | None = None) -> float:
    """Mean seconds per instance of the cached solves of ``solver`` on ``set_name``: of the configs that
    differ from ``config`` in the checkpoint alone where the cache has any (another snapshot of the same
    model, decoded the same way), else of every config; else the built-in rate at ``n`` nodes."""
    shards = plan.cache.shards(solver, set_name)
    if config is not None:
        alike = [
            s for s in shards if _but_checkpoint(plan.cache.meta(str(s)).get("config", {})) == _but_checkpoint(config)
        ]
        shards = alike or shards
    measured = [t for s in shards for t in _seconds(plan, str(s))]
    return sum(measured) / len(measured) if measured else builtin_rate(solver, n)


def _but_checkpoint(config: dict) -> dict:
    return {k: v for k, v in config.items() if k != "checkpoint"}


def _scaled_rate(plan: Plan, cell: Cell, n: int) -> float | None:
    """Seconds per instance of ``cell``'s config at ``n`` nodes from its own solves on the other standard
    sets: the power law in n fitted to their means (least squares in log-log; through one set, the
    built-in exponent); ``None`` when the config has run on no other standard set."""
    points = []
    for shard in _same_config(plan, cell):
        seconds = _seconds(plan, str(shard))
        if shard.set_name != cell.set_name and shard.set_name in STANDARD_DATASETS and seconds:
            points.append((STANDARD_DATASETS[shard.set_name].n, sum(seconds) / len(seconds)))
    if not points:
        return None
    log_n, log_s = np.log([p[0] for p in points]), np.log([p[1] for p in points])
    if len(set(log_n)) > 1:
        power, offset = np.polyfit(log_n, log_s, 1)
    else:
        power = builtin_power(cell.method.solver)
        offset = log_s.mean() - power * log_n[0]
    return float(np.exp(offset + power * np.log(n)))


def _same_config(plan: Plan, cell: Cell) -> list[ShardName]:
    """The shards of ``cell``'s solver and config on every set: its fingerprint's; for a "scaled" MOEA budget,
    whose key differs with n beyond 100 targets (:func:`experiments.store.key_config`), the shards written with
    the same config as asked for (the rows above 100 targets, where the local search deepens with n; below, the
    default shares the paper's shard, whose rate does not grow so)."""
    fp, solver = ShardName.parse(cell.shard).config, cell.method.solver
    if cell.meta["config"].get("budget") != "scaled":
        return plan.cache.shards(solver, config=fp)
    asked = without_later_fields(solver, cell.meta["config"])
    return [
        shard
        for shard in plan.cache.shards(solver)
        if shard.config == fp or without_later_fields(solver, plan.cache.meta(str(shard)).get("config", {})) == asked
    ]


def _rate(plan: Plan, cell: Cell, rates: dict) -> float:
    """Estimated seconds per instance of ``cell``: the mean of its own cached solves, else the power law
    in n through the same config's solves on the other sets, else the mean of the same solver's other
    configs on that set (else the built-in rate); capped for a run under ``time_limit`` at that limit or
    its warm start's own rate, whichever is longer (the limit counts the warm start)."""
    if cell.shard not in rates:
        own = _seconds(plan, cell.shard)
        if own:
            rates[cell.shard] = sum(own) / len(own)
        else:
            n = cell.instances[0].n if cell.instances else 100
            rate = _scaled_rate(plan, cell, n)
            if rate is None:
                rate = _solver_rate(plan, cell.method.solver, cell.set_name, n, cell.meta["config"])
            limit, init = cell.meta["config"].get("time_limit"), cell.meta["config"].get("init")
            if limit is not None:
                warm = _solver_rate(plan, init, cell.set_name, n) if init else 0.0
                rate = min(rate, LIMIT_SLACK * max(limit, warm))
            rates[cell.shard] = rate
    return rates[cell.shard]


def _untimed(entry) -> bool:
    """A cached solve made before the speed index (its seconds cannot be normalised)."""
    return normalised_seconds(entry.seconds, entry.info) is None


def todo(plan: Plan, retime: bool = False) -> list[tuple[Task, float]]:
    """The tasks not in the cache yet, with their estimated seconds; with ``retime`` also the cached solves
    made before the speed index (solved again: same seeds, and their entries replaced)."""
    rates: dict = {}
    out = []
    for cell in plan.cells:
        if cell.status is not None:
            continue
        done = plan.cached(cell)
        rate = _rate(plan, cell, rates)
        for i, (inst, key) in enumerate(zip(cell.instances, cell.keys)):
            if key not in done or (retime and _untimed(done[key])):
                task = Task(
                    key,
                    cell.shard,
                    cell.method.solver,
                    cell.solver_overrides,
                    inst,
                    cell.method.first_seed + i,
                    keep_routes=plan.artefact.keep_routes,
                    situation=cell.situations[i] if cell.situations is not None else None,
                )
                out.append((task, rate))
    return out


def describe(plan: Plan, workers: int, retime: bool = False) -> str:
    """The ``--dry-run`` text: per cell the instances planned, cached and to run (with ``retime``, the
    cached ones made before the speed index among them), and the estimate."""
    rates: dict = {}
    lines = [
        f"{plan.artefact.name}: {plan.artefact.title}",
        f"{'method':<22} {'set':<14} {'planned':>7} {'cached':>6} {'to run':>6} {'est. s':>9}  note",
    ]
    total = 0.0
    for cell in plan.cells:
        if cell.status is not None:
            lines.append(f"{cell.method.label:<22} {cell.set_name:<14} {'':>7} {'':>6} {'':>6} {'':>9}  {cell.status}")
            continue
        done = plan.cached(cell)
        left = sum(1 for k in cell.keys if k not in done or (retime and _untimed(done[k])))
        est = left * _rate(plan, cell, rates)
        total += est
        cached = sum(1 for k in cell.keys if k in done)
        lines.append(
            f"{cell.method.label:<22} {cell.set_name:<14} {len(cell.keys):>7} {cached:>6} {left:>6} {est:>9.0f}"
        )
    lines.append(
        f"estimated remaining: {total:.0f} s of one core, about {total / max(1, workers) / 60:.1f} min with {workers} worker(s)"
    )
    return "\n".join(lines)
