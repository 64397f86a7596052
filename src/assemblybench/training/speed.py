"""The training's speed settings: precision, the optimiser's kernel, compilation.

``train.precision: bf16`` runs each forward pass under bfloat16 autocast; the
models keep poses, quaternion normalisation and every loss in float32
(``models/trajectory.py``, ``models/losses.py``), so only the matmuls and
attention run in bfloat16. ``train.fused_optimizer`` takes AdamW's fused
kernel, ``train.compile`` wraps the model in ``torch.compile``. All three are
off unless a config turns them on. The default config takes the fused optimiser
(on one CPU thread 1.6 instead of 5.3 ms a step for its model); on the 2-CPU default
bfloat16 autocast was no faster than float32 (8.1 vs 8.4 assemblies/s, interleaved
in one process), and torch.compile recompiles for every new part count (2.4
assemblies/s).
"""

from __future__ import annotations

from contextlib import nullcontext

import torch

from ..models.config import TrainConfig


def autocast(train_cfg: TrainConfig, device: torch.device):
    """The context a forward pass runs in: bfloat16 autocast, or nothing for fp32."""
    if train_cfg.precision == "bf16":
        return torch.autocast(device.type, dtype=torch.bfloat16)
    if train_cfg.precision != "fp32":
        raise ValueError(f"train.precision = {train_cfg.precision!r}; use fp32 or bf16")
    return nullcontext()


def make_optimizer(model: torch.nn.Module, train_cfg: TrainConfig) -> torch.optim.Optimizer:
    """AdamW with the config's settings (the fused kernel if asked)."""
    options = {"fused": True} if train_cfg.fused_optimizer else {}
    return torch.optim.AdamW(model.parameters(), lr=train_cfg.lr, weight_decay=train_cfg.weight_decay,
                             betas=tuple(train_cfg.betas), **options)


def compiled(model: torch.nn.Module, train_cfg: TrainConfig) -> torch.nn.Module:
    """The module the steps call: `model` itself, or its ``torch.compile`` wrapper (dynamic
    shapes, since batches have different part counts). Checkpoints keep `model`'s weights."""
    return torch.compile(model, dynamic=True) if train_cfg.compile else model
