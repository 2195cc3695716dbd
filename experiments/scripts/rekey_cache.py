"""Rekey a solve store made before checkpoints counted by their contents alone (before 2026-12-18,
keys held the checkpoint's absolute path, so a clone at another path missed every neural entry).

    python -m experiments.scripts.rekey_cache results/paper/cache [--tsplib-dir DIR] [--dry-run]

Every shard whose config names a checkpoint gets the shard name and entry keys of
:func:`experiments.store.solve_keys`; each entry's instance is rebuilt from the set its shard names
(its contents make the key). The new shard is written before the old one is removed; a shard already
keyed by contents is left as it is.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from experiments.options import resolve_instances
from experiments.store import Store, ShardName, config_fingerprint, solve_keys, task_key


def rekey(cache: Store, tsplib_dir: str | None = None, dry_run: bool = False) -> list[tuple[str, str]]:
    """``(old, new)`` shard names of every shard rekeyed (or, with ``dry_run``, to be rekeyed)."""
    moved = []
    sets: dict[str, dict] = {}
    for name in cache.shards():
        meta = cache.meta(str(name))
        config, sha = meta.get("config", {}), meta.get("checkpoint_sha256")
        if not config.get("checkpoint") or sha is None:
            continue
        new, _, _ = solve_keys(meta["solver"], config, meta["set"], [])
        if new == str(name):
            continue
        moved.append((str(name), new))
        if dry_run:
            continue
        if meta["set"] not in sets:
            sets[meta["set"]] = {inst.name: inst for inst in resolve_instances(meta["set"], None, tsplib_dir)[0]}
        fp = config_fingerprint(meta["solver"], config, sha)
        entries = [
            dataclasses.replace(e, key=task_key(fp, sets[meta["set"]][e.instance], e.seed))
            for e in cache.load(str(name)).values()
        ]
        cache.move(str(name), new, entries)
    return moved


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("cache", type=Path, help="the store folder (e.g. results/paper/cache)")
    parser.add_argument("--tsplib-dir", default=None, help="TSPLIB .tsp folder, for shards of TSPLIB instances")
    parser.add_argument("--dry-run", action="store_true", help="list the shards to rekey, change nothing")
    args = parser.parse_args(argv)
    moved = rekey(Store(args.cache), args.tsplib_dir, args.dry_run)
    for old, new in moved:
        print(f"{old} -> {ShardName.parse(new).config}")
    print(f"{len(moved)} shard(s) {'to rekey' if args.dry_run else 'rekeyed'}")


if __name__ == "__main__":
    main()
