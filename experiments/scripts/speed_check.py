"""Do normalised seconds compare across loads? The same NSGA-II solve, timed alone on one core and
as two processes sharing that core, each with the speed index its process measured
(:mod:`experiments.speed`); normalisation should bring the shared runs' seconds back to the lone run's.

    python -m experiments.scripts.speed_check [--core 1] [--n-gen 300] [--out results/speed_check.txt]

Linux only (``taskset``). Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from momtsp_env.atomic import atomic_write

_ONE = """
import json, time
from momtsp_env import dataset
from solvers import get_solver
from experiments.speed import speed_index
solver = get_solver("nsga2", n_gen={n_gen}, progress=False)
inst = dataset("N20A2", num=1)[0]
solver.prepare()
solver.solve(inst, seed=0)
start = time.perf_counter()
solver.solve(inst, seed=0)
seconds = time.perf_counter() - start
print(json.dumps({{"seconds": seconds, "speed": speed_index()}}))
"""


def _run(core: int, copies: int, n_gen: int) -> list[dict]:
    procs = [
        subprocess.Popen(
            ["taskset", "-c", str(core), sys.executable, "-c", _ONE.format(n_gen=n_gen)],
            stdout=subprocess.PIPE,
            text=True,
        )
        for _ in range(copies)
    ]
    return [json.loads(p.communicate(timeout=900)[0].strip().splitlines()[-1]) for p in procs]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--core", type=int, default=1)
    parser.add_argument("--n-gen", type=int, default=300)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    alone = _run(args.core, 1, args.n_gen)
    shared = _run(args.core, 2, args.n_gen)
    base = alone[0]["seconds"] * alone[0]["speed"]
    lines = [
        f"# python -m experiments.scripts.speed_check --core {args.core} --n-gen {args.n_gen}",
        "| run | seconds | speed index | normalised s | raw / alone | normalised / alone |",
        "|---|---|---|---|---|---|",
    ]
    for label, r in [("alone", alone[0])] + [(f"shared {i + 1}/2", r) for i, r in enumerate(shared)]:
        norm = r["seconds"] * r["speed"]
        lines.append(
            f"| {label} | {r['seconds']:.3f} | {r['speed']:.3f} | {norm:.3f} | "
            f"{r['seconds'] / alone[0]['seconds']:.2f} | {norm / base:.2f} |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        atomic_write(args.out, lambda f: f.write(text.encode()))


if __name__ == "__main__":
    main()
