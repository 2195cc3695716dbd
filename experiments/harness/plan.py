"""The plan of one artefact: every (method, instance set) cell with its instances, solver config,
shard and per-instance cache keys, or the reason it cannot run. Every input is checked here, before
anything is solved; the plan is then passed down unchanged (estimates, solving, writing).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from momtsp_env import Instance, Situation
from solvers import available_solvers, solver_config

from experiments.harness.spec import CHECKPOINTS, Artefact, Method
from experiments.harness.scenarios import SCENARIO_SETS, scenario_situations
from experiments.options import TSPLIB_ENV, parse_set, resolve_instances
from experiments.store import Store, Entry, asdict_config, solve_keys

__all__ = ["Cell", "Plan", "build_plan"]


@dataclass
class Cell:
    """One (method, set) of a plan: its instances and their cache keys, or why it cannot run."""

    method: Method
    set_name: str
    instances: list[Instance] = field(default_factory=list)
    situations: list[Situation] | None = None
    """the re-planning scenarios of the instances (the event simulator's sets), else None"""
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
    cache: Store
    out: Path
    """the folder the artefact's files are written to"""

    def cached(self, cell: Cell) -> dict[str, Entry]:
        return self.cache.load(cell.shard) if cell.shard else {}


def _methods(artefact: Artefact, labels: list[str] | None) -> tuple[Method, ...]:
    """The artefact's methods, or those named by ``--methods``: its own, its ``extra_methods``, or any registered
    solver by its name (a row at its defaults: a solver of another package beside ours)."""
    if not labels:
        return artefact.methods
    pool = {**{m.label: m for m in artefact.extra_methods}, **{m.label: m for m in artefact.methods}}
    solvers = set(available_solvers())
    unknown = [label for label in labels if label not in pool and label not in solvers]
    if unknown:
        raise ValueError(
            f"{artefact.name} has no method(s) {unknown}; valid are {sorted(pool)} or a solver's name, one of "
            f"{sorted(solvers)}"
        )
    return tuple(pool[label] if label in pool else Method(label, label) for label in labels)


def _check_set_fields(sets, chosen: tuple[Method, ...], registered: set[str], artefact: str) -> None:
    """Refuse a ``--set`` that no planned method would use: an unknown solver prefix, or a field no
    planned method's config has (a misspelt field would otherwise leave the default budget running)."""
    fields = {f for m in chosen if m.solver in registered for f in asdict_config(solver_config(m.solver))}
    for solver, name, _ in sets:
        if solver is not None and solver not in registered:
            raise ValueError(f"--set {solver}.{name}: there is no solver {solver!r}; valid are {sorted(registered)}")
        if solver is None and name not in fields:
            raise ValueError(
                f"--set {name}: no method of {artefact} has a config field {name!r}; valid are {sorted(fields)}"
            )


def build_plan(
    artefact: Artefact,
    *,
    out: Path,
    store: Path | None = None,
    limit: int | None = None,
    methods: list[str] | None = None,
    set_names: list[str] | None = None,
    overrides: list[str] = (),
    tsplib_dir: str | Path | None = None,
) -> Plan:
    """Every cell of ``artefact`` (only ``set_names`` of its sets if given), its files to go into ``out`` and
    its solves into the store ``store`` (default ``out/cache``); checks every input before anything is solved."""
    if limit is not None and limit < 1:
        raise ValueError(f"--limit must be >= 1, got {limit}")
    unknown_sets = sorted(set(set_names or ()) - set(artefact.sets))
    if unknown_sets:
        raise ValueError(f"{artefact.name} has no instance set(s) {unknown_sets}; valid are {list(artefact.sets)}")
    chosen = _methods(artefact, methods)
    sets = parse_set(list(overrides))
    registered = set(available_solvers())
    _check_set_fields(sets, chosen, registered, artefact.name)
    if artefact.needs_tsplib:
        tsplib_dir = _tsplib_folder(tsplib_dir, artefact.name)
    cells = []
    instances: dict[tuple[str, int], list[Instance]] = {}  # one list per (set, count), shared by the cells
    situations: dict[tuple[str, int], list[Situation]] = {}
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
                if cell.status is not None and _config(method.solver, method.overrides_with_files())[1] is None:
                    given = ", ".join(f"{name}={value!r}" for _, name, value in sets)
                    raise ValueError(f"--set {given} is refused for {method.label}: {cell.status.split(': ', 1)[-1]}")
                if cell.status is None and count == 0:
                    continue
                if cell.status is None:
                    key = (set_name, count)
                    if set_name in SCENARIO_SETS:
                        situations[key] = situations.get(key) or scenario_situations(set_name, count)
                        instances[key] = [s.instance for s in situations[key]]
                    instances[key] = instances.get(key) or resolve_instances(set_name, count, tsplib_dir)[0]
                    _key_cell(cell, config, instances[key], situations.get(key))
            cells.append(cell)
    if not cells:
        raise ValueError(f"{artefact.name}: no method selected")
    return Plan(artefact, cells, Store(Path(store) if store is not None else Path(out) / "cache"), Path(out))


def _tsplib_folder(tsplib_dir: str | Path | None, name: str) -> Path:
    given = tsplib_dir or os.environ.get(TSPLIB_ENV)
    if not given:
        raise FileNotFoundError(
            f"{name} needs the TSPLIB files: pass --tsplib-dir DIR or set {TSPLIB_ENV} (README 'TSPLIB')"
        )
    folder = Path(given)
    if not folder.is_dir():
        raise FileNotFoundError(
            f"{name} needs the TSPLIB files: {folder} is not a folder (pass --tsplib-dir; README 'TSPLIB')"
        )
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
                raise ValueError(
                    f"--set {solver}.{name}: {solver} has no config field {name!r}; valid are {sorted(fields)}"
                )
    return out


def _config(solver: str, overrides: dict) -> tuple[dict, str | None]:
    """The full config of ``solver`` with ``overrides``, and why it can not run (or None)."""
    try:
        config = asdict_config(solver_config(solver, **overrides))
    except (ValueError, TypeError) as exc:
        return {}, f"not available: {exc}"
    if config.get("checkpoint") and not Path(config["checkpoint"]).is_file():
        return config, (
            f"missing checkpoint {config['checkpoint']}: train it (momtsp train, README 'CAMO') "
            f"and export it (python -m experiments.scripts.export_camo)"
        )
    return config, None


def _key_cell(cell: Cell, config: dict, instances: list[Instance], situations: list[Situation] | None) -> None:
    """Give ``cell`` its instances (and situations), shard, per-instance cache keys and the shard's metadata."""
    cell.instances, cell.situations = instances, situations
    cell.shard, cell.keys, cell.meta = solve_keys(
        cell.method.solver, config, cell.set_name, instances, cell.method.first_seed, situations
    )
