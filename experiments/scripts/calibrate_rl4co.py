"""CAMO's training loop held against RL4CO on the same task (#39). ``tsp``: 20 uniform targets and the
depot with one agent (f1 = f2, the preference does not matter), against RL4CO's POMO; ``mtsp2``: the
same instances with two agents on the makespan alone, against RL4CO's Attention Model (POMO does not
run on RL4CO's MTSP env).

Subcommands (run from the repository root, each resumes where it stopped; ``--task`` picks the task):

- ``testset``: the 100 held-out instances (seed 9100) with their optimal costs from the project's
  exact solver (one agent: Held-Karp; two: the least makespan of the exact front),
  ``results/camo/calibration/testset.npz`` / ``testset-mtsp2.npz``.
- ``rl4co --seed S``: trains RL4CO in its own venv (``--python``, default ``.venv-rl4co``;
  :mod:`experiments.scripts.rl4co_train`) and writes its curve, ``rl4co-pomo-s{S}.csv`` /
  ``rl4co-am-mtsp2-s{S}.csv``.
- ``camo --run DIR --label L --name F``: the curve of a ``momtsp train`` run on the same task (its
  ``snapshots/`` and ``log.csv``; the commands are in ``results/camo/calibration.md``), ``F.csv``.
- the report, ``results/camo/calibration.{md,csv,png}`` from every curve present, is
  ``python -m experiments.scripts.calibration_report``.

Every curve row: training instances, the training process's CPU seconds (one thread, evaluations
left out) and the mean gap (%) of greedy decoding to the optimum on the test set. RL4CO decodes its
own way (POMO: K = 21 starts, every node first, no augmentation; AM: one greedy rollout); CAMO its
paper's way, K = n = 20 starts (the depot first, agent 0's first target forced to each target), and
on ``tsp``, as ``rotated_gap_pct``, POMO's way: each of the 21 nodes made the depot once, one free
greedy rollout from each, best of 21.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from momtsp_env.atomic import atomic_write

OUT = Path("results/camo/calibration")
TESTSET_SEED, TEST_INSTANCES, N_TARGETS = 9100, 100, 20
EVAL_EPOCHS = (1, 2, 3, 5, 10, 20, 25, 30)
FIELDS = ("task", "label", "seed", "epoch", "instances", "cpu_s", "gap_pct", "rotated_gap_pct")
#: task -> (agents, objective column of (f1, f2) that is the cost, RL4CO's model, its curve's file stem)
TASKS = {"tsp": (1, 0, "POMO", "rl4co-pomo"), "mtsp2": (2, 1, "AM", "rl4co-am-mtsp2")}


def testset_path(task: str) -> Path:
    return OUT / ("testset.npz" if task == "tsp" else f"testset-{task}.npz")


def make_testset(task: str = "tsp") -> Path:
    """The test instances ``coords: (I, 21, 2)`` (depot row 0) and their optimal costs ``opt: (I,)`` (the
    tour length with one agent; with two, the least makespan of the exact front)."""
    from momtsp_env import Instance
    from solvers.exact import exact_front

    path = testset_path(task)
    if path.is_file():
        return path
    agents, column = TASKS[task][:2]
    rng = np.random.default_rng(TESTSET_SEED)
    coords = rng.random((TEST_INSTANCES, N_TARGETS + 1, 2))
    opt = np.array([exact_front(Instance(c, agents))[0][:, column].min() for c in coords])
    atomic_write(path, lambda f: np.savez(f, coords=coords, opt=opt))
    return path


def load_testset(task: str = "tsp") -> tuple[np.ndarray, np.ndarray]:
    data = np.load(make_testset(task))
    return data["coords"], data["opt"]


def write_rows(path: Path, rows: list[dict]) -> None:
    """``rows`` as csv (the columns of :data:`FIELDS`), written whole or not at all."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=FIELDS, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write(path, lambda f: f.write(text.getvalue().encode()))


def read_rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def run_rl4co(seed: int, epochs: int, python: str, scratch: Path, task: str = "tsp") -> Path:
    """Train RL4CO on ``task`` (resuming its checkpoint in ``scratch``), writing its curve row by row."""
    stem = TASKS[task][3]
    path = OUT / f"{stem}-s{seed}.csv"
    label = f"RL4CO {TASKS[task][2]}"
    rows = {int(r["epoch"]): r for r in read_rows(path)}
    cmd = [python, "-m", "experiments.scripts.rl4co_train", "--task", task, "--dir", str(scratch / f"{stem}-s{seed}"),
           "--testset", str(make_testset(task)), "--seed", str(seed), "--epochs", str(epochs),
           "--eval-epochs", ",".join(map(str, EVAL_EPOCHS))]
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"}) as proc:
        for line in proc.stdout:
            if not line.startswith("{"):
                continue
            row = json.loads(line)
            rows[row["epoch"]] = {"task": task, "label": label, "seed": seed, **row}
            write_rows(path, [rows[e] for e in sorted(rows)])
            print(f"{label} seed {seed}: epoch {row['epoch']}, {row['instances']} instances, {row['cpu_s']} CPU s"
                  + (f", gap {row['gap_pct']:.2f} %" if "gap_pct" in row else ""), flush=True)
    if proc.returncode:
        raise SystemExit(f"RL4CO's run stopped with exit code {proc.returncode}; rerun the same command to resume it")
    return path


def camo_costs(model, coords: np.ndarray, rotated: bool, task: str = "tsp") -> np.ndarray:
    """Greedy costs ``(I,)`` of CAMO on ``coords: (I, N, 2)`` under ``task``'s preference (tsp: one agent, the
    tour length; mtsp2: two agents, the makespan, preference (0, 1)): K = n starts from the depot, or
    (``rotated``, one agent only) the best of one free rollout from each node made the depot."""
    import torch

    from camo.reinforce import depot_rotations

    x = torch.as_tensor(coords, dtype=torch.float32)
    i, n_nodes, _ = x.shape
    if rotated:  # row r of instance i: node r made the depot
        x = depot_rotations(x)[0].reshape(i * n_nodes, n_nodes, 2)
    agents, column = TASKS[task][:2]
    if rotated and agents != 1:
        raise ValueError(f"rotated decoding makes every node the depot: one agent only, not task {task!r}")
    dist = (x[:, :, None] - x[:, None]).norm(dim=-1)
    pref = torch.tensor([[0.5, 0.5] if agents == 1 else [0.0, 1.0]]).expand(len(x), 2)
    with torch.no_grad():
        enc = model.encode(x, pref)
        first = None if rotated else torch.arange(1, n_nodes)[None].expand(len(x), n_nodes - 1)
        out = model.rollout(enc, x, dist, torch.arange(len(x)), agents, first)
    cost = out.objectives[..., column].double()  # (rows, K): the tour's length, or the makespan
    best = cost.min(dim=1).values
    return (best.view(i, n_nodes).min(dim=1).values if rotated else best).numpy()


def run_camo(run: Path, label: str, name: str, seed: int, task: str = "tsp") -> Path:
    """The curve of the CAMO run in ``run``: its snapshots at :data:`EVAL_EPOCHS` on ``task``'s test set."""
    import torch

    from camo.checkpoint import load_model

    torch.set_num_threads(1)
    path = OUT / f"{name}.csv"
    coords, opt = load_testset(task)
    rows = {int(r["epoch"]): r for r in read_rows(path)}
    log = {int(r["epoch"]) + 1: r for r in read_rows(run / "log.csv")}  # log row e = after e + 1 epochs
    for epoch in EVAL_EPOCHS:
        snap = run / "snapshots" / f"e{epoch:04d}.pt"
        if epoch in rows or not snap.is_file() or epoch not in log:
            continue
        model = load_model(snap).eval()
        gap = float(np.mean(camo_costs(model, coords, False, task) / opt - 1) * 100)
        rotated = float(np.mean(camo_costs(model, coords, True) / opt - 1) * 100) if task == "tsp" else ""
        rows[epoch] = {"task": task, "label": label, "seed": seed, "epoch": epoch, "instances": log[epoch]["instances"],
                       "cpu_s": log[epoch]["cpu_s"], "gap_pct": gap, "rotated_gap_pct": rotated}
        write_rows(path, [rows[e] for e in sorted(rows)])
        print(f"{label}: epoch {epoch}, gap {gap:.2f} %" + (f", rotated {rotated:.2f} %" if rotated != "" else ""),
              flush=True)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("testset")
    p.add_argument("--task", default="tsp", choices=list(TASKS))
    p = sub.add_parser("rl4co")
    p.add_argument("--task", default="tsp", choices=list(TASKS))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=30, help="epochs of 10,048 instances")
    p.add_argument("--python", default=".venv-rl4co/bin/python", help="the python of RL4CO's venv")
    p.add_argument("--scratch", type=Path, default=Path("scratch/calibration"), help="its Lightning checkpoints")
    p = sub.add_parser("camo")
    p.add_argument("--run", type=Path, required=True)
    p.add_argument("--label", required=True, help="the loop's name in the table and the plot")
    p.add_argument("--name", required=True, help="the curve's file, results/camo/calibration/NAME.csv")
    p.add_argument("--task", default="tsp", choices=list(TASKS))
    p.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.cmd == "testset":
        print(make_testset(args.task))
    elif args.cmd == "rl4co":
        print(run_rl4co(args.seed, args.epochs, args.python, args.scratch, args.task))
    else:
        print(run_camo(args.run, args.label, args.name, args.seed, args.task))
    return 0


if __name__ == "__main__":
    sys.exit(main())
