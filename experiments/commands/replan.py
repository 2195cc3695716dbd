"""``momtsp replan``: re-plan a site's plan after events (a robot fails, targets appear).

    momtsp solve --method camo-ls --instance "$(python -m momtsp_env.examples warehouse.csv)" --agents 3 --export plan/ --preference 0.5,0.5
    momtsp replan --instance "$(python -m momtsp_env.examples warehouse.csv)" --agents 3 --plan plan/pick.json \\
        --events "$(python -m momtsp_env.examples warehouse_events.json)" --method nsga2 --export replan/ --preference 0.5,0.5

The plan is ``pick.json`` or ``routes.json`` with ``--solution I``; the events file's format is in
:mod:`experiments.plan_files`. Prints the situation (where each robot is, what is left) and the new front
in the file's units, counting what was already travelled; ``--export DIR`` writes ``front.csv``,
``routes.json`` (each robot's whole route: its ``executed`` stops first) and, with ``--preference``,
``pick.json``, with the same export as ``momtsp solve``. Every input is checked before any solving.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from momtsp_env import load_site
from solvers import available_solvers, get_solver

from experiments.options import method_overrides
from experiments.plan_files import read_events, read_plan, situation_of
from experiments.site_session import export_and_report, export_options, print_front


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--instance", type=Path, required=True, help="the site: .csv (x,y[,id]; first row the depot), .json or .tsp"
    )
    parser.add_argument("--agents", type=int, required=True, help="robots of the plan")
    parser.add_argument(
        "--plan", type=Path, required=True, help="the executed plan: pick.json, or routes.json with --solution"
    )
    parser.add_argument(
        "--solution", type=int, default=None, help="with a routes.json: the index of the executed solution"
    )
    parser.add_argument("--events", type=Path, required=True, help="JSON events file (see experiments/plan_files.py)")
    parser.add_argument(
        "--method", default="nsga2", choices=available_solvers(), help="the re-planning method (default nsga2)"
    )
    parser.add_argument(
        "--set", nargs="*", default=[], metavar="FIELD=VALUE", help="config overrides, e.g. time_limit=0.5"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--export", type=Path, default=None, help="folder for front.csv, routes.json, front.png (and pick.json)"
    )
    parser.add_argument("--preference", default=None, metavar="W1,W2", help="with --export: also write pick.json")
    parser.add_argument(
        "--force",
        action="store_true",
        help="with --export: write into a folder that holds files no momtsp export wrote (the export's "
        "own file names are overwritten, the others left alone)",
    )


def run(args: argparse.Namespace) -> int:
    preference = export_options(args.export, args.preference, args.force)
    site = load_site(args.instance, args.agents)
    site, routes, start = read_plan(args.plan, site, args.solution)  # a re-plan's plan: its site and situation too
    events, extended = read_events(args.events, site, routes, start)
    situation = situation_of(site, routes, events, args.events, start)  # on the plan's site: the events add the targets
    site = extended
    solver = get_solver(args.method, **method_overrides(args.set, args.method))
    names = site.names
    print(f"{site.source}: {len(routes)} robots; re-planning after {len(events)} events; units of the file")
    for row in situation.describe()["robots"]:
        k = row["robot"]
        where = names[row["at"]] if isinstance(row["at"], int) else "between stops"
        state = "FAILED" if row["failed"] else "in service"
        print(
            f"  robot {k}: {state}, visited {len(row['executed'])}, at {where}, travelled {site.to_user(row['travelled']):.4g}"
        )
    print(
        f"  targets left: {situation.remaining.size} (added: {', '.join(names[v] for v in situation.added) or 'none'})"
    )
    solver.prepare()  # kernels compiled, a model loaded: the limit and the seconds count the re-plan only
    start = time.perf_counter()
    front = solver.solve(site.instance, seed=args.seed, situation=situation)
    seconds = time.perf_counter() - start
    print_front(site.to_user(front.points))
    print(f"{args.method}: {len(front)} plans in {seconds:.2f} s (whole plans: what was travelled counts)")
    export_and_report(front, site, args.export, preference, situation)
    return 0
