"""Training of CAMO and MO-PARCO per Algorithm 1 (the REINFORCE step: :mod:`camo.reinforce`), with
validation (:mod:`camo.validation`), checkpoints and resume.

``train(out_dir, cfg, model_cfg)`` writes ``last.pt`` (the full training checkpoint: model,
optimiser, counters, log; every epoch and every ``save_every_s`` seconds; the one before it is kept as
``last.prev.pt`` until the new one is whole), ``best.pt`` (the weights of the epoch with the best
mean validation HV), ``log.csv``, and with ``snapshot_every`` the weights after every k-th epoch in
``snapshots/`` (named by the epochs done). ``resume=True`` restores model, optimiser and counters, so a
resumed run continues bit for bit (every step's randomness comes from (seed, epoch, step[, rank])).

Multi-process: run under ``torchrun``; each rank takes ``batch_size / world_size`` instances and
DistributedDataParallel averages the gradients (gloo on CPU, nccl on CUDA). AMP (bfloat16 autocast)
on CUDA when ``amp`` is set. Memory is bounded by ``max_rollouts`` (the REINFORCE step's chunks;
results/camo/bench_train.txt has the measured peaks).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path

import torch
import torch.distributed as dist
from tqdm.auto import tqdm

from momtsp_env.atomic import atomic_write

from .checkpoint import (
    CheckpointError,
    build_model,
    load_model,
    load_weights,
    model_config,
    policy_name,
    read_checkpoint,
    save_checkpoint,
)
from .device import torch_device
from .config import VALIDATION, CAMOConfig, Stage, TrainConfig
from .model import compile_decoder as compile_model
from .reinforce import BACKWARD_RANGE, train_step, world
from .self_improve import LabelMap, ensure_labels, label_chunks, self_improve_step, store_for
from .validation import score, validate, validation_sets

__all__ = ["TrainConfig", "Stage", "LOG_FIELDS", "BACKWARD_RANGE", "train", "train_step", "validation_sets", "validate"]


def _agreed(flag: bool, size: int, device: torch.device) -> bool:
    """Rank 0's ``flag`` on every rank (so that all DDP processes stop at the same step)."""
    if size == 1:
        return flag
    value = torch.tensor([1 if flag else 0], device=device)
    dist.broadcast(value, src=0)
    return bool(value.item())


LOG_FIELDS = (
    "epoch",
    "instances",
    "wall_s",
    "cpu_s",
    "loss",
    "reward",
    "label_gain",
    "labelled",
    "label_s",
    "step_s",
    "label_cpu_s",
    "label_ls_cpu_s",
    *(f"val_hv_{name}" for name, *_ in VALIDATION),
)


def _write_log(path: Path, rows: list[dict]) -> None:
    def write(f):
        text = io.StringIO()
        fields = [f for f in LOG_FIELDS if any(f in row for row in rows)] or list(LOG_FIELDS[:5])
        writer = csv.DictWriter(text, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
        f.write(text.getvalue().encode())

    atomic_write(path, write)


def _read_resumable(path: Path, previous: Path) -> dict:
    """``path``'s checkpoint, or the previous one (with a warning) when ``path`` is missing or damaged."""
    try:
        return read_checkpoint(path)
    except (CheckpointError, FileNotFoundError) as exc:
        if not previous.is_file():
            raise
        warnings.warn(f"{exc}; resuming from the previous checkpoint {previous} instead", stacklevel=3)
        return read_checkpoint(previous)


def _catch_stop_signals(trainer) -> dict:
    """Make SIGTERM and SIGINT (where not ignored, as in a ``nohup`` background job) ask ``trainer`` to stop after
    its current step, with a checkpoint; returns the handlers replaced (none outside the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return {}

    def ask(signum, _frame) -> None:
        trainer.stop_signal = signum

    saved = {}
    for signum in (signal.SIGTERM, signal.SIGINT):
        if signal.getsignal(signum) is not signal.SIG_IGN:
            saved[signum] = signal.signal(signum, ask)
    return saved


def _save_keeping_previous(path: Path, previous: Path, data: dict) -> None:
    """Write ``data`` to ``path``; the file it replaces becomes ``previous`` only once the new one is whole."""
    tmp = path.with_name(f".{path.name}.new")
    save_checkpoint(tmp, data)
    if path.exists():
        os.replace(path, previous)
    os.replace(tmp, path)


def _start(ckpt_path: Path, prev_path: Path, cfg, model_cfg, resume: bool, init_from, wall_overrides):
    """``(cfg, model_cfg, model, optimizer state, counters, log)`` of a new or a resumed run."""
    counters = {"epoch": 0, "step": 0, "instances": 0, "wall_s": 0.0, "loss_sum": 0.0, "reward_sum": 0.0}
    if not resume:
        if ckpt_path.exists():
            raise FileExistsError(
                f"{ckpt_path} exists; pass resume=True (--resume) to continue it or choose another out_dir"
            )
        cfg, model_cfg = cfg or TrainConfig(), model_cfg or CAMOConfig()
        torch.manual_seed(cfg.seed)
        model = build_model(model_cfg) if init_from is None else load_model(init_from, model_cfg)
        return cfg, model_cfg, model, None, counters, []
    data = _read_resumable(ckpt_path, prev_path)
    stored_cfg, stored_model = TrainConfig.from_dict(data["train_config"]), model_config(data)
    for given, stored, what in ((cfg, stored_cfg, "train"), (model_cfg, stored_model, "model")):
        if given is not None and given != stored:
            raise CheckpointError(f"{ckpt_path}: --resume with a different {what} config ({given} vs stored {stored})")
    allowed = {"epochs", "max_wall_s", "save_every_s", "snapshot_every"}  # none changes what a step computes
    extra = sorted(set(wall_overrides or {}) - allowed)
    if extra:
        raise ValueError(f"resume continues the stored configs (only {sorted(allowed)} may change); drop {extra}")
    model = build_model(stored_model)
    load_weights(model, data["model"], str(ckpt_path))
    cfg = dataclasses.replace(stored_cfg, **(wall_overrides or {}))
    return cfg, stored_model, model, data["optimizer"], dict(data["progress"]), list(data["log"])


def train(
    out_dir: str | os.PathLike,
    cfg: TrainConfig | None = None,
    model_cfg: CAMOConfig | None = None,
    *,
    resume: bool = False,
    init_from: str | os.PathLike | None = None,
    device: str | None = None,
    progress: bool = True,
    wall_overrides: dict | None = None,
    label_map: LabelMap | None = None,
    compile_decoder: bool = False,
) -> Path:
    """Train into ``out_dir``; returns the path of ``last.pt`` (see the module doc for the files).

    Args:
        cfg, model_cfg: the training and model configs of a new run (``MOPARCOConfig`` trains MO-PARCO).
        resume: continue the run in ``out_dir`` exactly where its checkpoint stopped (its stored
            configs are used; passing different ones is an error).
        init_from: start a new run from the weights of another checkpoint (a later curriculum phase).
        device: ``"cpu"``, ``"cuda"``, ... (default: cuda when available, else cpu).
        progress: show a tqdm bar (rank 0).
        wall_overrides: with ``resume``, new ``epochs`` (extend the run; no schedule depends on the
            total), ``max_wall_s``, ``save_every_s`` or ``snapshot_every``; none changes what a step computes.
        label_map: ``mode="self-improve"``: where the labels are computed (a pool's or Ray's map of
            :func:`camo.pseudo_labels.label_chunk`; default: in this process). Labels go to
            ``out_dir/labels``.
        compile_decoder: compile CAMO's per-step decoder functions (:func:`camo.model.compile_decoder`;
            the same gradients to float tolerance, so a run resumed with a different choice continues
            to float tolerance, not bit for bit).
    """
    run = _Run(Path(out_dir), cfg, model_cfg, resume, init_from, device, wall_overrides)
    if compile_decoder:
        compile_model(run.model)
    return run.train(progress, label_map)


class _Run:
    """One training run: its model, optimiser, counters and log, the files it writes, and its loop."""

    def __init__(self, out: Path, cfg, model_cfg, resume: bool, init_from, device, wall_overrides) -> None:
        self.out = out
        self.ckpt_path, self.log_path, self.best_path = out / "last.pt", out / "log.csv", out / "best.pt"
        self.prev_path = out / "last.prev.pt"  # the checkpoint before last.pt, kept until a newer one is whole
        self.rank, self.size = world()
        dev = torch_device(device)
        if dev.type == "cuda" and self.size > 1:
            dev = torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
        self.dev = dev
        self.cfg, self.model_cfg, self.model, opt_state, self.counters, self.log = _start(
            self.ckpt_path, self.prev_path, cfg, model_cfg, resume, init_from, wall_overrides
        )
        self.model.to(dev).train()
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=self.cfg.lr, weight_decay=self.cfg.weight_decay)
        if opt_state is not None:
            self.optimizer.load_state_dict(opt_state)
        self.wrapped: torch.nn.Module = self.model
        if self.size > 1:
            from torch.nn.parallel import DistributedDataParallel

            self.wrapped = DistributedDataParallel(self.model, device_ids=[dev.index] if dev.type == "cuda" else None)
        self.steps_per_epoch = -(-self.cfg.instances_per_epoch // self.cfg.batch_size)
        self.store = store_for(out) if self.cfg.mode == "self-improve" else None
        self.sets = (
            validation_sets(self.cfg.val_instances, self.cfg.val_sets)
            if self.cfg.val_instances > 0 and self.rank == 0
            else {}
        )

    def state(self, with_optimizer: bool) -> dict:
        data = {
            "policy": policy_name(self.model_cfg),
            "model_config": self.model_cfg.to_dict(),
            "model": self.model.state_dict(),
            "train_config": self.cfg.to_dict(),
            "progress": self.counters,
            "log": self.log,
        }
        return {**data, "optimizer": self.optimizer.state_dict()} if with_optimizer else data

    def checkpoint(self) -> None:
        if self.rank == 0:
            _save_keeping_previous(self.ckpt_path, self.prev_path, self.state(with_optimizer=True))
            _write_log(self.log_path, self.log)

    def train(self, progress: bool, label_map: LabelMap | None) -> Path:
        cfg, counters = self.cfg, self.counters
        self.started, self.cpu_started = time.perf_counter(), time.process_time()
        self.base_wall, self.last_save = counters["wall_s"], self.started
        self.base_cpu = counters.get("cpu_s", 0.0)  # this process's CPU seconds (and label workers'), all sessions
        bar = tqdm(
            total=cfg.epochs * self.steps_per_epoch,
            initial=counters["epoch"] * self.steps_per_epoch + counters["step"],
            disable=not progress or self.rank != 0,
            unit="step",
            desc=f"{policy_name(self.model_cfg)} train",
        )
        self.stop_signal: int | None = None
        saved = _catch_stop_signals(self)
        try:
            while counters["epoch"] < cfg.epochs:
                epoch = counters["epoch"]
                self.label(epoch, label_map, progress)
                if not self.steps(epoch, bar):
                    break
                self.end_epoch(epoch)
        finally:
            bar.close()
            for signum, handler in saved.items():
                signal.signal(signum, handler)
        if self.stop_signal is not None and self.rank == 0:
            print(
                f"training stopped by {signal.Signals(self.stop_signal).name} after step {counters['step']} of epoch "
                f"{counters['epoch']}: checkpoint {self.ckpt_path} (resume with --resume)",
                file=sys.stderr,
            )
        return self.ckpt_path

    def label(self, epoch: int, label_map: LabelMap | None, progress: bool) -> None:
        """Self-improvement: the epoch's labels, by the model as it is now (rank 0 writes them)."""
        if self.store is None:
            return
        if self.rank == 0:
            labelled = time.perf_counter()
            self.base_cpu += ensure_labels(
                self.store,
                self.model,
                lambda: self.state(with_optimizer=False),
                self.cfg,
                epoch,
                label_map=label_map,
                progress=progress,
            )
            self.counters["label_s"] = self.counters.get("label_s", 0.0) + time.perf_counter() - labelled
        if self.size > 1:
            dist.barrier()

    def steps(self, epoch: int, bar) -> bool:
        """The epoch's remaining steps; False when the run stopped on ``max_wall_s`` or a stop signal (after a
        checkpoint)."""
        cfg, counters = self.cfg, self.counters
        while counters["step"] < self.steps_per_epoch:
            if self.store is None:
                loss, reward = train_step(
                    self.wrapped, self.model, self.optimizer, cfg, epoch, counters["step"], self.dev
                )
            else:
                loss, reward = self_improve_step(
                    self.wrapped, self.model, self.optimizer, cfg, epoch, counters["step"], self.dev, self.store
                )
            now = time.perf_counter()
            counters.update(
                step=counters["step"] + 1,
                instances=counters["instances"] + cfg.batch_size,
                loss_sum=counters["loss_sum"] + loss,
                reward_sum=counters["reward_sum"] + reward,
                wall_s=self.base_wall + now - self.started,
                cpu_s=self.base_cpu + time.process_time() - self.cpu_started,
            )
            bar.update(1)
            bar.set_postfix(
                {"epoch": epoch, "loss": f"{loss:.3f}", "gain %" if self.store else "reward": f"{reward:.3f}"}
            )
            stop = (cfg.max_wall_s > 0 and now - self.started >= cfg.max_wall_s) or self.stop_signal is not None
            out_of_time = _agreed(stop, self.size, self.dev)
            if out_of_time or now - self.last_save >= cfg.save_every_s:
                self.checkpoint()
                self.last_save = now
            if out_of_time:
                return False
        return True

    def end_epoch(self, epoch: int) -> None:
        """The epoch's log row and validation, best.pt, a snapshot, the checkpoint, old labels pruned."""
        cfg, counters, log = self.cfg, self.counters, self.log
        counters["cpu_s"] = self.base_cpu + time.process_time() - self.cpu_started
        row = {
            "epoch": epoch,
            "instances": counters["instances"],
            "wall_s": round(counters["wall_s"], 1),
            "cpu_s": round(counters["cpu_s"], 1),
            "loss": counters["loss_sum"] / self.steps_per_epoch,
            "label_gain" if self.store is not None else "reward": counters["reward_sum"] / self.steps_per_epoch,
        }
        if self.store is not None:  # of wall_s so far: the time spent labelling, and the rest (steps, validation)
            spent = self.store.seconds(epoch)
            row.update(
                labelled=(epoch + 1) * label_chunks(cfg) * cfg.batch_size,
                label_s=round(counters["label_s"], 3),
                step_s=round(counters["wall_s"] - counters["label_s"], 3),
                label_cpu_s=round(spent["sample_s"], 2),
                label_ls_cpu_s=round(spent["ls_s"], 2),
            )
        if self.sets:
            row.update(
                {f"val_hv_{name}": value for name, value in validate(self.model, self.sets, cfg, self.dev).items()}
            )
            self.model.train()
        log.append(row)
        counters.update(epoch=epoch + 1, step=0, loss_sum=0.0, reward_sum=0.0)
        if self.sets and score(row) > max((score(r) for r in log[:-1]), default=float("-inf")):
            save_checkpoint(self.best_path, self.state(with_optimizer=False))
        if self.rank == 0 and cfg.snapshot_every and (epoch + 1) % cfg.snapshot_every == 0:
            save_checkpoint(self.out / "snapshots" / f"e{epoch + 1:04d}.pt", self.state(with_optimizer=False))
        self.checkpoint()
        if self.store is not None and self.rank == 0:  # the next epoch reads its last label_rounds epochs only
            self.store.prune(counters["epoch"] - cfg.label_rounds + 1)
        self.last_save = time.perf_counter()
