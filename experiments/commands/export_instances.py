"""``momtsp export-instances``: hand out our instances, so that a method elsewhere solves exactly them.

    momtsp export-instances N100A4 --format json --out n100a4.json
    momtsp export-instances N20A2 --limit 10 --format npz --out n20a2.npz

Each instance goes with its name (``N100A4#7``) and the sha256 of its contents (coordinates and agent count,
:func:`experiments.store.instance_fingerprint`, the key ``momtsp compare`` pairs run files by). ``json``: ``{"set",
"n", "n_agents", "distance", "instances": [{"name", "sha256", "coords"}]}``, coordinates ``(n + 1, 2)`` with the
depot first, each float the shortest text that reads back to its bits; ``npz``: the
project's dataset format (``momtsp_env.load_dataset`` reads it) plus ``sha256 (k,)``.
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import numpy as np

__all__ = ["add_arguments", "run", "instances_json"]

FORMATS = ("json", "npz")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dataset", help="a standard set (N20A2 ...), a dataset .npz or a TSPLIB name-A<k>")
    parser.add_argument("--format", choices=FORMATS, default="json")
    parser.add_argument("--out", type=Path, required=True, help="the file to write")
    parser.add_argument("--limit", type=int, default=None, help="the first LIMIT instances only")
    parser.add_argument("--tsplib-dir", default=None, help="the TSPLIB folder, for a TSPLIB name")


def instances_json(instances, set_name: str) -> str:
    """The json text of ``instances`` (see the module's docstring)."""
    from experiments.store import instance_fingerprint

    first = instances[0]
    return json.dumps(
        {
            "set": set_name,
            "n": first.n,
            "n_agents": first.n_agents,
            "distance": "Euclidean, float64; row 0 of coords is the depot",
            "instances": [
                {"name": inst.name, "sha256": instance_fingerprint(inst), "coords": inst.coords.tolist()}
                for inst in instances
            ],
        },
        indent=1,
    )


def run(args: argparse.Namespace) -> int:
    from momtsp_env.atomic import atomic_write, atomic_write_text
    from momtsp_env.datasets import save_dataset

    from experiments.options import check_folder, resolve_instances
    from experiments.store import instance_fingerprint

    instances, label = resolve_instances(args.dataset, args.limit, args.tsplib_dir)
    check_folder(args.out.parent if str(args.out.parent) else Path("."), "--out")
    if args.format == "json":
        atomic_write_text(args.out, instances_json(instances, label) + "\n")
    else:
        save_dataset(args.out, instances)
        with np.load(args.out) as data:
            arrays = dict(data)
        arrays["sha256"] = np.array([instance_fingerprint(inst) for inst in instances])
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        atomic_write(args.out, lambda f: f.write(buffer.getvalue()))
    print(f"wrote {len(instances)} instances of {label} to {args.out}")
    return 0
