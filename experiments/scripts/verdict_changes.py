"""Every verdict of the committed tables that changed between a git revision and the working tree: per table csv of
``results/paper`` the rows whose marker against a baseline (``vs X: marker``) differs, with both cells.

    python -m experiments.scripts.verdict_changes --before 575a478 --out results/verdict_changes.md
"""

from __future__ import annotations

import argparse
import csv
import io
import subprocess
import sys
from pathlib import Path

from momtsp_env.atomic import atomic_write_text

__all__ = ["changes", "main"]


def _rows(text: str) -> dict[tuple[str, str], dict]:
    return {(r.get("method") or "", r.get("set") or ""): r for r in csv.DictReader(io.StringIO(text))}


def changes(before: str, folder: Path) -> list[tuple[str, str, str, str, str, str]]:
    """``(table, method, set, baseline, before cell, after cell)`` of every marker that differs."""
    out = []
    for path in sorted(folder.glob("*.csv")):
        shown = subprocess.run(["git", "show", f"{before}:{path.as_posix()}"], capture_output=True, text=True)
        if shown.returncode != 0:
            continue  # the table did not exist then
        old, new = _rows(shown.stdout), _rows(path.read_text())
        for key, row in new.items():
            if key not in old:
                continue
            for column in row:
                if column.endswith(": marker") and (old[key].get(column) or "") != (row.get(column) or ""):
                    base = column[: -len(": marker")]
                    out.append((path.stem, key[0], key[1], base[3:], old[key].get(base) or "", row.get(base) or ""))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="the git revision of the earlier tables")
    parser.add_argument("--folder", type=Path, default=Path("results/paper"))
    parser.add_argument("--out", type=Path, default=Path("results/verdict_changes.md"))
    args = parser.parse_args(argv)
    found = changes(args.before, args.folder)
    lines = [
        f"# Verdicts changed since {args.before}",
        "",
        f"`python -m experiments.scripts.verdict_changes --before {args.before}`: {len(found)} markers of "
        f"`{args.folder}/*.csv` differ from revision {args.before}.",
        "",
        "| table | method | set | against | before | after |",
        "|---|---|---|---|---|---|",
    ]
    lines += [f"| {' | '.join(cells)} |" for cells in found]
    atomic_write_text(args.out, "\n".join(lines) + "\n")
    print(f"{len(found)} markers changed; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
