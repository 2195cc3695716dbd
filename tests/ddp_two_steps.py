"""Run by tests/test_camo.py under ``torchrun --nproc_per_node 2``: two DDP training steps on CPU.

Each rank writes its weights and its batch's loss to ``<out>/rank<r>.pt``. A second argument
``self-improve`` takes two self-improvement steps on labels rank 0 writes first.
"""

from __future__ import annotations

import sys

import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel

from camo.config import CAMOConfig
from camo.model import CAMOModel
from camo.pseudo_labels import LabelStore
from camo.self_improve import ensure_labels, self_improve_step
from camo.train import TrainConfig, train_step


def main(out: str, mode: str = "reinforce") -> None:
    dist.init_process_group("gloo")
    torch.manual_seed(0)
    model = CAMOModel(CAMOConfig(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1))
    wrapped = DistributedDataParallel(model)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-2)
    cfg = TrainConfig(
        batch_size=4, n_min=6, n_max=8, agents_min=2, agents_max=3, mode=mode, labels_per_epoch=8, label_samples=2
    )
    if mode == "self-improve":
        store = LabelStore(f"{out}/labels")
        if dist.get_rank() == 0:
            ensure_labels(store, model, lambda: {}, cfg, 0, progress=False)
        dist.barrier()
        losses = [
            self_improve_step(wrapped, model, optimizer, cfg, 0, step, torch.device("cpu"), store)[0]
            for step in range(2)
        ]
    else:
        losses = [train_step(wrapped, model, optimizer, cfg, 0, step, torch.device("cpu"))[0] for step in range(2)]
    torch.save({"weights": model.state_dict(), "losses": losses}, f"{out}/rank{dist.get_rank()}.pt")
    dist.destroy_process_group()


if __name__ == "__main__":
    main(*sys.argv[1:])
