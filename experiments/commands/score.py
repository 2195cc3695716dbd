"""``momtsp score``: fronts made anywhere (another language, another repository), verified and scored as ours are.

    momtsp score mine.json --out momtsp_runs/mine.npz        # then: momtsp compare --runs momtsp_runs/mine.npz ...

The submission (JSON): ``{"method": "my-solver", "instances": [{"set": "N20A2", "name": "N20A2#0", "sha256": "...",
"seconds": 1.5, "solutions": [{"routes": [[3, 1, 7], [2, 5]], "objectives": [4.1, 2.3]}, ...]}, ...]}``. An
instance is named by its set and its name, or by its set and the sha256 of its contents (the name and sha256
``momtsp export-instances`` hands out; both given, they must agree); ``routes``: one list of targets per robot,
in order, the depot left out (the project's route format); ``objectives`` (optional): the solver's own (f1,
f2), held against the replay; ``seconds`` (optional): the solver's own time, kept as *reported* (never mixed
with seconds measured here).

Every routes list is replayed through :func:`momtsp_env.replay` (the one scorer of every solver here); an
unknown instance or an infeasible routes list is refused, each with its place and reason; a claimed objective
further than a relative 1e-9 from the replay is named; the dominated points are dropped. The rest is written
as a run file (``--out``) that ``momtsp compare --runs`` takes like any other. Exit 1 when anything was refused
or differed (the run file holds what was sound), 0 when nothing was.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

__all__ = ["add_arguments", "run", "score"]

#: how far a claimed objective may lie from the replay (relative)
CLAIM_RTOL = 1e-9


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("submission", type=Path, help="the submission JSON (format: momtsp score --help's module)")
    parser.add_argument("--out", type=Path, required=True, help="the run file to write (.npz)")
    parser.add_argument("--tsplib-dir", default=None, help="the TSPLIB folder, for TSPLIB sets")


def _instance(item: dict, place: str, sets: dict, tsplib_dir):
    """The instance an entry of the submission names (its set's, by name or sha256), or a ValueError."""
    from experiments.options import resolve_instances
    from experiments.store import instance_fingerprint

    set_name = item.get("set")
    if not isinstance(set_name, str):
        raise ValueError(f'{place}: no set named (give "set": "N20A2" or another standard set)')
    if set_name not in sets:
        instances = resolve_instances(set_name, None, tsplib_dir)[0]
        sets[set_name] = ({i.name: i for i in instances}, {instance_fingerprint(i): i for i in instances})
    by_name, by_sha = sets[set_name]
    name, sha = item.get("name"), item.get("sha256")
    found = by_name.get(name) if name is not None else by_sha.get(sha)
    if found is None:
        raise ValueError(f"{place}: {name or sha!r} is not an instance of {set_name}")
    if name is not None and sha is not None and instance_fingerprint(found) != sha:
        raise ValueError(f"{place}: {name} of {set_name} has other contents than the sha256 given ({sha[:12]}...)")
    return found


def score(submission: dict, tsplib_dir=None):
    """``(run result, refused, differences)``: the sound part of ``submission`` as a
    :class:`experiments.run_files.RunResult`, and the places and reasons of what was refused or differed."""
    from momtsp_env import non_dominated, normalized_hv, replay, standard_reference_point

    from experiments.run_files import RunResult
    from experiments.store import instance_fingerprint

    if not isinstance(submission, dict) or not isinstance(submission.get("instances"), list):
        raise ValueError('a submission is a JSON object with a list "instances" (momtsp score --help)')
    method = str(submission.get("method", "submission"))
    refused, differences, sets = [], [], {}
    names, fronts, routes, hv, seconds, contents = [], [], [], [], [], []
    for k, item in enumerate(submission["instances"]):
        place = f"instances[{k}]"
        try:
            inst = _instance(item if isinstance(item, dict) else {}, place, sets, tsplib_dir)
        except ValueError as exc:
            refused.append(str(exc))
            continue
        kept, points = [], []
        for j, solution in enumerate(item.get("solutions") or []):
            where = f"{place} ({inst.name}), solutions[{j}]"
            try:
                point = replay(inst, solution["routes"])
            except (ValueError, TypeError, KeyError) as exc:
                refused.append(f"{where}: {exc}")
                continue
            claimed = solution.get("objectives")
            if claimed is not None and not np.allclose(claimed, point, rtol=CLAIM_RTOL, atol=0):
                differences.append(f"{where}: claimed (f1, f2) = {tuple(claimed)}, replayed {tuple(point.tolist())}")
            kept.append(solution["routes"])
            points.append(point)
        if not points:
            refused.append(f"{place} ({inst.name}): no feasible solution left")
            continue
        pts = np.array(points)
        keep = non_dominated(pts)
        ref = standard_reference_point(inst.name.split("#")[0])
        names.append(inst.name)
        fronts.append(pts[keep])
        routes.append([kept[i] for i in keep])
        hv.append(normalized_hv(pts[keep], ref) if ref else math.nan)
        seconds.append(float(item["seconds"]) if item.get("seconds") is not None else math.nan)
        contents.append(instance_fingerprint(inst))
    meta = {"method": method, "seconds": "reported by the submission (not measured here)", "scored": True}
    result = RunResult(names, fronts, routes, np.array(hv), np.array(seconds), meta, list(names), contents)
    return result, refused, differences


def run(args: argparse.Namespace) -> int:
    from experiments.options import check_folder
    from experiments.run_files import save_run

    try:
        submission = json.loads(args.submission.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{args.submission}: not JSON ({exc})") from exc
    result, refused, differences = score(submission, args.tsplib_dir)
    for line in refused:
        print(f"refused: {line}")
    for line in differences:
        print(f"differs: {line}")
    if not result.names:
        raise ValueError(f"{args.submission}: nothing left to score")
    check_folder(args.out.parent if str(args.out.parent) else Path("."), "--out")
    save_run(args.out, result)
    points = sum(len(f) for f in result.fronts)
    print(
        f"scored {len(result.names)} instances, {points} non-dominated points of {result.meta['method']}; "
        f"{len(refused)} refused, {len(differences)} claimed objectives differ; wrote {args.out}"
    )
    return 1 if refused or differences else 0
