"""``momtsp reproduce ARTEFACT``: every table and figure of the CAMO paper (and the anytime plot
beyond it) by one command, resumable, on local workers or a Ray cluster.

    momtsp reproduce table1 [--limit K] [--workers W] [--backend local|ray] [--address ADDR]
                            [--out results/paper] [--dry-run] [--cached-only] [--methods LABEL ...]
                            [--sets NAME ...] [--set FIELD=VALUE ...] [--tsplib-dir DIR] [--fronts FILE]

ARTEFACT is one of table1 table2 table3 table4 ablation routes learning anytime replan scaling stats, or all. The plan is every
(method, instance set, instance) of the artefact (its module in :mod:`experiments.artefacts`); what the cache in
``OUT/cache`` already holds is not solved again, so a run that was killed resumes where it stopped
and a rerun gives the same tables; ``--cached-only`` writes the tables from what the cache holds (each
row says how many instances it measured) without solving. ``--dry-run`` prints the plan, what is cached, and the remaining
time estimated from the measured per-instance rates of the cache (or built-in rates of this
machine). Every solve goes through ``solvers.get_solver`` (instance ``i`` of a set gets seed
``i``), and every front is scored by ``momtsp_env.hv`` with the paper's reference points.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from momtsp_env import STANDARD_DATASETS

from experiments.artefacts import NAMES, get_artefact
from experiments.options import TSPLIB_ENV, check_folder, read_fronts

__all__ = ["add_arguments", "run", "solve_plan"]


def solve_plan(plan, backend, progress: bool = True, retime: bool = False) -> float:
    """Solve what ``plan``'s cache lacks on ``backend`` (with ``retime`` also its solves made before the speed
    index); returns wall seconds."""
    from experiments.execute import solve_into
    from experiments.harness.estimate import todo

    tasks = todo(plan, retime)
    metas = {cell.shard: cell.meta for cell in plan.cells if cell.shard}
    return solve_into(plan.cache, tasks, metas, backend, desc=f"reproduce {plan.artefact.name}", progress=progress)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("artefact", choices=[*NAMES, "all"])
    parser.add_argument("--limit", type=int, default=None, help="at most K instances per (method, set)")
    parser.add_argument("--workers", type=int, default=None, help="parallel solves (default: the machine's cores)")
    parser.add_argument("--backend", default="local", choices=["local", "ray"])
    parser.add_argument("--address", default=None, help="Ray cluster address (ray start --head prints it)")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("results/paper"),
        help="folder the artefact's files are written to (default results/paper)",
    )
    parser.add_argument(
        "--store",
        type=Path,
        default=None,
        help="the solve store read and written (default: OUT/cache; the format of momtsp solve's --store)",
    )
    parser.add_argument("--dry-run", action="store_true", help="print the plan and the time estimate, solve nothing")
    parser.add_argument("--cached-only", action="store_true", help="write the tables from the cache, solve nothing")
    parser.add_argument(
        "--retime",
        action="store_true",
        help="solve again the cached solves made before the speed index (same seeds; their entries "
        "replaced), so that every row's seconds normalise to the reference machine",
    )
    parser.add_argument("--methods", nargs="+", default=None, help="method labels (default: the artefact's)")
    parser.add_argument("--sets", nargs="+", default=None, help="instance sets (default: the artefact's)")
    parser.add_argument("--set", nargs="*", default=[], metavar="[SOLVER.]FIELD=VALUE", help="config overrides")
    parser.add_argument(
        "--tsplib-dir",
        default=None,
        help=f"TSPLIB .tsp folder for table3 (default: the {TSPLIB_ENV} environment variable)",
    )
    parser.add_argument(
        "--fronts",
        type=Path,
        default=None,
        help="exact fronts of N20A2 (.npz with hv_norm per instance) for the Gap to exact",
    )


def run(args: argparse.Namespace) -> int:
    # the solving machinery is imported here, not for --help
    from experiments.execute import make_backend, usable_cores
    from experiments.harness.estimate import describe
    from experiments.harness.plan import build_plan
    from experiments.harness.report import write_artefact

    check_folder(args.out, "--out")
    if args.store is not None and not args.cached_only and not args.dry_run:
        check_folder(args.store, "--store")
    names = list(NAMES) if args.artefact == "all" else [args.artefact]
    reference = _read_reference(args.fronts) if args.fronts else None
    plans = [
        build_plan(
            get_artefact(name),
            out=args.out,
            store=args.store,
            limit=args.limit,
            methods=args.methods,
            set_names=args.sets,
            overrides=args.set,
            tsplib_dir=args.tsplib_dir,
        )
        for name in names
    ]
    if args.retime and args.cached_only:
        raise ValueError("--retime solves again; --cached-only solves nothing: give one of them")
    if args.dry_run:
        for plan in plans:
            print(describe(plan, args.workers or usable_cores(), args.retime) + "\n")
        return 0
    backend = None if args.cached_only else make_backend(args.backend, args.workers, args.address)
    previous = signal.getsignal(signal.SIGTERM)
    if backend is not None:
        print(f"backend: {backend.describe()}")
        signal.signal(signal.SIGTERM, _stop)  # a kill ends the run the same way as Ctrl-C: workers stopped
    try:
        for plan in plans:
            wall = 0.0 if backend is None else solve_plan(plan, backend, retime=args.retime)
            written = write_artefact(plan, reference=reference, wall_s=wall)
            source = "from the cache" if backend is None else f"{wall:.0f} s"
            print(f"{plan.artefact.name}: {source}; wrote " + ", ".join(str(p) for p in written))
        if backend is None:
            return _report_cached(plans)
    except KeyboardInterrupt as stop:
        signum = stop.args[0] if stop.args and isinstance(stop.args[0], int) else signal.SIGINT
        print(
            f"\nreproduce stopped by {signal.Signals(signum).name}: every finished solve is in "
            f"{plans[0].cache.root}; the same command resumes from there",
            file=sys.stderr,
        )
        return 128 + signum
    finally:
        if hasattr(backend, "close"):
            backend.close()
        if previous is not None:  # None: a handler not set from Python, left alone
            signal.signal(signal.SIGTERM, previous)
    return 0


def _report_cached(plans: list) -> int:
    """``--cached-only``: name the rows that found no cached solve; 1 when no row found any (a wrong
    ``--store`` or ``--out``, say), else 0."""
    empty, found = [], 0
    for plan in plans:
        for cell in plan.cells:
            if cell.status is None:
                held = len(plan.cached(cell).keys() & set(cell.keys))  # the shard read once per row
                found += held
                if not held:
                    empty.append(f"{plan.artefact.name} {cell.method.label} on {cell.set_name}")
    if empty:
        print(
            f"{len(empty)} rows found no cached solve in {plans[0].cache.root} (left out of the tables, named under them): "
            + "; ".join(empty[:10])
            + (f"; and {len(empty) - 10} more" if len(empty) > 10 else ""),
            file=sys.stderr,
        )
    if not found:
        print(
            f"--cached-only found no cached solve at all in {plans[0].cache.root}: is --store (or --out) the "
            f"folder the solves went to?",
            file=sys.stderr,
        )
        return 1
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
