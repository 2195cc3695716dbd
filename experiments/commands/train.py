"""``momtsp train``: train CAMO (Algorithm 1), resumable, on CPU, one GPU or many through torchrun.

    momtsp train --out runs/camo --epochs 400                       # the paper's run
    momtsp train --out runs/camo --resume                           # continue it exactly
    momtsp train --out runs/cpu --epochs 20 --instances-per-epoch 4000 \
        --stage 0,20,30,20 --stage 8,20,50,0 --threads 1             # a CPU curriculum
    torchrun --nproc_per_node 4 -m experiments.cli train --out runs/camo --epochs 400

``--policy mo-parco`` trains MO-PARCO (PARCO's parallel decoder on CAMO's encoder) with the same loop.
``--no-gated-aggregation`` and ``--no-conditional-attention`` train the paper's ablations (w/o GA,
w/o CA); ``--n-min 100 --n-max 100 --agents-min 4 --agents-max 4`` its fixed-size model (Table IV).
``--mode self-improve`` trains on pseudo-labels instead (the model's best samples improved by the local
search, relabelled every epoch into ``--out``/labels: :mod:`camo.self_improve`; ``--labels-per-epoch``,
``--label-rounds``, ``--label-samples``, ``--rl-weight`` ...).
``--cpu-bf16`` trains under bfloat16 autocast on a CPU (1.42x per step where the CPU has AVX512-BF16, slower
where it has not; ``--amp`` is CUDA's). ``--stage EPOCH,N_MIN,N_MAX,STARTS`` trains on n ~ U{N_MIN..N_MAX} with STARTS POMO rollouts
(0 = n) from EPOCH on. Writes ``last.pt`` (atomic, every epoch and every ``--save-every`` s),
``best.pt`` (the weights of the epoch with the best mean validation HV) and ``log.csv`` (loss,
reward and validation HV per epoch) in ``--out``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import torch

from camo.config import MODES, CAMOConfig
from camo.parco import MOPARCOConfig
from camo.train import Stage, TrainConfig, train

from experiments.options import add_dataclass_arguments, check_folder, dataclass_overrides


def _stage(text: str) -> Stage:
    parts = text.split(",")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"--stage takes EPOCH,N_MIN,N_MAX,STARTS, got {text!r}")
    try:
        return Stage(*(int(p) for p in parts))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--stage takes four integers, got {text!r}") from exc


#: model config fields given as flags (MOPARCOConfig adds comm_layers); the rest keep the paper's values
_MODEL_FIELDS = (
    "embed_dim",
    "n_heads",
    "ff_hidden",
    "n_layers",
    "gated_aggregation",
    "conditional_attention",
    "final_norm",
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="run folder (checkpoint last.pt and log.csv)")
    parser.add_argument("--resume", action="store_true", help="continue the run in --out where it stopped")
    parser.add_argument("--init-from", default=None, help="start from the weights of this checkpoint")
    parser.add_argument(
        "--stage",
        type=_stage,
        action="append",
        default=None,
        metavar="EPOCH,N_MIN,N_MAX,STARTS",
        help="curriculum: from EPOCH on, n ~ U{N_MIN..N_MAX} with STARTS POMO rollouts (0 = n)",
    )
    parser.add_argument(
        "--val-sets", default=None, help="comma-separated validation sets for best.pt (default N20A2,N50A3,N100A4)"
    )
    parser.add_argument(
        "--label-workers",
        type=int,
        default=None,
        help="self-improve: label in this many worker processes (or Ray tasks) instead of in the training process",
    )
    parser.add_argument(
        "--label-backend",
        default="local",
        choices=["local", "ray"],
        help="self-improve: where --label-workers run (the backends of momtsp reproduce)",
    )
    parser.add_argument("--address", default=None, help="--label-backend ray: HOST:PORT of a running cluster")
    parser.add_argument(
        "--policy",
        default=None,
        choices=["camo", "mo-parco"],
        help="camo (sequential agent + node selection) or mo-parco (PARCO's parallel moves); "
        "default: --init-from's, else camo",
    )
    parser.add_argument("--device", default=None, help="cpu, cuda, cuda:1 ... (default: cuda if available)")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    parser.add_argument(
        "--preference",
        default=None,
        metavar="W1,W2",
        help="REINFORCE with one fixed preference (w_total, w_makespan) for every step, e.g. 0,1 "
        "for the makespan alone (default: a random preference per step, the paper)",
    )
    parser.add_argument(
        "--compile",
        action="store_true",
        help="compile CAMO's per-step decoder functions (torch.compile: 1.11x per step on this "
        "project's CPU, the same gradients to float tolerance; results/camo/step_profile.md)",
    )
    parser.set_defaults(
        train_fields=add_dataclass_arguments(
            parser, TrainConfig, choices={"mode": MODES}, title="training (TrainConfig; defaults: the paper's)"
        )
    )
    model = add_dataclass_arguments(
        parser,
        MOPARCOConfig,
        exclude=("clip",),
        title="model (CAMOConfig; comm_layers: MO-PARCO only; defaults: the paper's)",
    )
    parser.set_defaults(model_fields=[f for f in model if f in _MODEL_FIELDS or f == "comm_layers"])


def _numbers(text: str, flag: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError as exc:
        raise ValueError(f"{flag} takes numbers separated by commas, got {text!r}") from exc


def _policy(args: argparse.Namespace) -> str:
    """``--policy``, else the policy of the ``--init-from`` checkpoint, else camo."""
    if args.init_from is None or args.resume:
        return args.policy or "camo"
    from camo.checkpoint import read_checkpoint

    stored = read_checkpoint(args.init_from).get("policy", "camo")
    if args.policy is not None and args.policy != stored:
        raise ValueError(f"--init-from {args.init_from} holds a {stored} model; --policy {args.policy} does not fit it")
    return stored


def _model_config(args: argparse.Namespace, config_cls, fields: dict):
    """The new run's model config: ``--init-from``'s (what it was trained with), else the paper's, with
    the model flags given (which must then fit the checkpoint's weights)."""
    if args.init_from is None:
        return config_cls(**fields)
    from camo.checkpoint import model_config, read_checkpoint

    return config_cls(**{**model_config(read_checkpoint(args.init_from)).to_dict(), **fields})


def run(args: argparse.Namespace) -> int:
    if args.resume and args.init_from is not None:
        raise ValueError(
            f"--resume continues the run in {args.out} from its own last.pt; --init-from {args.init_from} "
            f"starts a new run from other weights: give one of them (a new phase: another --out)"
        )
    check_folder(args.out, "--out")
    if args.threads is not None and args.threads < 1:
        raise ValueError(f"--threads is the number of torch CPU threads: a positive integer, got {args.threads}")
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    train_fields = dataclass_overrides(args, args.train_fields)
    if args.stage:
        train_fields["schedule"] = tuple(args.stage)
    if args.preference:
        train_fields["preference"] = _numbers(args.preference, "--preference")
    if args.val_sets:
        train_fields["val_sets"] = tuple(s.strip() for s in args.val_sets.split(",") if s.strip())
    model_fields = dataclass_overrides(args, args.model_fields)
    policy = _policy(args)
    if "comm_layers" in model_fields and policy != "mo-parco":
        raise ValueError("--comm-layers is a mo-parco setting; add --policy mo-parco")
    config_cls = MOPARCOConfig if policy == "mo-parco" else CAMOConfig
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1:
        import torch.distributed as dist

        dist.init_process_group("nccl" if torch.cuda.is_available() and args.device != "cpu" else "gloo")
    label_map = None
    if args.label_workers or args.label_backend == "ray":
        from experiments.execute import make_backend

        label_map = make_backend(args.label_backend, args.label_workers, args.address).map
    try:
        path = _train(args, train_fields, model_fields, config_cls, label_map)
    except OSError as exc:  # a full disk, a folder gone: say what is saved and how to go on
        saved = Path(args.out) / "last.pt"
        how = (
            f"the last checkpoint saved is {saved} (checkpoints are written whole or not at all): free the space "
            f"or fix the folder, then add --resume to the same command"
            if saved.is_file()
            else f"no checkpoint was saved in {args.out}: free the space or fix the folder, then run the same command again"
        )
        raise ValueError(f"{exc}; {how}") from None
    finally:
        if world > 1:
            import torch.distributed as dist

            dist.destroy_process_group()
    print(f"checkpoint: {path}")
    return 0


def _train(args: argparse.Namespace, train_fields: dict, model_fields: dict, config_cls, label_map) -> Path:
    """Start or resume the run of ``args``; returns its checkpoint."""
    if args.resume:
        if model_fields or args.policy is not None:
            raise ValueError(f"--resume continues the stored model config; drop {sorted(model_fields) or ['--policy']}")
        return train(
            args.out,
            resume=True,
            device=args.device,
            wall_overrides=train_fields,
            label_map=label_map,
            compile_decoder=args.compile,
        )
    return train(
        args.out,
        TrainConfig(**train_fields),
        _model_config(args, config_cls, model_fields),
        init_from=args.init_from,
        device=args.device,
        label_map=label_map,
        compile_decoder=args.compile,
    )
