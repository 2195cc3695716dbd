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
- ``decodings --run DIR --epoch E --label L``: that run's snapshot after E epochs decoded every way of
  :data:`DECODINGS` (forced starts, free greedy, free sampled, every node the depot),
  ``results/camo/calibration_decodings.csv``.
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


def write_rows(path: Path, rows: list[dict], fields: tuple[str, ...] = FIELDS) -> None:
    """``rows`` as csv (the columns ``fields``, a curve's by default), written whole or not at all."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=fields, extrasaction="ignore")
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
    cmd = [
        python,
        "-m",
        "experiments.scripts.rl4co_train",
        "--task",
        task,
        "--dir",
        str(scratch / f"{stem}-s{seed}"),
        "--testset",
        str(make_testset(task)),
        "--seed",
        str(seed),
        "--epochs",
        str(epochs),
        "--eval-epochs",
        ",".join(map(str, EVAL_EPOCHS)),
    ]
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"}) as proc:
        for line in proc.stdout:
            if not line.startswith("{"):
                continue
            row = json.loads(line)
            rows[row["epoch"]] = {"task": task, "label": label, "seed": seed, **row}
            write_rows(path, [rows[e] for e in sorted(rows)])
            print(
                f"{label} seed {seed}: epoch {row['epoch']}, {row['instances']} instances, {row['cpu_s']} CPU s"
                + (f", gap {row['gap_pct']:.2f} %" if "gap_pct" in row else ""),
                flush=True,
            )
    if proc.returncode:
        raise SystemExit(f"RL4CO's run stopped with exit code {proc.returncode}; rerun the same command to resume it")
    return path


#: how a CAMO model may decode the test set (:func:`camo_costs`): name -> (first nodes, sampled rollouts or 0
#: for greedy, every node made the depot); rollouts per instance in the name
DECODINGS = {
    "forced K=20 (CAMO's own)": ("forced", 0, False),
    "free greedy K=1": ("free", 0, False),
    "free sampled K=20": ("free", 20, False),
    "free sampled K=100": ("free", 100, False),
    "every node the depot K=21": ("free", 0, True),
}
#: the decodings' table (one row per model, decoding)
DECODINGS_CSV = OUT.parent / "calibration_decodings.csv"
DECODING_FIELDS = ("task", "label", "seed", "epoch", "instances", "decoding", "gap_pct")
#: the seed of the sampled decodings' uniforms
SAMPLE_SEED = 0


def camo_costs(model, coords: np.ndarray, decoding: str, task: str = "tsp") -> np.ndarray:
    """Costs ``(I,)`` of CAMO on ``coords: (I, N, 2)`` under ``task``'s preference (tsp: one agent, the tour
    length; mtsp2: two agents, the makespan, preference (0, 1)), decoded as :data:`DECODINGS` names: the best
    of K = n greedy rollouts from the depot with agent 0's first target forced to each target, of one free
    greedy rollout, of K free sampled rollouts (uniforms seeded by :data:`SAMPLE_SEED`), or (one agent only)
    of one free greedy rollout from each node made the depot."""
    import torch

    from camo.reinforce import depot_rotations, seeded_generator

    first_rule, samples, rotated = DECODINGS[decoding]
    x = torch.as_tensor(coords, dtype=torch.float32)
    i, n_nodes, _ = x.shape
    agents, column = TASKS[task][:2]
    if rotated and agents != 1:
        raise ValueError(f"rotated decoding makes every node the depot: one agent only, not task {task!r}")
    if rotated:  # row r of instance i: node r made the depot
        x = depot_rotations(x)[0].reshape(i * n_nodes, n_nodes, 2)
    dist = (x[:, :, None] - x[:, None]).norm(dim=-1)
    pref = torch.tensor([[0.5, 0.5] if agents == 1 else [0.0, 1.0]]).expand(len(x), 2)
    first = torch.arange(1, n_nodes)[None].expand(len(x), n_nodes - 1) if first_rule == "forced" else None
    uniforms = None
    if samples:
        uniforms = torch.rand(
            len(x), samples, n_nodes - 1 + agents, model.draws_per_step(agents), generator=seeded_generator(SAMPLE_SEED)
        )
    with torch.no_grad():
        enc = model.encode(x, pref)
        out = model.rollout(enc, x, dist, torch.arange(len(x)), agents, first, uniforms=uniforms)
    cost = out.objectives[..., column].double()  # (rows, K): the tour's length, or the makespan
    best = cost.min(dim=1).values
    return (best.view(i, n_nodes).min(dim=1).values if rotated else best).numpy()


def run_decodings(run: Path, epoch: int, label: str, seed: int, task: str = "tsp") -> Path:
    """The gap of the run's snapshot ``epoch`` under every decoding of :data:`DECODINGS` that ``task`` allows,
    merged into :data:`DECODINGS_CSV` (a row per label, seed, epoch and decoding)."""
    import torch

    from camo.checkpoint import load_model

    torch.set_num_threads(1)
    coords, opt = load_testset(task)
    log = {int(r["epoch"]) + 1: r for r in read_rows(run / "log.csv")}
    snap = run / "snapshots" / f"e{epoch:04d}.pt"
    if not snap.is_file() or epoch not in log:
        raise SystemExit(f"{run} has no snapshot and log row of epoch {epoch}")
    model = load_model(snap).eval()
    key = (task, label, str(seed), str(epoch))
    rows = [r for r in read_rows(DECODINGS_CSV) if (r["task"], r["label"], r["seed"], r["epoch"]) != key]
    for name, (_, _, rotated) in DECODINGS.items():
        if rotated and TASKS[task][0] != 1:
            continue
        gap = float(np.mean(camo_costs(model, coords, name, task) / opt - 1) * 100)
        rows.append(
            {
                "task": task,
                "label": label,
                "seed": seed,
                "epoch": epoch,
                "instances": log[epoch]["instances"],
                "decoding": name,
                "gap_pct": f"{gap:.4f}",
            }
        )
        print(f"{label} seed {seed} epoch {epoch}: {name} {gap:.2f} %", flush=True)
    write_rows(DECODINGS_CSV, rows, DECODING_FIELDS)
    return DECODINGS_CSV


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
        gap = float(np.mean(camo_costs(model, coords, "forced K=20 (CAMO's own)", task) / opt - 1) * 100)
        rotated = (
            float(np.mean(camo_costs(model, coords, "every node the depot K=21") / opt - 1) * 100)
            if task == "tsp"
            else ""
        )
        rows[epoch] = {
            "task": task,
            "label": label,
            "seed": seed,
            "epoch": epoch,
            "instances": log[epoch]["instances"],
            "cpu_s": log[epoch]["cpu_s"],
            "gap_pct": gap,
            "rotated_gap_pct": rotated,
        }
        write_rows(path, [rows[e] for e in sorted(rows)])
        print(
            f"{label}: epoch {epoch}, gap {gap:.2f} %" + (f", rotated {rotated:.2f} %" if rotated != "" else ""),
            flush=True,
        )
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
    p = sub.add_parser("decodings", help="one snapshot of a CAMO run under every decoding (calibration_decodings.csv)")
    p.add_argument("--run", type=Path, required=True)
    p.add_argument("--epoch", type=int, required=True, help="the snapshot: snapshots/eEPOCH.pt (after EPOCH epochs)")
    p.add_argument("--label", required=True)
    p.add_argument("--task", default="tsp", choices=list(TASKS))
    p.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.cmd == "testset":
        print(make_testset(args.task))
    elif args.cmd == "rl4co":
        print(run_rl4co(args.seed, args.epochs, args.python, args.scratch, args.task))
    elif args.cmd == "decodings":
        print(run_decodings(args.run, args.epoch, args.label, args.seed, args.task))
    else:
        print(run_camo(args.run, args.label, args.name, args.seed, args.task))
    return 0


if __name__ == "__main__":
    sys.exit(main())
