"""Training loops of the order model and the trajectory model (trained separately).

AdamW, gradient clipping, an optional step or cosine decay of the learning rate;
deterministic given the seed (seeded initialisation and per-epoch shuffles,
deterministic algorithms);
``last.pt`` after every epoch so a crashed run resumes where it stopped; the
final checkpoint carries the configuration needed to rebuild the model.
The trajectory model always sees the ground-truth order (Pi = identity, since
samples are stored in step order). Each split is padded once
(``models/batches.py``); a batch is an index into it.

Under torchrun the same loop runs data-parallel (``training/distributed.py``): each
optimiser step's batch is dealt to the ranks, batch norm is synced, and only
rank 0 writes checkpoints, curves and the progress bar.
"""

from __future__ import annotations

import logging
import math
import os
import random
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np
import pandas as pd
import torch
from torch.nn.parallel import DistributedDataParallel
from tqdm import tqdm

from ..devices import torch_device
from ..io import schema
from ..models.batches import PaddedSplit
from ..models.checkpoint import build_model, load_checkpoint, model_spec
from ..models.config import TRAJECTORY_ONLY_TRAIN_KEYS, ModelConfig, TrainConfig, Variant
from ..models.losses import LossWeights, match_targets, total_loss, trajectory_losses
from ..models.order import OrderModel
from ..models.trajectory import TrajectoryModel
from . import distributed, speed
from .distributed import SINGLE, Context

if TYPE_CHECKING:
    from ..models.data import Sample

log = logging.getLogger(__name__)

# losses.py: L_P is a mean over assemblies, every other term a mean over real parts
ASSEMBLY_MEAN_TERMS = frozenset({"L_P"})


def collate(samples: list[Sample], device: str | torch.device = "cpu") -> dict[str, torch.Tensor]:
    """``models.data.collate``, imported on first use: that module pulls in the dataset
    readers (trimesh), which the training steps themselves do not need."""
    from ..models import data

    return data.collate(samples, device)


def padded(samples: list[Sample] | PaddedSplit, device) -> PaddedSplit:
    """`samples` padded once (``models/batches.py``), so that no pass over them collates again."""
    return samples if isinstance(samples, PaddedSplit) else PaddedSplit.of(samples, device)


def seed_everything(seed: int, device: torch.device) -> None:
    """Seed every generator; on CUDA also ask for deterministic kernels (CPU kernels
    already are, and the switch costs seconds of imports)."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
    if device.type == "cuda":
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
        torch.use_deterministic_algorithms(True, warn_only=True)
        torch.backends.cudnn.benchmark = False


# ---------------------------------------------------------------- losses per batch

def unwrap(model: torch.nn.Module) -> torch.nn.Module:
    """The model inside a torch.compile and/or DDP wrapper."""
    model = getattr(model, "_orig_mod", model)
    model = model.module if isinstance(model, DistributedDataParallel) else model
    return getattr(model, "_orig_mod", model)


ForwardContext = Callable[[], AbstractContextManager]


def order_step(model: OrderModel, batch: dict, forward: ForwardContext = nullcontext) -> dict[str, torch.Tensor]:
    with forward():
        similarity = model(batch)
    return unwrap(model).loss(similarity.float(), batch)


def trajectory_step(model: TrajectoryModel, batch: dict, variant: Variant, loss_points: int,
                    forward: ForwardContext = nullcontext) -> dict[str, torch.Tensor]:
    """The loss terms of one batch; `forward` gives the context of the forward pass
    (``training.speed.autocast``); the poses come out in float32 and the losses are float32."""
    with forward():
        pred = model(batch)  # the true order: part i at step i
    return prediction_losses(pred, batch, variant, loss_points)


def prediction_losses(pred: torch.Tensor, batch: dict, variant: Variant, loss_points: int) -> dict[str, torch.Tensor]:
    """The loss terms of poses `pred` (B, N, T, 7) against the batch's trajectories, identical
    parts matched first, and their weighted total."""
    mask = batch["mask"]
    target = batch["trajectories"][:, :, -pred.shape[2]:]  # T = 1: the final pose only
    pts = batch["points"][:, :, :loss_points]
    target = match_targets(pred, target, pts, batch["groups"], mask)
    terms = trajectory_losses(pred, target, pts, mask)
    terms["total"] = total_loss(terms, variant.weights)
    return terms


def weighted_terms(terms: dict[str, torch.Tensor], weights: LossWeights | None, part_share: float,
                   assembly_share: float) -> dict[str, torch.Tensor]:
    """A micro-batch's loss terms as its share of the effective batch's terms.

    A mean over real parts is multiplied by n_parts(micro) / n_parts(batch), L_P
    (a mean over assemblies) by B(micro) / B(batch); the total is rebuilt from the
    weighted terms, sum_X lambda_X w_X L_X (trajectory model, `weights` given), or
    weighted as a part mean (order model). Summed over a batch's micro-batches
    these are the terms of the whole batch.
    """
    out = {k: v * (assembly_share if k in ASSEMBLY_MEAN_TERMS else part_share) for k, v in terms.items() if k != "total"}
    out["total"] = total_loss(out, weights) if weights is not None else terms["total"] * part_share
    return out


def optimiser_step(net: torch.nn.Module, optimiser: torch.optim.Optimizer, step: Callable, chunk: list,
                   n_parts: list[int], make_batch: Callable, weights: LossWeights | None, grad_clip: float,
                   ctx: Context = SINGLE, accumulation: int = 1, label: str = "") -> dict[str, float]:
    """One optimiser step over the effective batch `chunk` (items with `n_parts`
    parts each; ``make_batch(items)`` gives their padded batch on the device: in `fit`
    the items are rows of the split, padded once before the first epoch).

    The batch is split into this rank's micro-batches (``distributed.micro_batches``);
    each one's weighted loss is back-propagated (times W when dealt across ranks,
    since DDP averages over ranks), gradients accumulate, DDP syncs them at the
    last micro-step, then clipping and the update. Returns this rank's share of
    the batch's loss terms (summed over ranks: the batch's terms).
    """
    plan = distributed.micro_batches(len(chunk), accumulation, ctx.world_size, ctx.rank)
    batch_parts = sum(n_parts)
    optimiser.zero_grad(set_to_none=True)
    shares: dict[str, float] = {}
    for i, micro in enumerate(plan):
        distributed.set_batch_norm_sync(net, micro.synced)
        defer_sync = isinstance(net, DistributedDataParallel) and i < len(plan) - 1
        with net.no_sync() if defer_sync else nullcontext():
            terms = step(net, make_batch([chunk[p] for p in micro.positions]))
            if not torch.isfinite(terms["total"]):
                bad = sorted(k for k, v in terms.items() if k != "total" and not torch.isfinite(v)) or ["total"]
                raise FloatingPointError(f"{label}: non-finite loss ({', '.join(bad)}); lower train.lr")
            part = weighted_terms(terms, weights, sum(n_parts[p] for p in micro.positions) / batch_parts,
                                  len(micro.positions) / len(chunk))
            (part["total"] * ctx.world_size if micro.synced else part["total"]).backward()
        counted = 1 if micro.synced else ctx.world_size  # a group every rank computed counts once over the ranks
        for k, v in part.items():
            shares[k] = shares.get(k, 0.0) + float(v.detach()) / counted
    norm = torch.nn.utils.clip_grad_norm_(net.parameters(), grad_clip)
    if not torch.isfinite(norm):  # stop before the update: the weights stay those of the last finite step
        raise FloatingPointError(f"{label}: non-finite gradient norm; lower train.lr or train.grad_clip")
    optimiser.step()
    return shares


# ---------------------------------------------------------------- the loop

def _atomic_save(obj, path: Path) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(obj, tmp)
    tmp.replace(path)


def _sum_over_ranks(values: dict[str, float], ctx: Context, device) -> dict[str, float]:
    if not ctx.active:
        return values
    names = list(values)  # the same order on every rank
    total = distributed.all_reduce_sum_(torch.tensor([values[k] for k in names], dtype=torch.float64, device=device), ctx)
    return dict(zip(names, total.tolist()))


def calibration_rows(n_train: int, n_assemblies: int, seed: int) -> list[int]:
    """The training rows whose batches set the batch-norm statistics: all of them in order, or
    (0 < `n_assemblies` < `n_train`) the first `n_assemblies` of a seeded shuffle, the same every
    epoch, so that the families are mixed as in the training batches."""
    if n_assemblies <= 0 or n_assemblies >= n_train:
        return list(range(n_train))
    order = torch.randperm(n_train, generator=torch.Generator().manual_seed(seed * 100_003 + 99_991))
    return order[:n_assemblies].tolist()


@torch.no_grad()
def recalibrate_batch_norm(model: torch.nn.Module, samples: list[Sample] | PaddedSplit, batch_size: int, device,
                           ctx: Context = SINGLE, rows: list[int] | None = None) -> None:
    """Set PointNet's batch-norm statistics to their exact average over the batches of `samples`
    (of its `rows`, in that order, when given) under the current weights ("precise BN"). The
    running averages kept during training lag behind weights that change every step, and with
    few batches per epoch they make eval-mode outputs far from train-mode ones.

    Data-parallel, rank r averages the batches r, r + W, ... and the ranks'
    averages are combined weighted by their batch counts, so every rank ends
    with the average over all batches, as one process would."""
    norms = [m for m in model.points.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    momenta = [m.momentum for m in norms]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # cumulative average over the batches below
    distributed.set_batch_norm_sync(model, False)  # each batch's own statistics
    model.points.train()
    split = padded(samples, device)
    rows = list(range(len(split))) if rows is None else rows
    starts = list(range(0, len(rows), batch_size))
    for b in distributed.shard(len(starts), ctx):
        batch = split.batch(rows[starts[b] : starts[b] + batch_size])
        model.points(batch["points"], batch["mask"])
    if ctx.active:
        for m in norms:
            n = m.num_batches_tracked.to(m.running_mean)
            stats = distributed.all_reduce_sum_(torch.cat([m.running_mean * n, m.running_var * n, n[None]]), ctx)
            C = m.running_mean.numel()
            m.running_mean.copy_(stats[:C] / stats[-1])
            m.running_var.copy_(stats[C : 2 * C] / stats[-1])
            m.num_batches_tracked.fill_(int(stats[-1].round()))
    for m, momentum in zip(norms, momenta):
        m.momentum = momentum
    model.eval()


def _mean_losses(model, step, samples: list[Sample] | PaddedSplit, batch_size, device,
                 ctx: Context = SINGLE) -> dict[str, float]:
    """Each loss term averaged over `samples` (eval mode); the batches are shared among the ranks."""
    model.eval()
    split = padded(samples, device)
    sums: dict[str, float] = {}
    starts = list(range(0, len(split), batch_size))
    with torch.no_grad():
        for b in distributed.shard(len(starts), ctx):
            rows = range(starts[b], min(starts[b] + batch_size, len(split)))
            for k, v in step(model, split.batch(rows)).items():
                sums[k] = sums.get(k, 0.0) + float(v.detach()) * len(rows)
    if ctx.active and not sums:  # a rank with no batch still joins the sum
        sums = {k: 0.0 for k in step(model, split.batch([0]))}
    return {k: v / len(split) for k, v in _sum_over_ranks(sums, ctx, device).items()}


def restore_rng(state) -> None:
    """Set the CPU generator from a saved state; map_location may have put that
    tensor on the GPU, where ``torch.set_rng_state`` refuses it."""
    torch.set_rng_state(state.cpu())


def _resumable(spec: dict) -> dict:
    """The part of a spec a resumed run must share (more or fewer epochs are fine; an order
    model's checkpoint from before its spec left out the trajectory-only keys still counts)."""
    ignored = {"epochs", "order_epochs", "steps"} | (set(TRAJECTORY_ONLY_TRAIN_KEYS) if spec["kind"] == "order" else set())
    train = {k: v for k, v in spec["train"].items() if k not in ignored}
    return {**spec, "train": train}


def epochs_of(kind: str, train_cfg: TrainConfig, n_train: int) -> int:
    """Epochs of a model: ``order_epochs``, ``epochs``, or for a trajectory model with
    ``steps`` > 0 as many epochs as those optimiser steps need at ``batch_size``."""
    if kind == "order":
        return train_cfg.order_epochs
    if train_cfg.steps > 0:
        return math.ceil(train_cfg.steps / max(math.ceil(n_train / train_cfg.batch_size), 1))
    return train_cfg.epochs


def learning_rate(train_cfg: TrainConfig, epoch: int, step: int, total_steps: int) -> float:
    """The learning rate of optimiser step `step` (0-based, counted over the whole run of
    `total_steps`) in `epoch`: constant, decayed by lr_gamma every lr_step_epochs epochs, or
    a linear warm-up and then a half cosine down to 0 (lr_cosine)."""
    if train_cfg.lr_cosine:
        if train_cfg.lr_step_epochs > 0:
            raise ValueError("train.lr_cosine and train.lr_step_epochs are two schedules; set one of them")
        warmup = train_cfg.lr_warmup_steps
        if step < warmup:
            return train_cfg.lr * (step + 1) / warmup
        progress = (step - warmup) / max(total_steps - warmup, 1)
        return train_cfg.lr * 0.5 * (1.0 + math.cos(math.pi * min(progress, 1.0)))
    if train_cfg.lr_step_epochs > 0:
        return train_cfg.lr * train_cfg.lr_gamma ** (epoch // train_cfg.lr_step_epochs)
    return train_cfg.lr


def fit(kind: str, variant: Variant, model_cfg: ModelConfig, train_cfg: TrainConfig, train: list[Sample],
        val: list[Sample], out_dir: str | Path, ctx: Context = SINGLE, accumulation: int = 1,
        device: torch.device | None = None) -> Path:
    """Train one model; writes ``<out_dir>/<kind>.pt``, ``<kind>_last.pt`` and ``<kind>_curve.parquet``.

    `ctx` is this process's place in a data-parallel job (``distributed.session``);
    `accumulation` micro-steps make one optimiser step of ``train_cfg.batch_size``
    assemblies; `device` defaults to ``train_cfg.device``."""
    if not train:
        raise ValueError(f"variant {variant.name}: no training assemblies; check the dataset's train split")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    final_path, last_path, curve_path = out_dir / f"{kind}.pt", out_dir / f"{kind}_last.pt", out_dir / f"{kind}_curve.parquet"
    device = device or torch_device(train_cfg.device)
    seed_everything(train_cfg.seed, device)  # the same seed on every rank: identical initial weights
    spec = model_spec(kind, variant, model_cfg, train_cfg, train)
    if accumulation > 1:
        spec["accumulation"] = accumulation  # batch-norm groups change with it; a resumed run must agree
    model = build_model(spec).to(device)
    if ctx.active:
        distributed.convert_batch_norm(model)
    optimiser = speed.make_optimizer(model, train_cfg)
    epochs = epochs_of(kind, train_cfg, len(train))
    forward = lambda: speed.autocast(train_cfg, device)  # noqa: E731
    if kind == "order":
        step = lambda m, b: order_step(m, b, forward)  # noqa: E731
    else:
        step = lambda m, b: trajectory_step(m, b, variant, train_cfg.loss_points, forward)  # noqa: E731
    weights = None if kind == "order" else variant.weights

    start, rows, best = 0, [], None
    if last_path.exists():  # every rank loads it; only rank 0 writes it
        try:
            ckpt = load_checkpoint(last_path, map_location=device)
        except ValueError as exc:  # an older or foreign file is not unpickled: train afresh over it
            log.warning("%s/%s: %s; starting afresh", variant.name, kind, exc)
            ckpt = {"spec": None, "epoch": epochs}
        if ckpt["spec"] is not None and _resumable(ckpt["spec"]) == _resumable(spec) and ckpt["epoch"] < epochs:
            model.load_state_dict(ckpt["model_state"])
            optimiser.load_state_dict(ckpt["optimizer_state"])
            start, rows, best = ckpt["epoch"] + 1, ckpt["curve"], ckpt.get("best")
            restore_rng(ckpt["rng"])
            log.info("%s/%s: resuming after epoch %d", variant.name, kind, ckpt["epoch"])
        else:
            # another configuration, or trained past this run's epochs: its weights are not this run's
            log.info("%s/%s: %s has another configuration or more epochs; starting afresh", variant.name, kind, last_path)
    net = DistributedDataParallel(model, device_ids=[device] if device.type == "cuda" else None,
                                  broadcast_buffers=False) if ctx.active else model
    net = speed.compiled(net, train_cfg)

    train_split, val_split = padded(train, device), padded(val, device) if val else None
    check_every = math.ceil(epochs / 100)
    bar = tqdm(range(start, epochs), desc=f"{variant.name} {kind}", unit="epoch", initial=start, total=epochs,
               disable=not ctx.is_main)
    steps_per_epoch = math.ceil(len(train) / train_cfg.batch_size)
    calibration_rows_of_run = calibration_rows(len(train), train_cfg.bn_assemblies, train_cfg.seed)
    for epoch in bar:
        model.train()
        order = torch.randperm(len(train), generator=torch.Generator().manual_seed(train_cfg.seed * 100_003 + epoch))
        sums: dict[str, float] = {}
        for i in range(0, len(train), train_cfg.batch_size):
            chunk = order[i : i + train_cfg.batch_size].tolist()  # rows of the padded split
            n_parts = train_split.n_parts[chunk].tolist()
            if len(chunk) == 1 and sum(n_parts) < 2:
                continue  # batch norm needs two parts
            for group in optimiser.param_groups:
                group["lr"] = learning_rate(train_cfg, epoch, epoch * steps_per_epoch + i // train_cfg.batch_size,
                                            epochs * steps_per_epoch)
            try:
                shares = optimiser_step(net, optimiser, step, chunk, n_parts, train_split.batch, weights,
                                        train_cfg.grad_clip, ctx, accumulation, label=f"{variant.name}/{kind} epoch {epoch}")
            except FloatingPointError as exc:
                kept = f"{last_path} keeps epoch {epoch - 1}" if epoch > 0 else "no epoch finished, nothing was saved"
                raise FloatingPointError(f"training stopped: {exc}; {kept}") from exc
            for k, v in shares.items():
                sums[k] = sums.get(k, 0.0) + v * len(chunk)
        losses = {k: v / len(train) for k, v in _sum_over_ranks(sums, ctx, device).items()}
        # evaluation-mode statistics and the validation pass at most ~100 times a run (a small
        # training set under a step budget has many short epochs), and always after the last epoch
        if (epoch + 1) % check_every and epoch != epochs - 1:
            rows += [{"variant": variant.name, "model": kind, "epoch": epoch, "component": k, "value": v}
                     for k, v in losses.items()]
            if ctx.is_main:
                _atomic_save({"spec": spec, "model_state": model.state_dict(), "optimizer_state": optimiser.state_dict(),
                              "epoch": epoch, "curve": rows, "rng": torch.get_rng_state(), "best": best}, last_path)
            continue
        recalibrate_batch_norm(model, train_split, train_cfg.batch_size, device, ctx, calibration_rows_of_run)
        if val:
            val_losses = _mean_losses(model, step, val_split, train_cfg.batch_size, device, ctx)
            losses.update({f"val_{k}": v for k, v in val_losses.items()})
        rows += [{"variant": variant.name, "model": kind, "epoch": epoch, "component": k, "value": v} for k, v in losses.items()]
        bar.set_postfix(loss=f"{losses['total']:.4f}", val=f"{losses.get('val_total', math.nan):.4f}")
        if train_cfg.select == "val" and "val_total" in losses and (best is None or losses["val_total"] < best["val_total"]):
            best = {"epoch": epoch, "val_total": losses["val_total"],
                    "model_state": {k: v.detach().clone() for k, v in model.state_dict().items()}}
        if ctx.is_main:
            _atomic_save({"spec": spec, "model_state": model.state_dict(), "optimizer_state": optimiser.state_dict(),
                          "epoch": epoch, "curve": rows, "rng": torch.get_rng_state(), "best": best}, last_path)
    if ctx.is_main:
        # the selected epoch (lowest validation loss) or, without validation or with select: last, the last one
        chosen = best if best is not None else {"epoch": epochs - 1, "model_state": model.state_dict()}
        log.info("%s/%s: keeping epoch %d of %d (select = %s)", variant.name, kind, chosen["epoch"], epochs,
                 train_cfg.select)
        _atomic_save({"spec": spec, "model_state": chosen["model_state"], "epochs": epochs,
                      "selected_epoch": chosen["epoch"]}, final_path)
        schema.write_table(pd.DataFrame(rows, columns=schema.TRAINING_CURVE.names), curve_path, schema.TRAINING_CURVE)
    distributed.barrier(ctx)  # no rank goes on (to a resumed run, say) before rank 0's files are written
    return final_path
