"""Quality of the evolutionary baselines at the paper's budgets (the MOEA issue's table).

    python -m experiments.moea_table --reference ../shared/data/reference/N20A2_public.npz \
        [--methods nsga2 nsga3 moead mogls] [--n20 100] [--n50 10] [--n100 10] [--workers 2]

For each method: mean normalized HV on the first ``--n20`` N20A2 instances with the Gap to the
exact fronts of ``--reference`` and how many instances reach the exact front (HV within 1e-9), and
mean HV on the first ``--n50`` N50A3 and ``--n100`` N100A4 instances. ``--limit-method M=K`` runs
method M on the first K instances of every set only (for the slow ones). Runs are kept in
``--out`` (one resumable file per method and set) and the table is written there as ``--table``
(default ``table.md``). Any registered solver can be listed, e.g. ``--methods nsga2 camo camo-ia
--table camo_table.md`` puts the neural solver beside the baselines.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from momtsp_env import REFERENCE_POINTS, dataset, gap
from momtsp_env.atomic import atomic_write

from .runs import solve_instances


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--methods", nargs="+", default=["nsga2", "nsga3", "moead", "mogls"])
    parser.add_argument("--reference", type=Path, default=None, help="exact fronts of N20A2 (hv_norm per instance)")
    parser.add_argument("--n20", type=int, default=100)
    parser.add_argument("--n50", type=int, default=10)
    parser.add_argument("--n100", type=int, default=10)
    parser.add_argument("--limit-method", nargs="*", default=[], metavar="METHOD=K")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("results/moea"))
    parser.add_argument("--table", default="table.md", help="file name of the table in --out")
    args = parser.parse_args(argv)
    limits = {k: int(v) for k, v in (item.split("=") for item in args.limit_method)}
    exact = None
    if args.reference is not None:
        with np.load(args.reference) as data:
            exact = data["hv_norm"]

    rows = []
    for method in args.methods:
        row = {"method": method}
        for name, count in (("N20A2", args.n20), ("N50A3", args.n50), ("N100A4", args.n100)):
            count = min(count, limits.get(method, count))
            if count <= 0:
                continue
            insts = dataset(name, num=count)
            run = solve_instances(
                method, insts, seed=args.seed, ref=REFERENCE_POINTS[name],
                out=args.out / f"{method}_{name}.npz", workers=args.workers,
            )
            cell = {"k": count, "hv": float(np.mean(run.hv)), "time": float(np.mean(run.seconds))}
            if name == "N20A2" and exact is not None:
                best = exact[:count]
                cell["gap"] = gap(cell["hv"], float(np.mean(best)))
                cell["exact"] = int(np.sum(run.hv >= best - 1e-9))
            row[name] = cell
        rows.append(row)

    lines = [
        "| method | N20A2 HV | Gap to exact | exact fronts | s/inst | N50A3 HV | s/inst | N100A4 HV | s/inst |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        cells = [row["method"]]
        c = row.get("N20A2")
        if c:
            cells += [f"{c['hv']:.5f} ({c['k']})", f"{c['gap']:.5f} %" if "gap" in c else "", f"{c.get('exact', '')}/{c['k']}", f"{c['time']:.1f}"]
        else:
            cells += ["", "", "", ""]
        for name in ("N50A3", "N100A4"):
            c = row.get(name)
            cells += [f"{c['hv']:.5f} ({c['k']})", f"{c['time']:.1f}"] if c else ["", ""]
        lines.append("| " + " | ".join(cells) + " |")
    if exact is not None:
        lines.append(f"\nExact N20A2 mean HV over the first {args.n20}: {np.mean(exact[: args.n20]):.5f}. "
                     "(k) = instances measured. Reference points: the paper's.")
    table = "\n".join(lines) + "\n"
    print(table)
    atomic_write(args.out / args.table, lambda f: f.write(table.encode()))


if __name__ == "__main__":
    main()
