"""One REINFORCE step of CAMO profiled against its FLOP count (#39, item 4), with the CPU levers tried.

    python -m experiments.scripts.profile_camo_step [--n 50] [--agents 3] [--instances 16] [--repeats 3]
        [--inference N100A4]

The step: ``--instances`` instances of ``n`` targets and ``--agents`` agents, K = n POMO rollouts each,
forward and backward (the paper's architecture, float32, one thread). Its FLOPs come from
``torch.utils.flop_counter`` (matrix products and attention, forward and backward); the stated limit
is those FLOPs at the matrix-product throughput this thread reaches on the model's own feed-forward
shape. Then each lever, in the same run, on the same batch: bfloat16 autocast on the CPU,
``torch.compile`` of the per-step decoder functions. For each: seconds per step (best of
``--repeats``, in this process's CPU seconds, so that a job on the other core or a shared one
does not count), training instances per hour, and the gradient's relative L2 distance to float32
eager (a lever that changes the gradient beyond float tolerance changes what is learned). The
decoder's keys and values are cached per encoding and attention is PyTorch's fused
``scaled_dot_product_attention`` in every variant. ``--inference SET`` times the same levers on CAMO's
greedy K = n decoding (2 instances x 11 preferences) and compares the routes. Writes
``results/camo/step_profile.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from pathlib import Path

import torch

from camo.model import compile_decoder
from momtsp_env.atomic import atomic_write

OUT = Path("results/camo/step_profile.md")


def _gradient(model) -> torch.Tensor:
    return torch.cat([p.grad.reshape(-1) for p in model.parameters() if p.grad is not None])


def _step(model, cfg, autocast: bool) -> float:
    """One step's backward into zeroed gradients; returns its seconds."""
    from camo.reinforce import reinforce_backward

    model.zero_grad(set_to_none=True)
    start = time.process_time()
    ctx = torch.autocast("cpu", dtype=torch.bfloat16) if autocast else contextlib.nullcontext()
    with ctx:
        reinforce_backward(model, model, cfg, 0, 0, torch.device("cpu"))
    return time.process_time() - start


def _matmul_gflops(rows: int, d: int, hidden: int, repeats: int = 20) -> float:
    a, w = torch.randn(rows, d), torch.randn(d, hidden)
    a @ w
    start = time.process_time()
    for _ in range(repeats):
        a @ w
    return 2 * rows * d * hidden * repeats / (time.process_time() - start) / 1e9


def _step_flops(model, cfg) -> float:
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with counter:
        _step(model, cfg, autocast=False)
    return counter.get_total_flops()


def profile(n: int, agents: int, instances: int, repeats: int) -> str:
    from camo.config import TrainConfig
    from camo.model import CAMOModel

    torch.set_num_threads(1)
    cfg = TrainConfig(
        n_min=n,
        n_max=n,
        agents_min=agents,
        agents_max=agents,
        batch_size=instances,
        starts=0,
        max_rollouts=instances * n,
    )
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
    for label, make, autocast in (
        ("float32, eager (the loop as shipped)", fresh, False),
        ("bfloat16 autocast", fresh, True),
        ("torch.compile of the decoder's per-step functions", lambda: compile_decoder(fresh()), False),
    ):
        model = make()
        start = time.process_time()
        _step(model, cfg, autocast)  # warm-up (and compilation)
        warm = time.process_time() - start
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
        f"- the CPU: {cpu_description()}",
        f"- FLOPs of the step (torch.utils.flop_counter, forward + backward): **{flops / 1e9:.1f} GFLOP**",
        f"- matrix-product throughput of this thread on the feed-forward's shape ({instances * n} x 128 @ 128 x 512): "
        f"**{gflops:.1f} GFLOP/s**",
        f"- the step at that throughput (the stated limit): **{limit:.2f} s**; float32 eager takes {eager:.2f} s, "
        f"{eager / limit:.1f}x the limit",
        "",
        "| variant | CPU s / step (best of %d) | first step CPU s | training instances / h | speed-up | gradient rel. L2 to float32 |"
        % repeats,
        "|---|---|---|---|---|---|",
    ]
    for label, seconds, warm, dist in rows:
        lines.append(
            f"| {label} | {seconds:.2f} | {warm:.1f} | {3600 * instances / seconds:,.0f} | {eager / seconds:.2f}x "
            f"| {dist:.1e} |"
        )
    return "\n".join(lines) + "\n"


def profile_inference(config: str, count: int, preferences: int, repeats: int) -> str:
    """CAMO's greedy K = n decoding of ``count`` instances of ``config`` x ``preferences``: eager float32, the
    bf16 flag and the compiled decoder, CPU seconds per instance (best of ``repeats``), routes compared."""
    from camo.checkpoint import load_model
    from camo.inference import decode_instances
    from camo.solver import DEFAULT_CHECKPOINT
    from momtsp_env import dataset, uniform_preferences

    instances, prefs = dataset(config, num=count), uniform_preferences(preferences)
    rows, eager_routes = [], None
    for label, compiled, bf16 in (
        ("float32, eager (as shipped)", False, False),
        ("bfloat16 (bf16=True)", False, True),
        ("torch.compile of the decoder's per-step functions", True, False),
    ):
        model = load_model(DEFAULT_CHECKPOINT)
        if compiled:
            compile_decoder(model)
        start = time.process_time()
        decode_instances(model, instances[:1], prefs[:2], bf16=bf16)  # warm-up (and compilation)
        warm = time.process_time() - start
        best = float("inf")
        for _ in range(repeats):
            start = time.process_time()
            routes = decode_instances(model, instances, prefs, bf16=bf16)
            best = min(best, time.process_time() - start)
        eager_routes = routes if eager_routes is None else eager_routes
        rows.append((label, best / count, warm, "identical" if routes == eager_routes else "differ"))
    lines = [
        "",
        f"## Inference: CAMO (camo.pt), {config}, K = n, {count} instances x {preferences} preferences",
        "",
        "| variant | CPU s / instance (best of %d) | warm-up CPU s | speed-up | routes against eager |" % repeats,
        "|---|---|---|---|---|",
    ]
    for label, per, warm, same in rows:
        lines.append(f"| {label} | {per:.2f} | {warm:.1f} | {rows[0][1] / per:.2f}x | {same} |")
    return "\n".join(lines) + "\n"


def cpu_description() -> str:
    """The CPU's model name (:func:`experiments.provenance.cpu_model`), torch's vector capability, and whether
    it has bfloat16 instructions (the bfloat16 lever's speed turns on them): e.g. ``AMD EPYC, torch AVX512,
    bfloat16 instructions: yes``."""
    from experiments.provenance import cpu_model

    flags = ""
    with contextlib.suppress(OSError):
        flags = next((ln for ln in Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("flags")), "")
    bf16 = "yes" if {"avx512_bf16", "amx_bf16"} & set(flags.split()) else "no"
    return f"{cpu_model()}, torch {torch.backends.cpu.get_cpu_capability()}, bfloat16 instructions: {bf16}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=50)
    parser.add_argument("--agents", type=int, default=3)
    parser.add_argument("--instances", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--inference", default="N100A4", help="the set of the inference timing ('' = none)")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    text = profile(args.n, args.agents, args.instances, args.repeats)
    if args.inference:
        text += profile_inference(args.inference, 2, 11, args.repeats)
    atomic_write(args.out, lambda f: f.write(text.encode()))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
