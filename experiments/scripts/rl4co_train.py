"""RL4CO on the calibration tasks, run inside RL4CO's own venv (it imports nothing of this project).

``--task tsp``: ``POMO(TSPEnv(num_loc=21), batch_size=64)`` with RL4CO's documented defaults (Adam
1e-4, shared K-start baseline, K = 21 starts). ``--task mtsp2``: two agents on the makespan alone,
``MTSPEnv(num_loc=21, 2 agents, cost_type="minmax")``; POMO does not run on it (RL4CO 0.7.0's
multi-start indexes past its 20 targets), so RL4CO's Attention Model with its defaults trains it
(``AttentionModel(env, batch_size=64)``: rollout baseline, Adam 1e-4) and decodes greedily.

Both train under ``RL4COTrainer`` (its gradient clipping at 1.0) on the CPU in float32: the trainer's
default "16-mixed" falls back to bf16-mixed on a CPU, emulated on one without bfloat16 instructions,
and CAMO's loop trains in float32 too. One epoch = ``--instances-per-epoch`` fresh instances of
RL4CO's own generator (seeded). After every epoch it prints one JSON line ``{"epoch", "instances",
"cpu_s"[, "gap_pct", "lengths"]}`` on stdout: ``cpu_s`` is this process's CPU time spent training
(the evaluations' time left out), and at the ``--eval-epochs`` the greedy costs of the test set's
instances (tsp: the tour length, best of K = 21 starts, no augmentation; mtsp2: the makespan of one
greedy rollout). The driver (:mod:`experiments.scripts.calibrate_rl4co`) reads those lines and
writes the curve. A Lightning checkpoint after every epoch (``--dir/last.ckpt``) lets a killed run
resume.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np
import torch


def _evaluate(model, env, coords: np.ndarray, task: str) -> np.ndarray:
    """Greedy costs ``(I,)`` of ``coords: (I, 21, 2)`` (depot row 0): tsp the best of the 21 starts' tour
    lengths, mtsp2 one rollout's makespan."""
    from tensordict import TensorDict
    from rl4co.utils.ops import unbatchify

    model.policy.eval()
    data = {"locs": torch.as_tensor(coords, dtype=torch.float32)}
    if task == "mtsp2":
        data["num_agents"] = torch.full((len(coords),), 2)
    with torch.inference_mode():
        td = env.reset(TensorDict(data, batch_size=[len(coords)]))
        if task == "tsp":
            starts = env.get_num_starts(td)
            out = model.policy(td, env, phase="test", decode_type="multistart_greedy", num_starts=starts)
            reward = unbatchify(out["reward"], starts).max(dim=1).values  # (I,)
        else:
            reward = model.policy(td, env, phase="test", decode_type="greedy")["reward"]
    model.policy.train()
    return -reward.double().numpy()


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dir", required=True, help="where the Lightning checkpoints go (resumed from last.ckpt)")
    parser.add_argument("--testset", required=True, help="npz with coords (I, 21, 2) and opt (I,), the optimal costs")
    parser.add_argument("--task", default="tsp", choices=["tsp", "mtsp2"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--instances-per-epoch", type=int, default=10_048)
    parser.add_argument("--eval-epochs", default="1,2,3,5,10,20,30")
    return parser.parse_args(argv)


def _model(task: str, num_loc: int, instances_per_epoch: int):
    """``(env, model)``: POMO on ``TSPEnv`` (task tsp), the Attention Model on ``MTSPEnv`` with two agents and
    the makespan (task mtsp2: RL4CO 0.7.0's POMO fails there), RL4CO's defaults but the batch sizes."""
    from rl4co.envs import MTSPEnv, TSPEnv
    from rl4co.models import POMO, AttentionModel

    sizes = {"batch_size": 64, "train_data_size": instances_per_epoch, "val_data_size": 64}
    if task == "tsp":
        env = TSPEnv(generator_params={"num_loc": num_loc})
        return env, POMO(env, **sizes)
    env = MTSPEnv(generator_params={"num_loc": num_loc, "min_num_agents": 2, "max_num_agents": 2}, cost_type="minmax")
    return env, AttentionModel(env, **sizes)


def main(argv: list[str] | None = None) -> int:
    args = _arguments(argv)
    torch.set_num_threads(1)
    import lightning.pytorch as pl
    from rl4co.utils import RL4COTrainer

    test = np.load(args.testset)
    coords, opt = test["coords"], test["opt"]
    eval_epochs = {int(e) for e in args.eval_epochs.split(",") if e.strip()}
    pl.seed_everything(args.seed, workers=True, verbose=False)
    env, model = _model(args.task, coords.shape[1], args.instances_per_epoch)

    class Curve(pl.Callback):
        """Prints an epoch's row; keeps the training CPU seconds (without evaluations) across resumes."""

        def __init__(self) -> None:
            self.cpu_before, self.eval_cpu, self.started = 0.0, 0.0, time.process_time()

        def state_dict(self) -> dict:
            return {"cpu_s": self.cpu_s()}

        def load_state_dict(self, state: dict) -> None:
            self.cpu_before, self.eval_cpu, self.started = state["cpu_s"], 0.0, time.process_time()

        def cpu_s(self) -> float:
            return self.cpu_before + time.process_time() - self.started - self.eval_cpu

        def on_train_epoch_end(self, trainer, pl_module) -> None:
            epoch = trainer.current_epoch + 1
            row = {"epoch": epoch, "instances": epoch * args.instances_per_epoch, "cpu_s": round(self.cpu_s(), 1)}
            if epoch in eval_epochs:
                t0 = time.process_time()
                lengths = _evaluate(pl_module, env, coords, args.task)
                self.eval_cpu += time.process_time() - t0
                row.update(gap_pct=float(np.mean(lengths / opt - 1) * 100), lengths=lengths.round(6).tolist())
            print(json.dumps(row), flush=True)

    os.makedirs(args.dir, exist_ok=True)
    ckpt = pl.callbacks.ModelCheckpoint(dirpath=args.dir, save_last=True, save_top_k=0, every_n_epochs=1)
    trainer = RL4COTrainer(
        max_epochs=args.epochs,
        accelerator="cpu",
        devices=1,
        callbacks=[Curve(), ckpt],
        logger=False,
        limit_val_batches=0,
        enable_progress_bar=False,
        precision="32-true",
    )
    last = os.path.join(args.dir, "last.ckpt")
    # the checkpoint is this script's own; it pickles RL4CO's env in the hyperparameters, which torch's weights-only
    # default refuses (a resume failed so before this), and RL4COTrainer.fit does not pass Lightning's weights_only
    os.environ["TORCH_FORCE_NO_WEIGHTS_ONLY_LOAD"] = "1"
    trainer.fit(model, ckpt_path=last if os.path.isfile(last) else None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
