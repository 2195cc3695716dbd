"""Quality of the PyVRP epsilon-constraint reference front (the reference-fronts issue's table).

    python -m experiments.scripts.reference_table --fronts ../shared/data/reference/N20A2_public.npz \
        [--n20 20] [--n50 10] [--n100 10] [--budget 2.0] [--workers 2]

For each per-solve budget in ``--budget`` and ``2 * --budget`` (convergence): mean normalized HV on
the first ``--n20`` N20A2 instances with the Gap to the exact fronts, and mean HV and time per
instance on the first ``--n50`` N50A3 and ``--n100`` N100A4 instances. Resumable runs in ``--out``;
the table is written there as ``table.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from momtsp_env import REFERENCE_POINTS, dataset, gap
from momtsp_env.atomic import atomic_write

from experiments.run_files import solve_instances


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fronts", type=Path, default=None, help="exact fronts of N20A2 (hv_norm per instance)")
    parser.add_argument("--n20", type=int, default=20)
    parser.add_argument("--n50", type=int, default=10)
    parser.add_argument("--n100", type=int, default=10)
    parser.add_argument("--budget", type=float, default=2.0, help="seconds per PyVRP solve (also run at twice this)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("results/reference"))
    args = parser.parse_args(argv)
    exact = None
    if args.fronts is not None:
        with np.load(args.fronts) as data:
            exact = data["hv_norm"]
    lines = [
        "| s/solve | N20A2 HV | Gap to exact | s/inst | N50A3 HV | s/inst | N100A4 HV | s/inst |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for budget in (args.budget, 2 * args.budget):
        cells = [f"{budget:g}"]
        for name, count in (("N20A2", args.n20), ("N50A3", args.n50), ("N100A4", args.n100)):
            if count <= 0:
                cells += [""] * (3 if name == "N20A2" else 2)
                continue
            run = solve_instances(
                "reference",
                dataset(name, num=count),
                label=name,
                seed=args.seed,
                overrides={"time_per_solve": budget},
                ref=REFERENCE_POINTS[name],
                store=args.out / "cache",
                out=args.out / f"reference_{budget:g}s_{name}.npz",
                workers=args.workers,
            )
            hv = float(np.mean(run.hv))
            cells.append(f"{hv:.5f} ({count})")
            if name == "N20A2":
                cells.append(f"{gap(hv, float(np.mean(exact[:count]))):.4f} %" if exact is not None else "")
            cells.append(f"{np.mean(run.seconds):.1f}")
        lines.append("| " + " | ".join(cells) + " |")
    table = "\n".join(lines) + "\n"
    print(table)
    atomic_write(args.out / "table.md", lambda f: f.write(table.encode()))


if __name__ == "__main__":
    main()
