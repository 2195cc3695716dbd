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
``--stage EPOCH,N_MIN,N_MAX,STARTS`` trains on n ~ U{N_MIN..N_MAX} with STARTS POMO rollouts
(0 = n) from EPOCH on. Writes ``last.pt`` (atomic, every epoch and every ``--save-every`` s),
``best.pt`` (the weights of the epoch with the best mean validation HV) and ``log.csv`` (loss,
reward and validation HV per epoch) in ``--out``.
"""

from __future__ import annotations

import argparse
import os

import torch

from camo.config import MODES, CAMOConfig
from camo.parco import MOPARCOConfig
from camo.train import Stage, TrainConfig, train


def _stage(text: str) -> Stage:
    parts = text.split(",")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"--stage takes EPOCH,N_MIN,N_MAX,STARTS, got {text!r}")
    try:
        return Stage(*(int(p) for p in parts))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--stage takes four integers, got {text!r}") from exc


#: TrainConfig fields with a command-line flag of their own, by type
INT_FIELDS = ("epochs", "instances_per_epoch", "batch_size", "n_min", "n_max", "agents_min", "agents_max",
              "starts", "max_rollouts", "seed", "val_instances", "val_preferences", "val_starts",
              "snapshot_every", "labels_per_epoch", "label_rounds", "label_samples", "label_ls_steps", "label_ls_neighbors")
FLOAT_FIELDS = ("lr", "weight_decay", "save_every_s", "max_wall_s", "rl_weight")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    defaults = TrainConfig()
    parser.add_argument("--out", required=True, help="run folder (checkpoint last.pt and log.csv)")
    parser.add_argument("--resume", action="store_true", help="continue the run in --out where it stopped")
    parser.add_argument("--init-from", default=None, help="start from the weights of this checkpoint")
    for name in INT_FIELDS:
        parser.add_argument("--" + name.replace("_", "-"), type=int, default=None, help=f"default {getattr(defaults, name)}")
    for name in FLOAT_FIELDS:
        parser.add_argument("--" + name.replace("_", "-"), type=float, default=None, help=f"default {getattr(defaults, name)}")
    parser.add_argument("--mode", default=None, choices=list(MODES),
                        help="reinforce (the paper's Algorithm 1, default) or self-improve (cross-entropy on the "
                             "model's samples improved by the local search, relabelled every epoch)")
    parser.add_argument("--label-workers", type=int, default=None,
                        help="self-improve: label in this many worker processes (or Ray tasks) instead of in the "
                             "training process")
    parser.add_argument("--label-backend", default="local", choices=["local", "ray"],
                        help="self-improve: where --label-workers run (the backends of momtsp reproduce)")
    parser.add_argument("--address", default=None, help="--label-backend ray: HOST:PORT of a running cluster")
    parser.add_argument("--stage", type=_stage, action="append", default=None, metavar="EPOCH,N_MIN,N_MAX,STARTS")
    parser.add_argument("--no-amp", action="store_true", help="no bfloat16 autocast on CUDA")
    for name in ("embed_dim", "n_heads", "ff_hidden", "n_layers"):
        parser.add_argument("--" + name.replace("_", "-"), type=int, default=None, help="model size (default: the paper's)")
    parser.add_argument("--policy", default="camo", choices=["camo", "mo-parco"],
                        help="camo (sequential agent + node selection) or mo-parco (PARCO's parallel moves)")
    parser.add_argument("--comm-layers", type=int, default=None, help="mo-parco: communication layers (default 1)")
    parser.add_argument("--no-gated-aggregation", action="store_true",
                        help="ablation 'w/o GA': plain residual X + Y instead of gated aggregation")
    parser.add_argument("--no-conditional-attention", action="store_true",
                        help="ablation 'w/o CA': no FiLM of the nodes by the preference before the MHA")
    parser.add_argument("--val-sets", default=None,
                        help="comma-separated validation sets for best.pt (default N20A2,N50A3,N100A4)")
    parser.add_argument("--device", default=None, help="cpu, cuda, cuda:1 ... (default: cuda if available)")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads")


def run(args: argparse.Namespace) -> int:
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    train_fields = {k: getattr(args, k) for k in INT_FIELDS + FLOAT_FIELDS if getattr(args, k) is not None}
    if args.stage:
        train_fields["schedule"] = tuple(args.stage)
    if args.mode:
        train_fields["mode"] = args.mode
    if args.no_amp:
        train_fields["amp"] = False
    if args.val_sets:
        train_fields["val_sets"] = tuple(s.strip() for s in args.val_sets.split(",") if s.strip())
    model_fields = {k: getattr(args, k) for k in ("embed_dim", "n_heads", "ff_hidden", "n_layers") if getattr(args, k) is not None}
    if args.no_gated_aggregation:
        model_fields["gated_aggregation"] = False
    if args.no_conditional_attention:
        model_fields["conditional_attention"] = False
    if args.comm_layers is not None:
        if args.policy != "mo-parco":
            raise ValueError("--comm-layers is a mo-parco setting; add --policy mo-parco")
        model_fields["comm_layers"] = args.comm_layers
    config_cls = MOPARCOConfig if args.policy == "mo-parco" else CAMOConfig
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1:
        import torch.distributed as dist

        dist.init_process_group("nccl" if torch.cuda.is_available() and args.device != "cpu" else "gloo")
    label_map = None
    if args.label_workers or args.label_backend == "ray":
        from experiments.backends import make_backend

        label_map = make_backend(args.label_backend, args.label_workers, args.address).map
    try:
        if args.resume:
            if model_fields or args.policy != "camo":
                raise ValueError(f"--resume continues the stored model config; drop {sorted(model_fields) or ['--policy']}")
            path = train(args.out, resume=True, device=args.device, wall_overrides=train_fields, label_map=label_map)
        else:
            path = train(
                args.out, TrainConfig(**train_fields), config_cls(**model_fields),
                init_from=args.init_from, device=args.device, label_map=label_map,
            )
    finally:
        if world > 1:
            import torch.distributed as dist

            dist.destroy_process_group()
    print(f"checkpoint: {path}")
    return 0
