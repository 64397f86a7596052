"""Training throughput of the trajectory model at the paper's scale, on synthetic tensors.

Builds AssemblyDyno's trajectory model from a config's ``model:`` section
(paper: D = 768, PointNet 3-64-64-64-128-1024) and times full optimiser steps
(``training.loop.optimiser_step``: forward, losses with part matching, backward,
clipping, AdamW) on random batches of the real shapes: B assemblies of 2..N
parts, P points per part, K image tokens of C channels, text of E, T poses.
Each step's assemblies are padded as the training's split is
(``models/batches.py``: made once, image tokens in float16 like the cached
features), on the device and before the clock starts; a timed step takes its
batch by index, as ``training.loop.fit`` does. Under torchrun every rank takes its share of each batch (NCCL on CUDA)
and rank 0 prints the figures; one JSON line per run. ``--inference N`` also
times N forward passes in eval mode, one assembly each (all T poses of every
part at once, as the predict stage runs them). ``--parts`` also times the parts of a step
one at a time on the same batches (``time_parts``): where a step's time goes.

    PYTHONPATH=src python -m assemblybench.bench.training --batch 64
    torchrun --standalone --nproc_per_node 2 -m assemblybench.bench.training --batch 64

Imports no dataset readers (torch, numpy, scipy; a YAML config is checked against the schema). The
``bench-training`` subcommand (``stages/bench.py``) writes the figures as a table (``training_table``).
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from dataclasses import dataclass
from importlib import resources

import numpy as np
import torch
from torch.nn.parallel import DistributedDataParallel
from torch.utils.flop_counter import FlopCounterMode

from ..config import load_config
from ..models.batches import PaddedSplit
from ..models.config import ModelConfig, TrainConfig, Variant
from ..models.trajectory import TrajectoryModel
from ..training import distributed, speed
from ..training.loop import optimiser_step, prediction_losses, seed_everything, trajectory_step

# the paper's config, shipped with the package (a copy of config/paper.yaml, which a test keeps equal)
PAPER = resources.files(__package__).joinpath("paper.yaml")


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


def measure(cfg: dict, *, batch: int = 64, accumulation: int = 1, max_parts: int = 20, points: int = 0, tokens: int = 49,
            channels: int = 1280, text: int = 384, times: int = 12, steps: int = 10, warmup: int = 2, tf32: bool = False,
            inference: int = 0, device: str = "auto", precision: str = "", fused: bool = False,
            nondeterministic: bool = False, compile: bool = False, parts: bool = False) -> dict:
    """The figures of one run (see the module's docstring) for config `cfg` (its model and train sections)."""
    model_cfg = ModelConfig.from_dict(cfg.get("model"))
    train_section = {k: v for k, v in (cfg.get("train") or {}).items() if k != "distributed"}
    train_section.update({"precision": precision} if precision else {})
    train_section.update({"fused_optimizer": True} if fused else {})
    train_section.update({"compile": True} if compile else {})
    train_cfg = TrainConfig.from_dict(train_section)
    device = torch.device(device if device != "auto" else ("cuda" if torch.cuda.is_available() else "cpu"))
    shape = dict(P=points or train_cfg.n_points, T=times, K=tokens, C=channels, E=text)
    loss_points = min(train_cfg.loss_points, shape["P"])
    with distributed.session(distributed.DistributedConfig(backend="auto"), device) as (ctx, device):
        seed_everything(0, device)
        if nondeterministic:  # what the training's deterministic kernels (seed_everything, on CUDA) cost
            torch.use_deterministic_algorithms(False)
        torch.backends.cuda.matmul.allow_tf32 = tf32
        torch.backends.cudnn.allow_tf32 = tf32
        model = TrajectoryModel(shape["C"], shape["E"], model_cfg.dim, model_cfg.heads, model_cfg.part_layers,
                                model_cfg.time_layers, shape["T"], True, True, tuple(model_cfg.pointnet_channels),
                                model_cfg.dropout).to(device)
        if ctx.active:
            distributed.convert_batch_norm(model)
        net = DistributedDataParallel(model, device_ids=[device] if device.type == "cuda" else None,
                                      broadcast_buffers=False) if ctx.active else model
        net = speed.compiled(net, train_cfg)
        optimiser = speed.make_optimizer(model, train_cfg)
        variant = Variant("bench")
        forward = lambda: speed.autocast(train_cfg, device)  # noqa: E731
        step = lambda m, b: trajectory_step(m, b, variant, loss_points, forward)  # noqa: E731
        rng = np.random.default_rng(0)
        batches = [[Item(int(n), s * 1000 + i) for i, n in enumerate(rng.integers(2, max_parts + 1, batch))]
                   for s in range(warmup + steps)]

        splits = [PaddedSplit(make_batch(chunk, shape, device), torch.tensor([i.n_parts for i in chunk]))
                  for chunk in batches]  # before the clock, like the training's padded split

        def one(split):
            optimiser_step(net, optimiser, step, list(range(len(split))), split.n_parts.tolist(), split.batch,
                           variant.weights, train_cfg.grad_clip, ctx, accumulation)

        for split in splits[: warmup]:
            one(split)
        if device.type == "cuda":
            torch.cuda.synchronize()
            torch.cuda.reset_peak_memory_stats()
        distributed.barrier(ctx)
        start = time.perf_counter()
        for split in splits[warmup :]:
            one(split)
        if device.type == "cuda":
            torch.cuda.synchronize()
        distributed.barrier(ctx)
        seconds = time.perf_counter() - start
        result = {
            "device": torch.cuda.get_device_name(device) if device.type == "cuda" else f"cpu x{torch.get_num_threads()}",
            "processes": ctx.world_size, "batch": batch, "accumulation": accumulation, "tf32": tf32,
            "deterministic": torch.are_deterministic_algorithms_enabled(),
            "precision": train_cfg.precision, "fused_optimizer": train_cfg.fused_optimizer, "compile": train_cfg.compile,
            "dim": model_cfg.dim, "points": shape["P"], "max_parts": max_parts,
            "mean_parts": float(np.mean([i.n_parts for c in batches[warmup :] for i in c])),
            "parameters": sum(p.numel() for p in model.parameters()), "steps": steps,
            "steps_per_s": steps / seconds, "samples_per_s": steps * batch / seconds,
            "peak_gib": torch.cuda.max_memory_allocated(device) / 2**30 if device.type == "cuda" else None,
        }
        if inference > 0:
            sizes = rng.integers(2, max_parts + 1, inference)
            result.update(time_inference(model, [Item(int(n), 10**6 + i) for i, n in enumerate(sizes)], shape, device))
        if parts and not ctx.active:
            result.update(time_parts(model, train_cfg, [s.batch(range(len(s))) for s in splits[warmup:]],
                                     [s.batch(range(len(s))) for s in splits[:warmup]], variant, loss_points, device))
    return result


def run(args) -> dict:
    """``measure`` with the command line's arguments."""
    options = {k: v for k, v in vars(args).items() if k != "config"}
    return measure(load_config(args.config), **options)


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


def _addmm_inplace_flops(self_shape, a_shape, b_shape, *args, out_shape=None, **kwargs) -> int:
    """FLOPs of ``C.addmm_(A, B)`` (the token projection's weight gradient), which PyTorch's FLOP
    counter does not know; it is given the operands' shapes."""
    return 2 * a_shape[0] * a_shape[1] * b_shape[1]


def time_parts(model: TrajectoryModel, train_cfg: TrainConfig, batches: list[dict], warmup: list[dict],
               variant: Variant, loss_points: int, device) -> dict:
    """Milliseconds per optimiser step of each part of a training step, each part timed on
    its own over `batches` (after `warmup`), on a copy of `model` in training mode:

    * ``ms_pointnet``: the part encoder, forward and backward (of the sum of its output);
    * ``ms_instructions``: the instruction encoder (image-token projection, text), likewise;
    * ``ms_model``: the whole model likewise; ``ms_attention`` is what it adds to the two
      encoders (part transformer, temporal decoder, pose head);
    * ``ms_losses``: identical-part matching and every loss term, forward and backward, on
      poses predicted once before the clock;
    * ``ms_optimiser``: gradient clipping and the optimiser's update.
    Timed alone, the parts add up to about a full step, not exactly (caches, allocator).
    ``gflop_<part>`` is each part's matrix products per step (PyTorch's FLOP counter, one
    untimed pass): a part far below the machine's matmul rate spends its time elsewhere
    (small kernels, memory traffic), one near it only gets faster with fewer FLOPs."""
    model = copy.deepcopy(model).train()
    optimiser = speed.make_optimizer(model, train_cfg)
    with torch.no_grad():
        predictions = [model(b) for b in warmup + batches]

    def points(b, _):
        model.zero_grad(set_to_none=True)  # as the training step starts
        model.points(b["points"], b["mask"]).sum().backward()

    def instructions(b, _):
        model.zero_grad(set_to_none=True)  # as the training step starts
        model.instructions(b["image"], b["text"], b["visible"]).sum().backward()

    def whole(b, _):
        model.zero_grad(set_to_none=True)  # as the training step starts
        model(b).sum().backward()

    def losses(b, pred):
        prediction_losses(pred.clone().requires_grad_(True), b, variant, loss_points)["total"].backward()

    def update(_, __):
        torch.nn.utils.clip_grad_norm_(model.parameters(), train_cfg.grad_clip)
        optimiser.step()

    def clock(part) -> float:
        for b, pred in zip(warmup, predictions):
            part(b, pred)
        if device.type == "cuda":
            torch.cuda.synchronize()
        start = time.perf_counter()
        for b, pred in zip(batches, predictions[len(warmup):]):
            part(b, pred)
        if device.type == "cuda":
            torch.cuda.synchronize()
        return 1000 * (time.perf_counter() - start) / len(batches)

    def flops(part) -> float:
        with FlopCounterMode(display=False, custom_mapping={torch.ops.aten.addmm_: _addmm_inplace_flops}) as counter:
            for b, pred in zip(batches, predictions[len(warmup):]):
                part(b, pred)
        return counter.get_total_flops() / len(batches) / 1e9

    out = {}
    for name, part in (("pointnet", points), ("instructions", instructions), ("model", whole), ("losses", losses)):
        out[f"ms_{name}"], out[f"gflop_{name}"] = clock(part), flops(part)
    for unit in ("ms", "gflop"):
        out[f"{unit}_attention"] = out[f"{unit}_model"] - out[f"{unit}_pointnet"] - out[f"{unit}_instructions"]
    out["ms_optimiser"], out["gflop_optimiser"] = clock(update), 0.0  # last: it changes the copy's weights
    return out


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
    p.add_argument("--nondeterministic", action="store_true",
                   help="turn off the deterministic kernels the training asks for on CUDA (to time what they cost)")
    p.add_argument("--inference", type=int, default=0, help="also time this many one-assembly forward passes")
    p.add_argument("--device", default="auto")
    p.add_argument("--precision", default="", choices=["", "fp32", "bf16"], help="override train.precision")
    p.add_argument("--fused", action="store_true", help="AdamW's fused kernel (train.fused_optimizer)")
    p.add_argument("--compile", action="store_true", help="torch.compile the model (train.compile)")
    p.add_argument("--parts", action="store_true", help="also time each part of a step on its own (one process)")
    return p


def main(argv: list[str] | None = None) -> None:
    result = run(build_parser().parse_args(argv))
    if distributed.launched_world_size() == 1 or int(__import__("os").environ.get("RANK", "0")) == 0:
        print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()


def training_table(cfg: dict, steps: int = 4, inference: int = 16, device: str = "cpu"):
    """The bench-training table: training steps of train.batch_size synthetic assemblies of
    2..model.max_parts parts, shaped like the default features (49 image tokens of 1280 channels,
    or of features.pca_channels where the config projects them; text of 384), then inference one
    assembly at a time, then each part of a step timed alone (``time_parts``) with its share of a
    full step's time."""
    import pandas as pd

    batch = int((cfg.get("train") or {}).get("batch_size", 16))
    max_parts = int((cfg.get("model") or {}).get("max_parts", 20))
    channels = int((cfg.get("features") or {}).get("pca_channels", 0)) or 1280
    r = measure(cfg, batch=batch, max_parts=max_parts, channels=channels, steps=steps, warmup=1, inference=inference,
                device=device, parts=True)
    step_ms = 1000 / r["steps_per_s"]
    rows = [
        ("device", r["device"]), ("parameters", r["parameters"]), ("feature width D", r["dim"]),
        ("points per part", r["points"]), ("assemblies per optimiser step", r["batch"]),
        ("mean parts per assembly (training)", r["mean_parts"]), ("optimiser steps timed", r["steps"]),
        ("training assemblies per second", r["samples_per_s"]), ("training optimiser steps per second", r["steps_per_s"]),
        ("inference passes timed (one assembly each)", r["inference_assemblies"]),
        ("mean parts per assembly (inference)", r["inference_mean_parts"]),
        ("inference ms per assembly (all steps, all T poses)", r["inference_ms_per_assembly"]),
        ("ms per optimiser step", step_ms),
        ("matrix-product GFLOP per optimiser step", r["gflop_model"] + r["gflop_losses"]),
        *((f"{label}: ms per step (share of a step), GFLOP per step, GFLOP/s",
           f"{r['ms_' + key]:.4g} ({100 * r['ms_' + key] / step_ms:.0f} %), {r['gflop_' + key]:.3g}, "
           f"{r['gflop_' + key] / max(r['ms_' + key], 1e-9) * 1000:.3g}")
          for key, label in (("pointnet", "PointNet forward + backward, timed alone"),
                             ("instructions", "instruction encoder forward + backward, timed alone"),
                             ("attention", "part transformer, temporal decoder, pose head forward + backward (the whole model less the two encoders)"),
                             ("losses", "part matching and losses forward + backward, timed alone"),
                             ("optimiser", "gradient clipping and AdamW, timed alone"))),
    ]
    table = pd.DataFrame(rows, columns=["metric", "value"])
    table["value"] = table["value"].map(lambda v: f"{v:.4g}" if isinstance(v, float) else str(v))
    return table
