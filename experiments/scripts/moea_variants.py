"""Two configs of one MOEA paired by instance: does a variant help, or hurt where the default already reaches
the best-known fronts? (issue 43, item 3: the route exchange, a warm start from CAMO-LS's front.)

    python -m experiments.scripts.moea_variants [--sets N20A2 N50A3 N100A4 N100A6 N150A4 N200A4 N200A6]
        [--instances 6] [--method nsga2] [--base ox:crossover=ox] [--variant route:crossover=route]
        [--set time_limit=10] [--out results/moea/crossover]

``--base`` and ``--variant`` are ``NAME:FIELD=VALUE,FIELD=VALUE`` (``NAME:`` alone: the default config);
``--set FIELD=VALUE`` applies to both. Instance ``i`` of each standard set runs with seed ``i``, once per
config, one core. Each solve's normalized HV (the paper's reference points) and seconds are appended to
``OUT/runs.csv`` as it ends (atomically: the whole file is rewritten); a (set, instance, config name) already
there is not solved again, so an interrupted check resumes. ``OUT/check.md`` is written from every row present:
per set, each config's mean HV and seconds, and the paired Wilcoxon test of the variant's per-instance HV
against the base's (Holm over the sets).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from momtsp_env import REFERENCE_POINTS, dataset, normalized_hv
from momtsp_env.atomic import atomic_write_text
from solvers import get_solver

from experiments.harness.report import csv_text
from experiments.harness.stats import mark_all, paired_test
from experiments.options import method_overrides
from experiments.provenance import cpu_model

DEFAULT_SETS = ("N20A2", "N50A3", "N100A4", "N100A6", "N150A4", "N200A4", "N200A6")


def parse_config(text: str, method: str) -> tuple[str, dict]:
    """``NAME:FIELD=VALUE,FIELD=VALUE`` (or ``NAME:``) as ``(name, overrides)``."""
    name, sep, rest = text.partition(":")
    if not sep or not name:
        raise ValueError(f"a config is NAME:FIELD=VALUE,... (NAME: alone for the default), got {text!r}")
    return name, method_overrides([item for item in rest.split(",") if item], method)


def read_runs(path: Path) -> list[dict]:
    """The rows of ``runs.csv`` (empty when it does not exist yet)."""
    if not path.exists():
        return []
    with path.open() as f:
        return list(csv.DictReader(f))


def write_runs(path: Path, rows: list[dict]) -> None:
    """``rows`` as ``path``'s csv, atomically."""
    atomic_write_text(path, csv_text(rows))


def report(rows: list[dict], method: str, base: str, variant: str, described: str) -> str:
    """The markdown table of ``rows``: per set, each config's mean HV and seconds, ``variant`` against ``base``."""
    sets = list(dict.fromkeys(r["set"] for r in rows))
    names = (base, variant)

    def of(set_name: str, name: str) -> list[dict]:
        return [r for r in rows if r["set"] == set_name and r["config"] == name]

    tests = [
        paired_test(
            variant,
            base,
            set_name,
            {r["instance"]: float(r["hv"]) for r in of(set_name, variant)},
            {r["instance"]: float(r["hv"]) for r in of(set_name, base)},
        )
        for set_name in sets
    ]
    lines = [
        f"# {method}: {variant} against {base}",
        "",
        f"Produced by `python -m experiments.scripts.moea_variants {described}`; seed = instance index, one core "
        f"per solve, CPU: {', '.join(sorted({r['cpu'] for r in rows}))}. HV: normalized, the paper's reference "
        f"points. Test: paired Wilcoxon of per-instance HV, {variant} - {base}, Holm over the sets (+ / - / ≈ at "
        "α = 0.05; `n=k` alone: fewer than 5 pairs).",
        "",
        f"| set | n | HV {base} | HV {variant} | {variant} - {base} | s/inst {base} | s/inst {variant} | time ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for set_name, test in zip(sets, mark_all(tests)):
        hv = {c: np.mean([float(r["hv"]) for r in of(set_name, c)] or [np.nan]) for c in names}
        sec = {c: np.mean([float(r["seconds"]) for r in of(set_name, c)] or [np.nan]) for c in names}
        lines.append(
            f"| {set_name} | {test.n} | {hv[base]:.5f} | {hv[variant]:.5f} | {test.cell()} | {sec[base]:.1f} | "
            f"{sec[variant]:.1f} | {sec[variant] / sec[base]:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sets", nargs="+", default=list(DEFAULT_SETS))
    parser.add_argument("--instances", type=int, default=6)
    parser.add_argument("--method", default="nsga2")
    parser.add_argument("--base", default="ox:crossover=ox")
    parser.add_argument("--variant", default="route:crossover=route")
    parser.add_argument("--set", dest="common", nargs="*", default=[], metavar="FIELD=VALUE")
    parser.add_argument("--out", type=Path, default=Path("results/moea/crossover"))
    args = parser.parse_args(argv)
    common = method_overrides(args.common, args.method)
    configs = dict(parse_config(text, args.method) for text in (args.base, args.variant))
    if len(configs) != 2:
        raise ValueError(f"--base and --variant need two names, got {args.base!r} and {args.variant!r}")
    base, variant = configs
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "runs.csv"
    rows = read_runs(path)
    done = {(r["set"], r["instance"], r["config"]) for r in rows}
    cpu = cpu_model()
    for set_name in args.sets:
        for i, inst in enumerate(dataset(set_name, num=args.instances)):
            for name, overrides in configs.items():
                if (set_name, str(i), name) in done:
                    continue
                solver = get_solver(args.method, **common, **overrides, progress=False)
                solver.prepare()
                start = time.perf_counter()
                result = solver.solve(inst, seed=i)
                seconds = time.perf_counter() - start
                hv = normalized_hv(result.points, REFERENCE_POINTS[set_name])
                rows.append(
                    {
                        "set": set_name,
                        "instance": str(i),
                        "config": name,
                        "hv": repr(hv),
                        "seconds": f"{seconds:.3f}",
                        "cpu": cpu,
                    }
                )
                write_runs(path, rows)
                print(f"{set_name}#{i} {name}: HV {hv:.5f} in {seconds:.1f} s", flush=True)
    described = " ".join(
        [f"--method {args.method}", f"--base {args.base}", f"--variant {args.variant}", f"--out {args.out}"]
        + ([f"--set {' '.join(args.common)}"] if args.common else [])
    )
    atomic_write_text(args.out / "check.md", report(rows, args.method, base, variant, described))
    print(f"wrote {args.out / 'check.md'}")


if __name__ == "__main__":
    main()
