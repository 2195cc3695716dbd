"""``momtsp solve``: run one method on a dataset, a dataset file, a TSPLIB instance, or your own site.

    momtsp solve --method nsga2 --dataset N20A2 --limit 5
    momtsp solve --method mogls --dataset berlin52-A4 --tsplib-dir path/to/tsplib --set n_iter=2000
    momtsp solve --method camo-ls --instance "$(python -m momtsp_env.examples warehouse.csv)" --agents 3 --export plan/ --preference 0.5,0.5

Prints per-instance and mean normalized HV, the Gap to known fronts (``--fronts``: per-instance
``hv_norm`` of exact or best-known fronts, e.g. ``shared/data/reference/N20A2_public.npz``) and the
time; ``--instance FILE --agents K`` solves a CSV/JSON/TSPLIB site (:func:`momtsp_env.load_site`),
prints the front in the file's units and the HV reference point it used (the paper's rule: 1.1 x the
largest objective value, rounded up, unless ``--ref-point`` gives one in the file's units), and
``--export DIR`` writes it for a fleet (:func:`experiments.export.export_front`). Every solve goes into the store
``--store`` (default: ``cache/`` beside the run file, so ``momtsp_runs/cache``; the format of
``momtsp reproduce``'s cache, which it may name), so a run that was cut off resumes and a solve the store holds is not made again; the fronts
go to the run file ``--out`` (default ``momtsp_runs/<method>_<dataset>_<contents>_<settings>.npz``, a
scratch folder: one file per instances and settings, so a rerun with another ``--set`` just runs); a
second run on the same file is refused while the first one writes it, and an explicit ``--out`` that
holds a run of other settings is refused.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from momtsp_env import gap, load_site, normalized_hv
from solvers import ParetoSet, available_solvers

from experiments.store import instance_fingerprint
from experiments.options import check_folder, file_part, method_overrides, read_fronts, resolve_instances
from experiments.run_files import DEFAULT_STORE, run_settings, solve_instances, run_reference_point
from experiments.site_session import export_and_report, export_options, print_front


#: where ``momtsp solve`` writes when no --out is given (scratch: git-ignored; kept results live in results/)
DEFAULT_OUT = "momtsp_runs"


def _default_out(method: str, label: str, instances, settings: dict) -> Path:
    """``momtsp_runs/<method>_<label>_<contents>_<settings>.npz``: named by the instances' contents and the
    run's settings (:func:`experiments.run_files.run_settings`) too, so that a site whose points or agents
    changed, or a rerun with another ``--set``, seed or reference point, gets a run file of its own
    (its solves still come from the store) instead of being refused. The names go through
    :func:`experiments.options.file_part`: a dataset named ``../../t.tsp-A2`` stays in ``momtsp_runs/``."""
    contents = hashlib.sha256("".join(instance_fingerprint(inst) for inst in instances).encode()).hexdigest()[:10]
    config = hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:8]
    return Path(DEFAULT_OUT) / f"{file_part(method)}_{file_part(label)}_{contents}_{config}.npz"


def _store(args: argparse.Namespace, out: Path) -> Path:
    """``--store``, else ``cache/`` in the run file's folder; the run file's folder and the store checked
    writable before anything is solved."""
    check_folder(out.parent, "--out")
    return check_folder(args.store if args.store is not None else out.parent / "cache", "--store")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--method",
        required=True,
        choices=available_solvers(),
        help="the solver; reference needs PyVRP (pip install 'momtsp[reference]'), the others install with momtsp",
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--dataset", help="standard name (N20A2...), a dataset .npz, or a TSPLIB name-A<k>")
    source.add_argument(
        "--instance", type=Path, help="your own site: a .csv (x,y[,id]; first row the depot), .json or .tsp"
    )
    parser.add_argument("--agents", type=int, default=None, help="agents for --instance")
    parser.add_argument(
        "--export", type=Path, default=None, help="with --instance: folder for front.csv, routes.json, front.png"
    )
    parser.add_argument(
        "--preference",
        default=None,
        metavar="W1,W2",
        help="with --export: also write pick.json, the solution this Tchebycheff preference picks",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="with --export: write into a folder that holds files no momtsp export wrote (the export's "
        "own file names are overwritten, the others left alone)",
    )
    parser.add_argument("--limit", type=int, default=None, help="first LIMIT instances only")
    parser.add_argument("--seed", type=int, default=0, help="seed of instance 0 (instance i gets seed + i)")
    parser.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE", help="config overrides, e.g. n_gen=500")
    parser.add_argument(
        "--ref-point",
        type=float,
        nargs=2,
        default=None,
        metavar=("F1", "F2"),
        help="HV reference point (default: the paper's; with --instance, in the file's units)",
    )
    parser.add_argument(
        "--fronts", type=Path, default=None, help=".npz with the per-instance hv_norm of known fronts (Gap)"
    )
    parser.add_argument("--tsplib-dir", default=None, help="folder holding TSPLIB .tsp files")
    parser.add_argument("--workers", type=int, default=1, help="instances solved in parallel processes")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="run file (default momtsp_runs/<method>_<dataset>_<contents>_<settings>.npz)",
    )
    parser.add_argument(
        "--store",
        type=Path,
        default=None,
        help=f"the solve store, the format of momtsp reproduce's (default: cache/ beside the run file, "
        f"{DEFAULT_STORE}; e.g. results/paper/cache)",
    )


def _solve_site(args: argparse.Namespace) -> int:
    """``--instance``: one user site, reported in the file's units, optionally exported."""
    if args.agents is None:
        raise ValueError("--instance needs --agents K (the number of robots)")
    preference = export_options(args.export, args.preference, args.force)
    site = load_site(args.instance, args.agents)
    if site.instance.n_agents > max(1, site.instance.n):  # extra robots cannot shorten any tour: the same front
        site = site.with_agents(max(1, site.instance.n))
        print(
            f"--agents {args.agents} on {site.instance.n} targets: a robot beyond one per target cannot shorten any "
            f"tour (every front is the same with {site.instance.n_agents}), so the plan uses "
            f"{site.instance.n_agents} robots and the other {args.agents - site.instance.n_agents} stay at the dock",
            file=sys.stderr,
        )
    overrides = method_overrides(args.set, args.method)
    out = args.out or _default_out(
        args.method, site.instance.name, [site.instance], run_settings(args.method, args.seed, overrides, None)
    )
    result = solve_instances(
        args.method,
        [site.instance],
        label=site.instance.name,
        seed=args.seed,
        overrides=overrides,
        store=_store(args, out),
        out=out,
    )
    points = site.to_user(result.fronts[0])
    if args.ref_point is not None:
        ref = tuple(args.ref_point)
        how = "given"
    else:
        ref = site.reference_point(result.fronts[0])
        how = (
            "the paper's rule, 1.1 x the largest objective value rounded up, on the site scaled to the unit "
            "square: the same HV in any unit"
        )
    print(f"{site.source}: {site.instance.n} targets, {site.instance.n_agents} agents; units of the file")
    print_front(points)
    print(
        f"HV {normalized_hv(points, ref):.4f} (normalized) with reference point {ref} ({how}); "
        f"time {result.seconds[0]:.2f} s; fronts in {out}"
    )
    front = ParetoSet(routes=result.routes[0], points=result.fronts[0])
    export_and_report(front, site, args.export, preference, ref=ref)
    return 0


def run(args: argparse.Namespace) -> int:
    if args.ref_point is not None and not (np.all(np.isfinite(args.ref_point)) and min(args.ref_point) > 0):
        raise ValueError(f"--ref-point must be two positive finite numbers (f1 f2), got {args.ref_point}")
    if args.instance is not None:
        return _solve_site(args)
    if args.agents is not None or args.export is not None:
        raise ValueError("--agents and --export go with --instance")
    instances, label = resolve_instances(args.dataset, args.limit, args.tsplib_dir)
    ref = tuple(args.ref_point) if args.ref_point else run_reference_point(label, instances)
    best = read_fronts(args.fronts, len(instances)) if args.fronts is not None else None
    overrides = method_overrides(args.set, args.method)
    out = args.out or _default_out(args.method, label, instances, run_settings(args.method, args.seed, overrides, ref))
    result = solve_instances(
        args.method,
        instances,
        label=label,
        seed=args.seed,
        overrides=overrides,
        ref=ref,
        store=_store(args, out),
        out=out,
        workers=args.workers,
    )
    print(f"{'instance':<16} {'points':>6} {'min f1':>8} {'min f2':>8} {'HV':>8} {'Gap %':>8} {'time s':>8}")
    for i, name in enumerate(result.names):
        pts = result.fronts[i]
        g = f"{gap(result.hv[i], best[i]):8.4f}" if best is not None else f"{'':>8}"
        hv = f"{result.hv[i]:>8.4f}" if ref else f"{'n/a':>8}"
        print(
            f"{name:<16} {len(pts):>6} {pts[:, 0].min():>8.4f} {pts[:, 1].min():>8.4f} {hv} {g} {result.seconds[i]:>8.2f}"
        )
    mean_hv = float(np.mean(result.hv))
    line = f"mean over {len(result.names)}: " + (
        f"HV {mean_hv:.4f}" if ref else "HV n/a (no reference point: pass --ref-point F1 F2)"
    )
    if best is not None:
        line += f"  Gap {gap(mean_hv, float(np.mean(best))):.4f} %  exact/best reached {int(np.sum(result.hv >= best - 1e-9))}"
    line += f"  time {np.mean(result.seconds):.2f} s/instance ({np.sum(result.seconds):.1f} s total)  ref {ref}"
    print(line)
    print(f"wrote {out}")
    return 0
