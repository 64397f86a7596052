"""Training throughput of the trajectory model at the paper's scale, on synthetic tensors.

Builds AssemblyDyno's trajectory model from a config's ``model:`` section
(paper: D = 768, PointNet 3-64-64-64-128-1024) and times full optimiser steps
(``train.optimiser_step``: forward, losses with part matching, backward,
clipping, AdamW) on random batches of the real shapes: B assemblies of 2..N
parts, P points per part, K image tokens of C channels, text of E, T poses.
Each step's assemblies are padded as the training's split is
(``models/batches.py``: made once, image tokens in float16 like the cached
features), on the device and before the clock starts; a timed step takes its
batch by index, as ``train.fit`` does. Under torchrun every rank takes its share of each batch (NCCL on CUDA)
and rank 0 prints the figures; one JSON line per run. ``--inference N`` also
times N forward passes in eval mode, one assembly each (all T poses of every
part at once, as the predict stage runs them).

    PYTHONPATH=src python -m assemblybench.bench_training --batch 64
    torchrun --standalone --nproc_per_node 2 -m assemblybench.bench_training --batch 64

Imports no dataset readers (torch, numpy, scipy; a YAML config is checked against the schema). The
``bench-training`` subcommand (``stages/bench.py``) writes the figures as a table.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch.nn.parallel import DistributedDataParallel

from . import distributed
from .config import load_config
from .models.batches import PaddedSplit
from .models.config import ModelConfig, TrainConfig, Variant
from .models.trajectory import TrajectoryModel
from .train import optimiser_step, seed_everything, trajectory_step

PAPER = Path(__file__).resolve().parents[2] / "config" / "paper.yaml"


@dataclass
class Item:
    n_parts: int
    seed: int


def make_batch(items: list[Item], shape: dict, device) -> dict[str, torch.Tensor]:
    """A padded batch (as ``models.data.collate`` makes it, image tokens in float16) of random tensors,
    made on the device."""
    B, N = len(items), max(i.n_parts for i in items)
    g = torch.Generator(device=device).manual_seed(items[0].seed)
    P, T, K, C, E = shape["P"], shape["T"], shape["K"], shape["C"], shape["E"]
    mask = torch.zeros(B, N, dtype=torch.bool, device=device)
    for b, item in enumerate(items):
        mask[b, : item.n_parts] = True
    q = torch.nn.functional.normalize(torch.randn(B, N, T, 4, device=device, generator=g), dim=-1)
    trajectories = torch.cat([q, torch.randn(B, N, T, 3, device=device, generator=g) * 0.3], -1)
    return {
        "points": torch.randn(B, N, P, 3, device=device, generator=g) * 0.2,
        "trajectories": trajectories,
        "groups": torch.arange(N, device=device).repeat(B, 1) // 2,  # pairs of identical parts: matching runs
        "image": torch.randn(B, N, K, C, device=device, generator=g).half(),
        "text": torch.randn(B, N, E, device=device, generator=g),
        "visible": mask.clone(),
        "mask": mask,
    }


def run(args) -> dict:
    cfg = load_config(args.config)
    model_cfg = ModelConfig.from_dict(cfg.get("model"))
    train_section = {k: v for k, v in (cfg.get("train") or {}).items() if k != "distributed"}
    train_cfg = TrainConfig.from_dict(train_section)
    device = torch.device(args.device if args.device != "auto" else ("cuda" if torch.cuda.is_available() else "cpu"))
    shape = dict(P=args.points or train_cfg.n_points, T=args.times, K=args.tokens, C=args.channels, E=args.text)
    loss_points = min(train_cfg.loss_points, shape["P"])
    with distributed.session(distributed.DistributedConfig(backend="auto"), device) as (ctx, device):
        seed_everything(0, device)
        torch.backends.cuda.matmul.allow_tf32 = args.tf32
        torch.backends.cudnn.allow_tf32 = args.tf32
        model = TrajectoryModel(shape["C"], shape["E"], model_cfg.dim, model_cfg.heads, model_cfg.part_layers,
                                model_cfg.time_layers, shape["T"], True, True, tuple(model_cfg.pointnet_channels),
                                model_cfg.dropout).to(device)
        if ctx.active:
            distributed.convert_batch_norm(model)
        net = DistributedDataParallel(model, device_ids=[device] if device.type == "cuda" else None,
                                      broadcast_buffers=False) if ctx.active else model
        optimiser = torch.optim.AdamW(model.parameters(), lr=train_cfg.lr, weight_decay=train_cfg.weight_decay)
        variant = Variant("bench")
        step = lambda m, b: trajectory_step(m, b, variant, loss_points)  # noqa: E731
        rng = np.random.default_rng(0)
        batches = [[Item(int(n), s * 1000 + i) for i, n in enumerate(rng.integers(2, args.max_parts + 1, args.batch))]
                   for s in range(args.warmup + args.steps)]

        splits = [PaddedSplit(make_batch(chunk, shape, device), torch.tensor([i.n_parts for i in chunk]))
                  for chunk in batches]  # before the clock, like the training's padded split

        def one(split):
            optimiser_step(net, optimiser, step, list(range(len(split))), split.n_parts.tolist(), split.batch,
                           variant.weights, train_cfg.grad_clip, ctx, args.accumulation)

        for split in splits[: args.warmup]:
            one(split)
        if device.type == "cuda":
            torch.cuda.synchronize()
            torch.cuda.reset_peak_memory_stats()
        distributed.barrier(ctx)
        start = time.perf_counter()
        for split in splits[args.warmup :]:
            one(split)
        if device.type == "cuda":
            torch.cuda.synchronize()
        distributed.barrier(ctx)
        seconds = time.perf_counter() - start
        result = {
            "device": torch.cuda.get_device_name(device) if device.type == "cuda" else f"cpu x{torch.get_num_threads()}",
            "processes": ctx.world_size, "batch": args.batch, "accumulation": args.accumulation, "tf32": args.tf32,
            "dim": model_cfg.dim, "points": shape["P"], "max_parts": args.max_parts,
            "mean_parts": float(np.mean([i.n_parts for c in batches[args.warmup :] for i in c])),
            "parameters": sum(p.numel() for p in model.parameters()), "steps": args.steps,
            "steps_per_s": args.steps / seconds, "samples_per_s": args.steps * args.batch / seconds,
            "peak_gib": torch.cuda.max_memory_allocated(device) / 2**30 if device.type == "cuda" else None,
        }
        if args.inference > 0:
            sizes = rng.integers(2, args.max_parts + 1, args.inference)
            result.update(time_inference(model, [Item(int(n), 10**6 + i) for i, n in enumerate(sizes)], shape, device))
    return result


@torch.no_grad()
def time_inference(model: TrajectoryModel, items: list[Item], shape: dict, device) -> dict:
    """Eval-mode forward passes, one assembly per pass (GT order), after one untimed warm-up pass."""
    model.eval()
    # made before the clock starts, image tokens in float32 as the predict stage collates them
    batches = [{**batch, "image": batch["image"].float()} for batch in (make_batch([item], shape, device) for item in items)]
    orders = [torch.arange(item.n_parts, device=device)[None] for item in items]
    model(batches[0], orders[0])
    if device.type == "cuda":
        torch.cuda.synchronize()
    start = time.perf_counter()
    for batch, order in zip(batches, orders):
        model(batch, order)
    if device.type == "cuda":
        torch.cuda.synchronize()
    seconds = time.perf_counter() - start
    model.train()
    return {"inference_assemblies": len(items), "inference_mean_parts": float(np.mean([i.n_parts for i in items])),
            "inference_ms_per_assembly": 1000 * seconds / len(items)}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default=str(PAPER), help="config YAML (or its sections as JSON) whose model/train sections are used")
    p.add_argument("--batch", type=int, default=64, help="assemblies per optimiser step (all ranks together)")
    p.add_argument("--accumulation", type=int, default=1)
    p.add_argument("--max-parts", type=int, default=20, help="parts per assembly: uniform in 2..this")
    p.add_argument("--points", type=int, default=0, help="points per part (0: train.n_points)")
    p.add_argument("--tokens", type=int, default=49, help="K image tokens per step")
    p.add_argument("--channels", type=int, default=1280, help="C channels per image token")
    p.add_argument("--text", type=int, default=384, help="E text-embedding width")
    p.add_argument("--times", type=int, default=12, help="T poses per trajectory")
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--tf32", action="store_true", help="allow TF32 matmuls (the default training keeps fp32)")
    p.add_argument("--inference", type=int, default=0, help="also time this many one-assembly forward passes")
    p.add_argument("--device", default="auto")
    return p


def main(argv: list[str] | None = None) -> None:
    result = run(build_parser().parse_args(argv))
    if distributed.launched_world_size() == 1 or int(__import__("os").environ.get("RANK", "0")) == 0:
        print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
