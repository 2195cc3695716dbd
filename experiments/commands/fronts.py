"""``momtsp fronts``: freeze a solve store's best-known fronts (:mod:`experiments.harness.fronts`), the fronts every
table and ``momtsp compare`` measure Gap best, IGD+ and epsilon against, and print what changed.

    momtsp fronts                                   # results/paper/cache -> results/paper/reference_fronts/
    momtsp fronts --sets N20A2 N50A3 --check        # what a rebuild would change; exit 1 if anything
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--store", type=Path, default=Path("results/paper/cache"), help="the solve store")
    parser.add_argument("--sets", nargs="+", default=None, help="instance sets (default: every set of the store)")
    parser.add_argument("--check", action="store_true", help="say what a rebuild would change, write nothing")


def run(args: argparse.Namespace) -> int:
    from experiments.harness.fronts import freeze, frozen_dir
    from experiments.store import Store

    if not args.store.is_dir():
        raise ValueError(f"--store {args.store} is not a folder")
    store = Store(args.store)
    changes = freeze(store, args.sets, write=not args.check)
    for change in changes:
        print(change.line())
        for name, delta in sorted(change.moved.items()):
            print(f"  {name}: ΔHV {delta:+.3g}" if delta is not None else f"  {name}: moved")
    changed = [c for c in changes if c.added or c.dropped or c.moved]
    if args.check:
        print(f"{len(changed)} of {len(changes)} sets would change" + ("" if changed else ": the frozen fronts hold"))
        return 1 if changed else 0
    print(f"{len(changed)} of {len(changes)} sets changed; the fronts are in {frozen_dir(store)}")
    return 0
