"""One REINFORCE step of CAMO profiled against its FLOP count (#39, item 4), with the CPU levers tried.

    python -m experiments.scripts.profile_camo_step [--n 50] [--agents 3] [--instances 16] [--repeats 3]

The step: ``--instances`` instances of ``n`` targets and ``--agents`` agents, K = n POMO rollouts each,
forward and backward (the paper's architecture, float32, one thread). Its FLOPs come from
``torch.utils.flop_counter`` (matrix products and attention, forward and backward); the stated limit
is those FLOPs at the matrix-product throughput this thread reaches on the model's own feed-forward
shape. Then each lever, in the same run, on the same batch: bfloat16 autocast on the CPU,
``torch.compile`` of the per-step decoder functions. For each: seconds per step (best of
``--repeats``), training instances per hour, and the gradient's relative L2 distance to float32
eager (a lever that changes the gradient beyond float tolerance changes what is learned). The
decoder's keys and values are cached per encoding and attention is PyTorch's fused
``scaled_dot_product_attention`` in every variant. Writes ``results/camo/step_profile.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from pathlib import Path

import torch

from momtsp_env.atomic import atomic_write

OUT = Path("results/camo/step_profile.md")


def _gradient(model) -> torch.Tensor:
    return torch.cat([p.grad.reshape(-1) for p in model.parameters() if p.grad is not None])


def _step(model, cfg, autocast: bool) -> float:
    """One step's backward into zeroed gradients; returns its seconds."""
    from camo.reinforce import reinforce_backward

    model.zero_grad(set_to_none=True)
    start = time.perf_counter()
    ctx = torch.autocast("cpu", dtype=torch.bfloat16) if autocast else contextlib.nullcontext()
    with ctx:
        reinforce_backward(model, model, cfg, 0, 0, torch.device("cpu"))
    return time.perf_counter() - start


def _matmul_gflops(rows: int, d: int, hidden: int, repeats: int = 20) -> float:
    a, w = torch.randn(rows, d), torch.randn(d, hidden)
    a @ w
    start = time.perf_counter()
    for _ in range(repeats):
        a @ w
    return 2 * rows * d * hidden * repeats / (time.perf_counter() - start) / 1e9


def _step_flops(model, cfg) -> float:
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with counter:
        _step(model, cfg, autocast=False)
    return counter.get_total_flops()


def _compiled(model):
    """The model with its per-step decoder functions compiled (the encoder runs once per batch)."""
    for name in ("agent_logits", "node_logits", "agent_keys"):
        setattr(model, name, torch.compile(getattr(model, name), dynamic=True))
    return model


def profile(n: int, agents: int, instances: int, repeats: int) -> str:
    from camo.config import TrainConfig
    from camo.model import CAMOModel

    torch.set_num_threads(1)
    cfg = TrainConfig(n_min=n, n_max=n, agents_min=agents, agents_max=agents, batch_size=instances, starts=0,
                      max_rollouts=instances * n)
    torch.manual_seed(0)
    state = CAMOModel().state_dict()

    def fresh():
        model = CAMOModel().train()
        model.load_state_dict(state)
        return model

    flops = _step_flops(fresh(), cfg)
    gflops = _matmul_gflops(instances * n, 128, 512)
    reference = fresh()
    _step(reference, cfg, autocast=False)
    base = _gradient(reference).clone()
    rows = []
    for label, make, autocast in (("float32, eager (the loop as shipped)", fresh, False),
                                  ("bfloat16 autocast", fresh, True),
                                  ("torch.compile of the decoder's per-step functions", lambda: _compiled(fresh()), False)):
        model = make()
        start = time.perf_counter()
        _step(model, cfg, autocast)  # warm-up (and compilation)
        warm = time.perf_counter() - start
        seconds = min(_step(model, cfg, autocast) for _ in range(repeats))
        grad = _gradient(model)
        dist = float((grad - base).norm() / base.norm())
        rows.append((label, seconds, warm, dist))
    eager = rows[0][1]
    limit = flops / (gflops * 1e9)
    lines = [
        "# One CAMO training step against its FLOP count (#39, item 4)",
        "",
        f"Written by `python -m experiments.scripts.profile_camo_step --n {n} --agents {agents} --instances {instances} "
        f"--repeats {repeats}`: n = {n}, A = {agents}, {instances} instances x K = {n} rollouts, forward and backward, "
        "paper architecture, one thread.",
        "",
        f"- FLOPs of the step (torch.utils.flop_counter, forward + backward): **{flops / 1e9:.1f} GFLOP**",
        f"- matrix-product throughput of this thread on the feed-forward's shape ({instances * n} x 128 @ 128 x 512): "
        f"**{gflops:.1f} GFLOP/s**",
        f"- the step at that throughput (the stated limit): **{limit:.2f} s**; float32 eager takes {eager:.2f} s, "
        f"{eager / limit:.1f}x the limit",
        "",
        "| variant | s / step (best of %d) | first step s | training instances / h | speed-up | gradient rel. L2 to float32 |"
        % repeats,
        "|---|---|---|---|---|---|",
    ]
    for label, seconds, warm, dist in rows:
        lines.append(f"| {label} | {seconds:.2f} | {warm:.1f} | {3600 * instances / seconds:,.0f} | {eager / seconds:.2f}x "
                     f"| {dist:.1e} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=50)
    parser.add_argument("--agents", type=int, default=3)
    parser.add_argument("--instances", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    text = profile(args.n, args.agents, args.instances, args.repeats)
    atomic_write(args.out, lambda f: f.write(text.encode()))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
