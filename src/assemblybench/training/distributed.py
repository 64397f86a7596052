"""Data-parallel training over torch.distributed (DDP), launched by torchrun.

One optimiser step sees an effective batch of ``train.batch_size`` assemblies,
whatever the number of processes W. The batch is cut into A = ``accumulation``
contiguous groups (fewer if it has fewer assemblies); group j is dealt to the
ranks like a DistributedSampler deals a dataset (rank r takes positions
r, r + W, r + 2W, ...), so a rank's micro-batch holds about
batch_size / (W * A) assemblies. Gradients accumulate over the A micro-steps
and DDP averages them over the ranks at the last one.

Equal to one process (same batch_size and A) up to floating-point noise:

* batch norm: ``SyncedBatchNorm1d`` takes its statistics over the whole group
  across ranks (two-pass mean and variance through differentiable
  all-reduces, so the gradient through the statistics is exact too);
* losses: the model's terms are means over a micro-batch's real parts (or
  assemblies, for L_P); rank r weights each term by its share of the
  effective batch, n_r / n_batch, so the weighted sum over ranks and groups is
  the loss of the whole batch. DDP divides the summed gradient by W, so a
  synced micro-step multiplies its loss by W;
* a group smaller than W cannot be dealt; every rank then computes the whole
  group with local batch norm (the same numbers on each rank) and unscaled
  loss, which DDP's average leaves as it is.

Dropout (0 in the shipped configs) draws different masks on different ranks.
"""

from __future__ import annotations

import logging
import os
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch
import torch.distributed as dist
from torch import nn

log = logging.getLogger(__name__)


@dataclass
class DistributedConfig:
    """The ``train.distributed`` config section."""

    enabled: bool = False  # the workflow launches training with torchrun
    nproc: int = 2  # processes (GPUs) per training job
    backend: str = "auto"  # auto (nccl on CUDA, gloo on CPU) | nccl | gloo
    accumulation: int = 1  # micro-steps per optimiser step

    @classmethod
    def from_dict(cls, d: dict | None) -> "DistributedConfig":
        from ..config.builder import build

        cfg = build(cls, d, "train.distributed")
        if cfg.backend not in ("auto", "nccl", "gloo"):
            raise ValueError(f"train.distributed.backend = {cfg.backend!r}; use auto, nccl or gloo")
        if cfg.nproc < 1 or cfg.accumulation < 1:
            raise ValueError("train.distributed.nproc and .accumulation must be at least 1")
        return cfg

    @property
    def processes(self) -> int:
        """Processes a training job runs (1 unless enabled)."""
        return self.nproc if self.enabled else 1


@dataclass(frozen=True)
class Context:
    """This process's place in the job."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def active(self) -> bool:
        return self.world_size > 1


SINGLE = Context()


def launched_world_size() -> int:
    """WORLD_SIZE set by torchrun (1 when started as a plain process)."""
    return int(os.environ.get("WORLD_SIZE", "1"))


def resolve_backend(name: str, device: torch.device) -> str:
    if name == "auto":
        return "nccl" if device.type == "cuda" else "gloo"
    if name == "nccl" and device.type != "cuda":
        raise RuntimeError("train.distributed.backend = nccl needs CUDA devices; use gloo (or auto) on CPU")
    return name


def process_device(device: torch.device, ctx: Context) -> torch.device:
    """One GPU per process: rank r of a host uses cuda:<local rank>."""
    if device.type == "cuda" and ctx.active:
        device = torch.device("cuda", ctx.local_rank)
        torch.cuda.set_device(device)
    return device


@contextmanager
def session(cfg: DistributedConfig, device: torch.device):
    """Join the process group torchrun set up (WORLD_SIZE > 1), or run alone.

    Yields (Context, the device of this process)."""
    world = launched_world_size()
    if world == 1:
        if cfg.enabled:
            log.warning("train.distributed.enabled but not launched by torchrun: training in one process")
        yield SINGLE, device
        return
    ctx = Context(int(os.environ["RANK"]), world, int(os.environ.get("LOCAL_RANK", "0")))
    device = process_device(device, ctx)
    backend = resolve_backend(cfg.backend, device)
    dist.init_process_group(backend, **({"device_id": device} if backend == "nccl" else {}))
    log.info("rank %d of %d on %s (%s)", ctx.rank, world, device, backend)
    try:
        yield ctx, device
    finally:
        dist.destroy_process_group()


# ---------------------------------------------------------------- sharding the batch

@dataclass(frozen=True)
class MicroBatch:
    positions: list[int]  # this rank's positions in the effective batch
    synced: bool  # dealt across ranks (batch norm synced, loss scaled by W)


def micro_batches(batch_len: int, accumulation: int, world_size: int, rank: int) -> list[MicroBatch]:
    """This rank's micro-batches of an effective batch of `batch_len` assemblies.

    Groups: ``np.array_split`` of 0..batch_len-1 into min(accumulation, batch_len)
    contiguous parts; a group of at least `world_size` positions is dealt
    (rank r takes group[r::W]), a smaller one is computed whole on every rank.
    """
    groups = np.array_split(np.arange(batch_len), min(accumulation, batch_len))
    out = []
    for g in groups:
        if world_size > 1 and len(g) >= world_size:
            out.append(MicroBatch(g[rank::world_size].tolist(), True))
        else:
            out.append(MicroBatch(g.tolist(), False))
    return out


def shard(n_items: int, ctx: Context) -> list[int]:
    """Indices of items (evaluation batches) this rank handles: r, r + W, ..."""
    return list(range(ctx.rank, n_items, ctx.world_size))


# ---------------------------------------------------------------- batch norm across ranks

class _AllReduceSum(torch.autograd.Function):
    """Sum over ranks whose backward sums the gradients over ranks (the adjoint of a sum)."""

    @staticmethod
    def forward(ctx, x):
        x = x.clone()
        dist.all_reduce(x, op=dist.ReduceOp.SUM)
        return x

    @staticmethod
    def backward(ctx, grad):
        grad = grad.clone()
        dist.all_reduce(grad, op=dist.ReduceOp.SUM)
        return grad


def _all_reduce_sum(x: torch.Tensor) -> torch.Tensor:
    return _AllReduceSum.apply(x)


class SyncedBatchNorm1d(nn.BatchNorm1d):
    """BatchNorm1d over (M, C) inputs whose training statistics are taken over
    every rank's rows when ``synced`` is set (torch's SyncBatchNorm needs CUDA;
    this one runs on gloo as well). Same parameters and buffers as BatchNorm1d.

        mean = sum_r sum_i x_ri / n,   var = sum_r sum_i (x_ri - mean)^2 / n,
        y = (x - mean) / sqrt(var + eps) * weight + bias,
        running_var is updated with the unbiased var * n / (n - 1).
    """

    synced: bool = False

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not (self.synced and self.training and dist.is_initialized()):
            return super().forward(x)
        if x.dim() != 2:
            raise ValueError(f"SyncedBatchNorm1d takes (M, C) inputs, got {tuple(x.shape)}")
        count = x.new_tensor([float(x.shape[0])])
        first = _all_reduce_sum(torch.cat([x.sum(0), count]))
        n = first[-1]
        mean = first[:-1] / n
        centred = x - mean
        var = _all_reduce_sum(centred.square().sum(0)) / n
        if self.track_running_stats:
            with torch.no_grad():
                self.num_batches_tracked.add_(1)
                factor = 1.0 / float(self.num_batches_tracked) if self.momentum is None else self.momentum
                self.running_mean.lerp_(mean.detach(), factor)
                self.running_var.lerp_(var.detach() * n / (n - 1).clamp(min=1), factor)
        y = centred * torch.rsqrt(var + self.eps)
        return y * self.weight + self.bias if self.affine else y


def convert_batch_norm(module: nn.Module) -> nn.Module:
    """Turn every BatchNorm1d of `module` into a SyncedBatchNorm1d in place (same state)."""
    for m in module.modules():
        if type(m) is nn.BatchNorm1d:
            m.__class__ = SyncedBatchNorm1d
    return module


def set_batch_norm_sync(module: nn.Module, synced: bool) -> None:
    for m in module.modules():
        if isinstance(m, SyncedBatchNorm1d):
            m.synced = synced


def all_reduce_sum_(x: torch.Tensor, ctx: Context) -> torch.Tensor:
    """In-place sum over ranks (no-op in one process)."""
    if ctx.active:
        dist.all_reduce(x, op=dist.ReduceOp.SUM)
    return x


def barrier(ctx: Context) -> None:
    if ctx.active:
        dist.barrier()
