"""``momtsp reproduce ARTEFACT``: every table and figure of the CAMO paper (and the anytime plot
beyond it) by one command, resumable, on local workers or a Ray cluster.

    momtsp reproduce table1 [--limit K] [--workers W] [--backend local|ray] [--address ADDR]
                            [--out results/paper] [--dry-run] [--cached-only] [--methods LABEL ...]
                            [--sets NAME ...] [--set FIELD=VALUE ...] [--tsplib-dir DIR] [--fronts FILE]

ARTEFACT is one of table1 table2 table3 table4 ablation routes anytime learning all. The plan is every
(method, instance set, instance) of the artefact (:mod:`experiments.artefacts`); what the cache in
``OUT/cache`` already holds is not solved again, so a run that was killed resumes where it stopped
and a rerun gives the same tables; ``--cached-only`` writes the tables from what the cache holds (each
row says how many instances it measured) without solving. ``--dry-run`` prints the plan, what is cached, and the remaining
time estimated from the measured per-instance rates of the cache (or built-in rates of this
machine). Every solve goes through ``solvers.get_solver`` (instance ``i`` of a set gets seed
``i``), and every front is scored by ``momtsp_env.hv`` with the paper's reference points.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from momtsp_env import STANDARD_DATASETS, Instance
from solvers import available_solvers, solver_config

from .artefacts import ARTEFACTS, CHECKPOINTS, TABLE3_EXTRA, Artefact, Method
from .backends import Done, Task, make_backend, usable_cores
from .options import parse_set, read_fronts, resolve_instances
from .provenance import cpu_model, git_commit
from .cache import Cache, Entry, ShardName, asdict_config, checkpoint_sha256, config_fingerprint, task_key

__all__ = ["Cell", "Plan", "build_plan", "execute", "add_arguments", "run", "TSPLIB_ENV"]

#: the environment variable naming the TSPLIB folder when --tsplib-dir is not given (Table III)
TSPLIB_ENV = "MOMTSP_TSPLIB_DIR"

#: seconds per instance on this project's 2-core machine (one core) at n = 20 and n = 100 (measured:
#: results/moea, results/camo, results/reference), for estimates before the cache has measured a
#: (solver, set); other n by the power law through the two points
BUILTIN_RATES = {"nsga2": (8.5, 12.0), "nsga3": (9.0, 12.0), "moead": (8.0, 14.0), "mogls": (3.7, 7.0),
                 "exact": (0.9, 0.9), "reference": (32.0, 38.0), "camo": (0.3, 6.8), "camo-ia": (2.2, 52.0),
                 "camo-ls": (0.4, 8.0), "camo-ia-ls": (2.3, 54.0), "mo-parco": (0.3, 6.0)}


def builtin_power(solver: str) -> float:
    """The exponent of :data:`BUILTIN_RATES`' power law in n through its two points."""
    s20, s100 = BUILTIN_RATES.get(solver, (2.0, 10.0))
    return float(np.log(s100 / s20) / np.log(5.0))


def builtin_rate(solver: str, n: int) -> float:
    """:data:`BUILTIN_RATES` at ``n`` nodes (10 s at n = 100 for an unknown solver)."""
    return float(BUILTIN_RATES.get(solver, (2.0, 10.0))[0] * (n / 20) ** builtin_power(solver))


@dataclass
class Cell:
    """One (method, set) of a plan: its instances and their cache keys, or why it cannot run."""

    method: Method
    set_name: str
    instances: list[Instance] = field(default_factory=list)
    keys: list[str] = field(default_factory=list)
    shard: str = ""
    solver_overrides: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    status: str | None = None
    """None when it can run, else the reason (shown in the table's row)"""


@dataclass
class Plan:
    artefact: Artefact
    cells: list[Cell]
    cache: Cache

    def cached(self, cell: Cell) -> dict[str, Entry]:
        return self.cache.load(cell.shard) if cell.shard else {}


def _methods(artefact: Artefact, labels: list[str] | None) -> tuple[Method, ...]:
    """The artefact's methods, or those named by ``--methods`` (table3 takes any table method)."""
    if not labels:
        return artefact.methods
    pool = {m.label: m for m in artefact.methods}
    if artefact.name == "table3":
        pool = {**TABLE3_EXTRA, **pool}
    unknown = [label for label in labels if label not in pool]
    if unknown:
        raise ValueError(f"{artefact.name} has no method(s) {unknown}; valid are {sorted(pool)}")
    return tuple(pool[label] for label in labels)


def _check_set_fields(sets, chosen: tuple[Method, ...], registered: set[str], artefact: str) -> None:
    """Refuse a ``--set`` that no planned method would use: an unknown solver prefix, or a field no
    planned method's config has (a misspelt field would otherwise leave the default budget running)."""
    fields = {f for m in chosen if m.solver in registered for f in asdict_config(solver_config(m.solver))}
    for solver, name, _ in sets:
        if solver is not None and solver not in registered:
            raise ValueError(f"--set {solver}.{name}: there is no solver {solver!r}; valid are {sorted(registered)}")
        if solver is None and name not in fields:
            raise ValueError(f"--set {name}: no method of {artefact} has a config field {name!r}; valid are {sorted(fields)}")


def build_plan(
    artefact: Artefact,
    *,
    out: Path,
    limit: int | None = None,
    methods: list[str] | None = None,
    set_names: list[str] | None = None,
    overrides: list[str] = (),
    tsplib_dir: str | Path | None = None,
) -> Plan:
    """Every cell of ``artefact`` (only ``set_names`` of its sets if given); checks every input before
    anything is solved."""
    if limit is not None and limit < 1:
        raise ValueError(f"--limit must be >= 1, got {limit}")
    unknown_sets = sorted(set(set_names or ()) - set(artefact.sets))
    if unknown_sets:
        raise ValueError(f"{artefact.name} has no instance set(s) {unknown_sets}; valid are {list(artefact.sets)}")
    chosen = _methods(artefact, methods)
    sets = parse_set(list(overrides))
    registered = set(available_solvers())
    _check_set_fields(sets, chosen, registered, artefact.name)
    if artefact.name == "table3":
        tsplib_dir = _tsplib_folder(tsplib_dir)
    cells = []
    instances: dict[tuple[str, int], list[Instance]] = {}  # one list per (set, count), shared by the cells
    for method in chosen:
        for set_name in artefact.sets:
            if (set_names and set_name not in set_names) or (method.sets is not None and set_name not in method.sets):
                continue
            count = artefact.count(method, set_name)
            count = min(count, limit) if limit else count
            cell = Cell(method, set_name)
            cell.status = _availability(method, registered)
            if cell.status is None:
                cell.solver_overrides = _solver_overrides(method, sets)
                config, cell.status = _config(method.solver, cell.solver_overrides)
                if cell.status is None and count == 0:
                    continue
                if cell.status is None:
                    key = (set_name, count)
                    instances[key] = instances.get(key) or resolve_instances(set_name, count, tsplib_dir)[0]
                    _key_cell(cell, config, instances[key])
            cells.append(cell)
    if not cells:
        raise ValueError(f"{artefact.name}: no method selected")
    return Plan(artefact, cells, Cache(out / "cache"))


def _tsplib_folder(tsplib_dir: str | Path | None) -> Path:
    given = tsplib_dir or os.environ.get(TSPLIB_ENV)
    if not given:
        raise FileNotFoundError(f"table3 needs the TSPLIB files: pass --tsplib-dir DIR or set {TSPLIB_ENV} (README 'TSPLIB')")
    folder = Path(given)
    if not folder.is_dir():
        raise FileNotFoundError(f"table3 needs the TSPLIB files: {folder} is not a folder (pass --tsplib-dir; README 'TSPLIB')")
    return folder


def _availability(method: Method, registered: set[str]) -> str | None:
    """Why ``method`` can not run here (an unregistered solver, a checkpoint not made yet), or None."""
    if method.solver not in registered:
        return f"not available: solver {method.solver!r} is not registered yet"
    missing = [key for key in method.needs if not CHECKPOINTS[key][0].exists()]
    if missing:
        path, how = CHECKPOINTS[missing[0]]
        return f"missing {path.relative_to(path.parents[2])}: {how}"
    return None


def _solver_overrides(method: Method, sets) -> dict:
    """``method``'s own overrides and checkpoint, then the ``--set`` fields its solver has."""
    out = method.overrides_with_files()
    fields = asdict_config(solver_config(method.solver)).keys()
    for solver, name, value in sets:
        if solver in (None, method.solver):
            if name in fields:
                out[name] = value
            elif solver is not None:
                raise ValueError(f"--set {solver}.{name}: {solver} has no config field {name!r}; valid are {sorted(fields)}")
    return out


def _config(solver: str, overrides: dict) -> tuple[dict, str | None]:
    """The full config of ``solver`` with ``overrides``, and why it can not run (or None)."""
    try:
        config = asdict_config(solver_config(solver, **overrides))
    except (ValueError, TypeError) as exc:
        return {}, f"not available: {exc}"
    if config.get("checkpoint") and not Path(config["checkpoint"]).is_file():
        return config, (f"missing checkpoint {config['checkpoint']}: train it (momtsp train, README 'CAMO') "
                        f"and export it (python -m experiments.export_camo)")
    return config, None


def _key_cell(cell: Cell, config: dict, instances: list[Instance]) -> None:
    """Give ``cell`` its instances, shard, per-instance cache keys and the shard's metadata."""
    sha = checkpoint_sha256(config)
    fp = config_fingerprint(cell.method.solver, config, sha)
    cell.instances = instances
    cell.shard = str(ShardName.make(cell.method.solver, cell.set_name, fp))
    cell.keys = [task_key(fp, inst, seed) for seed, inst in enumerate(instances)]
    cell.meta = {"solver": cell.method.solver, "set": cell.set_name, "config": config, "checkpoint_sha256": sha}


def _seconds(plan: Plan, shard: str) -> list[float]:
    """Seconds of the cached solves in ``shard`` that ran on this machine's CPU model, else of all of
    them (the same config took 0.85-2.0x as long on one of this project's machines as on another)."""
    entries = plan.cache.load(shard).values()
    cpu = cpu_model()
    here = [e.seconds for e in entries if e.info.get("cpu") == cpu]
    return here or [e.seconds for e in entries]


def _solver_rate(plan: Plan, solver: str, set_name: str, n: int) -> float:
    """Mean seconds per instance of every cached solve of ``solver`` on ``set_name`` (any config), else
    the built-in rate at ``n`` nodes."""
    measured = [t for s in plan.cache.shards(solver, set_name) for t in _seconds(plan, str(s))]
    return sum(measured) / len(measured) if measured else builtin_rate(solver, n)


def _scaled_rate(plan: Plan, cell: Cell, n: int) -> float | None:
    """Seconds per instance of ``cell``'s config at ``n`` nodes from its own solves on the other standard
    sets: the power law in n fitted to their means (least squares in log-log; through one set, the
    built-in exponent); ``None`` when the config has run on no other standard set."""
    points = []
    for shard in plan.cache.shards(cell.method.solver, config=ShardName.parse(cell.shard).config):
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
                rate = _solver_rate(plan, cell.method.solver, cell.set_name, n)
            limit, init = cell.meta["config"].get("time_limit"), cell.meta["config"].get("init")
            if limit is not None:
                warm = _solver_rate(plan, init, cell.set_name, n) if init else 0.0
                rate = min(rate, 1.1 * max(limit, warm))
            rates[cell.shard] = rate
    return rates[cell.shard]


def todo(plan: Plan) -> list[tuple[Task, float]]:
    """The tasks not in the cache yet, with their estimated seconds."""
    rates: dict = {}
    out = []
    for cell in plan.cells:
        if cell.status is not None:
            continue
        done = plan.cached(cell)
        rate = _rate(plan, cell, rates)
        for seed, (inst, key) in enumerate(zip(cell.instances, cell.keys)):
            if key not in done:
                task = Task(key, cell.shard, cell.method.solver, cell.solver_overrides, inst, seed,
                            keep_routes=plan.artefact.name == "routes")
                out.append((task, rate))
    return out


def describe(plan: Plan, workers: int) -> str:
    """The ``--dry-run`` text: per cell the instances planned, cached and to run, and the estimate."""
    rates: dict = {}
    lines = [f"{plan.artefact.name}: {plan.artefact.title}",
             f"{'method':<22} {'set':<14} {'planned':>7} {'cached':>6} {'to run':>6} {'est. s':>9}  note"]
    total = 0.0
    for cell in plan.cells:
        if cell.status is not None:
            lines.append(f"{cell.method.label:<22} {cell.set_name:<14} {'':>7} {'':>6} {'':>6} {'':>9}  {cell.status}")
            continue
        done = plan.cached(cell)
        left = sum(1 for k in cell.keys if k not in done)
        est = left * _rate(plan, cell, rates)
        total += est
        lines.append(f"{cell.method.label:<22} {cell.set_name:<14} {len(cell.keys):>7} {len(cell.keys) - left:>6} {left:>6} {est:>9.0f}")
    lines.append(f"estimated remaining: {total:.0f} s of one core, about {total / max(1, workers) / 60:.1f} min with {workers} worker(s)")
    return "\n".join(lines)


def execute(plan: Plan, backend, progress: bool = True) -> float:
    """Solve what the cache lacks; the driver writes each result as it arrives. Returns wall seconds."""
    tasks = todo(plan)
    metas = {cell.shard: cell.meta for cell in plan.cells if cell.shard}
    estimate = {task.key: est for task, est in tasks}
    start = time.perf_counter()
    commit = git_commit()
    # the bar counts estimated seconds in floats: rounding each task would overrun the rounded total
    with tqdm(total=sum(estimate.values()), unit="s", desc=f"reproduce {plan.artefact.name}",
              disable=not progress or not tasks, bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} est. s [{elapsed}<{remaining}]") as bar:
        for done in backend.run([t for t, _ in tasks]):
            _store(plan.cache, done, metas[done.shard], commit)
            bar.update(estimate[done.key])
    return time.perf_counter() - start


def _store(cache: Cache, done: Done, meta: dict, commit: str) -> None:
    info = dict(done.info, git_commit=commit)
    cache.add(done.shard, Entry(done.key, done.instance, done.seed, done.seconds, done.points, info), meta)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("artefact", choices=[*ARTEFACTS, "all"])
    parser.add_argument("--limit", type=int, default=None, help="at most K instances per (method, set)")
    parser.add_argument("--workers", type=int, default=None, help="parallel solves (default: the machine's cores)")
    parser.add_argument("--backend", default="local", choices=["local", "ray"])
    parser.add_argument("--address", default=None, help="Ray cluster address (ray start --head prints it)")
    parser.add_argument("--out", type=Path, default=Path("results/paper"))
    parser.add_argument("--dry-run", action="store_true", help="print the plan and the time estimate, solve nothing")
    parser.add_argument("--cached-only", action="store_true", help="write the tables from the cache, solve nothing")
    parser.add_argument("--methods", nargs="+", default=None, help="method labels (default: the artefact's)")
    parser.add_argument("--sets", nargs="+", default=None, help="instance sets (default: the artefact's)")
    parser.add_argument("--set", nargs="*", default=[], metavar="[SOLVER.]FIELD=VALUE", help="config overrides")
    parser.add_argument("--tsplib-dir", default=None, help=f"TSPLIB .tsp folder for table3 (default: the {TSPLIB_ENV} environment variable)")
    parser.add_argument("--fronts", type=Path, default=None,
                        help="exact fronts of N20A2 (.npz with hv_norm per instance) for the Gap to exact")


def run(args: argparse.Namespace) -> int:
    from .report import write_artefact

    names = list(ARTEFACTS) if args.artefact == "all" else [args.artefact]
    reference = _read_reference(args.fronts) if args.fronts else None
    plans = [build_plan(ARTEFACTS[name], out=args.out, limit=args.limit, methods=args.methods, set_names=args.sets,
                        overrides=args.set, tsplib_dir=args.tsplib_dir) for name in names]
    if args.dry_run:
        for plan in plans:
            print(describe(plan, args.workers or usable_cores()) + "\n")
        return 0
    backend = None if args.cached_only else make_backend(args.backend, args.workers, args.address)
    if backend is not None:
        print(f"backend: {backend.describe()}")
        signal.signal(signal.SIGTERM, _stop)  # a kill ends the run the same way as Ctrl-C: workers stopped
    try:
        for plan in plans:
            wall = 0.0 if backend is None else execute(plan, backend)
            written = write_artefact(plan, reference=reference, wall_s=wall)
            source = "from the cache" if backend is None else f"{wall:.0f} s"
            print(f"{plan.artefact.name}: {source}; wrote " + ", ".join(str(p) for p in written))
    except KeyboardInterrupt as stop:
        signum = stop.args[0] if stop.args and isinstance(stop.args[0], int) else signal.SIGINT
        print(f"\nreproduce stopped by {signal.Signals(signum).name}: every finished solve is in "
              f"{plans[0].cache.root}; the same command resumes from there", file=sys.stderr)
        return 128 + signum
    finally:
        if hasattr(backend, "close"):
            backend.close()
    return 0


def _stop(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(signum)


def _read_reference(path: Path) -> dict:
    """``--fronts``: the exact N20A2 fronts' ``hv_norm`` (:func:`experiments.options.read_fronts`)."""
    spec = STANDARD_DATASETS["N20A2"]
    hv = read_fronts(path, n=spec.n)
    if len(hv) > spec.size:
        raise ValueError(f"--fronts {path}: hv_norm has shape {hv.shape}; N20A2 needs 1..{spec.size} values")
    return {"N20A2": hv}
