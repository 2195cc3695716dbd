"""Quality of the evolutionary baselines at the paper's budgets: HV, Gap to the exact fronts and exact
fronts reached on N20A2, HV on N50A3 and N100A4.

    python -m experiments.scripts.moea_table --fronts ../shared/data/reference/N20A2_public.npz \
        [--methods nsga2 nsga3 moead mogls] [--n20 100] [--n50 10] [--n100 10] [--workers 2] \
        [--cache results/paper] [--set FIELD=VALUE ...] [--table results/moea/table_array.md]

The solves go through the reproduction harness (:mod:`experiments.commands.reproduce`): the same cache as
``momtsp reproduce table1`` (instance ``i`` gets seed ``i``), so what one of them has solved the
other reads. Any registered solver can be listed (``--methods nsga2 camo camo-ia``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from momtsp_env import gap
from momtsp_env.atomic import atomic_write

from experiments.harness.spec import Artefact, Method
from experiments.execute import LocalBackend
from experiments.options import read_fronts
from experiments.harness.scores import collect
from experiments.commands.reproduce import solve_plan
from experiments.harness.plan import build_plan


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--methods", nargs="+", default=["nsga2", "nsga3", "moead", "mogls"])
    parser.add_argument("--fronts", type=Path, default=None, help="exact fronts of N20A2 (hv_norm per instance)")
    parser.add_argument("--n20", type=int, default=100)
    parser.add_argument("--n50", type=int, default=10)
    parser.add_argument("--n100", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--cache", type=Path, default=Path("results/paper"), help="the harness's --out (its cache/ inside)"
    )
    parser.add_argument("--set", nargs="*", default=[], metavar="[SOLVER.]FIELD=VALUE", help="config overrides")
    parser.add_argument("--table", type=Path, default=Path("results/moea/table_array.md"))
    args = parser.parse_args(argv)
    counts = {"N20A2": args.n20, "N50A3": args.n50, "N100A4": args.n100}
    sets = tuple(s for s, k in counts.items() if k > 0)
    methods = tuple(Method(m, m) for m in args.methods)
    artefact = Artefact("moea", "MOEA quality", sets, methods, {m.label: counts for m in methods})
    plan = build_plan(artefact, out=args.cache, overrides=args.set)
    for cell in plan.cells:
        if cell.status:
            raise ValueError(f"{cell.method.label}: {cell.status}")
    solve_plan(plan, LocalBackend(args.workers))
    exact = None
    if args.fronts is not None:
        exact = read_fronts(args.fronts)
    rows = {(r.label, r.set_name): r for r in collect(plan)}
    lines = [
        "| method | N20A2 HV | Gap to exact | exact fronts | s/inst | N50A3 HV | s/inst | N100A4 HV | s/inst |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for m in args.methods:
        cells = [m]
        r = rows.get((m, "N20A2"))
        if r is not None and r.n:
            best = exact[: r.n] if exact is not None else None
            cells += [
                f"{r.hv.mean():.5f} ({r.n})",
                f"{gap(r.hv.mean(), best.mean()):.5f} %" if best is not None else "",
                f"{int(np.sum(r.hv >= best - 1e-9))}/{r.n}" if best is not None else "",
                f"{r.seconds.mean():.1f}",
            ]
        else:
            cells += ["", "", "", ""]
        for s in ("N50A3", "N100A4"):
            r = rows.get((m, s))
            cells += [f"{r.hv.mean():.5f} ({r.n})", f"{r.seconds.mean():.1f}"] if r is not None and r.n else ["", ""]
        lines.append("| " + " | ".join(cells) + " |")
    if exact is not None:
        lines.append(
            f"\nExact N20A2 mean HV over the first {args.n20}: {np.mean(exact[: args.n20]):.5f}. (k) = instances "
            f"measured (instance i, seed i); reference points: the paper's; cache: {args.cache / 'cache'}."
        )
    table = "\n".join(lines) + "\n"
    print(table)
    atomic_write(args.table, lambda f: f.write(table.encode()))


if __name__ == "__main__":
    main()
