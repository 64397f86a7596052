"""Training loops of the order model and the trajectory model (trained separately).

AdamW, gradient clipping, optional step decay; deterministic given the seed
(seeded initialisation and per-epoch shuffles, deterministic algorithms);
``last.pt`` after every epoch so a crashed run resumes where it stopped; the
final checkpoint carries the configuration needed to rebuild the model.
The trajectory model always sees the ground-truth order (Pi = identity, since
samples are stored in step order).
"""

from __future__ import annotations

import logging
import math
import os
import random
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from tqdm import tqdm

from .io import schema
from .models.config import ModelConfig, TrainConfig, Variant
from .models.data import Sample, collate
from .models.losses import match_targets, total_loss, trajectory_losses
from .models.order import OrderModel
from .models.trajectory import TrajectoryModel

log = logging.getLogger(__name__)


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise RuntimeError(f"train.device = {name} but CUDA is not available; use auto or cpu")
    return torch.device(name)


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


# ---------------------------------------------------------------- model building

def model_spec(kind: str, variant: Variant, model_cfg: ModelConfig, train_cfg: TrainConfig, samples: list[Sample]) -> dict:
    """Everything needed to rebuild a model from its checkpoint."""
    s = samples[0]
    return {
        "kind": kind,
        "variant": variant.to_dict(),
        "model": asdict(model_cfg),
        "train": asdict(train_cfg),
        "image_dim": int(s.image.shape[-1]),
        "text_dim": int(s.text.shape[-1]),
        "n_times": int(s.trajectories.shape[1]) if variant.predict_trajectory else 1,
    }


def build_model(spec: dict) -> torch.nn.Module:
    v, m, t = Variant(**spec["variant"]), ModelConfig(**spec["model"]), TrainConfig(**spec["train"])
    if spec["kind"] == "order":
        return OrderModel(spec["image_dim"], spec["text_dim"], m.dim, m.heads, m.order_layers, v.use_image, v.use_text,
                          tuple(m.pointnet_channels), m.dropout, kind=v.model,
                          tau=t.manualpa_tau if v.model == "manualpa" else t.tau, sinkhorn_rounds=t.sinkhorn_rounds)
    return TrajectoryModel(spec["image_dim"], spec["text_dim"], m.dim, m.heads, m.part_layers, m.time_layers,
                           spec["n_times"], v.use_image, v.use_text, tuple(m.pointnet_channels), m.dropout)


def load_model(path: str | Path, device: str | torch.device = "cpu") -> tuple[torch.nn.Module, dict]:
    ckpt = torch.load(path, map_location=device, weights_only=False)
    model = build_model(ckpt["spec"]).to(device)
    model.load_state_dict(ckpt["model_state"])
    return model.eval(), ckpt["spec"]


# ---------------------------------------------------------------- losses per batch

def order_step(model: OrderModel, batch: dict) -> dict[str, torch.Tensor]:
    return model.loss(model(batch), batch)


def trajectory_step(model: TrajectoryModel, batch: dict, variant: Variant, loss_points: int) -> dict[str, torch.Tensor]:
    mask = batch["mask"]
    B, N = mask.shape
    gt_order = torch.arange(N, device=mask.device).repeat(B, 1)
    pred = model(batch, gt_order)
    target = batch["trajectories"][:, :, -pred.shape[2]:]  # T = 1: the final pose only
    pts = batch["points"][:, :, :loss_points]
    target = match_targets(pred, target, pts, batch["groups"], mask)
    terms = trajectory_losses(pred, target, pts, mask)
    terms["total"] = total_loss(terms, variant.weights)
    return terms


# ---------------------------------------------------------------- the loop

def _atomic_save(obj, path: Path) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(obj, tmp)
    tmp.replace(path)


@torch.no_grad()
def recalibrate_batch_norm(model: torch.nn.Module, samples: list[Sample], batch_size: int, device) -> None:
    """Set PointNet's batch-norm statistics to their exact average over `samples`
    under the current weights ("precise BN"). The running averages kept during
    training lag behind weights that change every step, and with few batches per
    epoch they make eval-mode outputs far from train-mode ones."""
    norms = [m for m in model.points.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    momenta = [m.momentum for m in norms]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # cumulative average over the batches below
    model.points.train()
    for i in range(0, len(samples), batch_size):
        batch = collate(samples[i : i + batch_size], device)
        model.points(batch["points"], batch["mask"])
    for m, momentum in zip(norms, momenta):
        m.momentum = momentum
    model.eval()


def _mean_losses(model, step, samples, batch_size, device) -> dict[str, float]:
    model.eval()
    sums: dict[str, float] = {}
    with torch.no_grad():
        for i in range(0, len(samples), batch_size):
            chunk = samples[i : i + batch_size]
            for k, v in step(model, collate(chunk, device)).items():
                sums[k] = sums.get(k, 0.0) + float(v.detach()) * len(chunk)
    return {k: v / len(samples) for k, v in sums.items()}


def _resumable(spec: dict) -> dict:
    """The part of a spec a resumed run must share (more or fewer epochs are fine)."""
    train = {k: v for k, v in spec["train"].items() if k not in ("epochs", "order_epochs")}
    return {**spec, "train": train}


def fit(kind: str, variant: Variant, model_cfg: ModelConfig, train_cfg: TrainConfig, train: list[Sample],
        val: list[Sample], out_dir: str | Path) -> Path:
    """Train one model; writes ``<out_dir>/<kind>.pt``, ``<kind>_last.pt`` and ``<kind>_curve.parquet``."""
    if not train:
        raise ValueError(f"variant {variant.name}: no training assemblies; check the dataset's train split")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    final_path, last_path, curve_path = out_dir / f"{kind}.pt", out_dir / f"{kind}_last.pt", out_dir / f"{kind}_curve.parquet"
    device = resolve_device(train_cfg.device)
    seed_everything(train_cfg.seed, device)
    spec = model_spec(kind, variant, model_cfg, train_cfg, train)
    model = build_model(spec).to(device)
    optimiser = torch.optim.AdamW(model.parameters(), lr=train_cfg.lr, weight_decay=train_cfg.weight_decay,
                                  betas=tuple(train_cfg.betas))
    epochs = train_cfg.order_epochs if kind == "order" else train_cfg.epochs
    step = order_step if kind == "order" else (lambda m, b: trajectory_step(m, b, variant, train_cfg.loss_points))

    start, rows = 0, []
    if last_path.exists():
        ckpt = torch.load(last_path, map_location=device, weights_only=False)
        if _resumable(ckpt["spec"]) == _resumable(spec):
            model.load_state_dict(ckpt["model_state"])
            optimiser.load_state_dict(ckpt["optimizer_state"])
            start, rows = ckpt["epoch"] + 1, ckpt["curve"]
            torch.set_rng_state(ckpt["rng"])
            log.info("%s/%s: resuming after epoch %d", variant.name, kind, ckpt["epoch"])
        else:
            log.info("%s/%s: %s has another configuration; starting afresh", variant.name, kind, last_path)

    bar = tqdm(range(start, epochs), desc=f"{variant.name} {kind}", unit="epoch", initial=start, total=epochs)
    for epoch in bar:
        if train_cfg.lr_step_epochs > 0:
            for group in optimiser.param_groups:
                group["lr"] = train_cfg.lr * train_cfg.lr_gamma ** (epoch // train_cfg.lr_step_epochs)
        model.train()
        order = torch.randperm(len(train), generator=torch.Generator().manual_seed(train_cfg.seed * 100_003 + epoch))
        sums: dict[str, float] = {}
        for i in range(0, len(train), train_cfg.batch_size):
            chunk = [train[j] for j in order[i : i + train_cfg.batch_size]]
            if len(chunk) == 1 and sum(s.n_parts for s in chunk) < 2:
                continue  # batch norm needs two parts
            terms = step(model, collate(chunk, device))
            if not torch.isfinite(terms["total"]):
                raise FloatingPointError(f"{variant.name}/{kind}: non-finite loss at epoch {epoch}; lower train.lr")
            optimiser.zero_grad(set_to_none=True)
            terms["total"].backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), train_cfg.grad_clip)
            optimiser.step()
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + float(v.detach()) * len(chunk)
        losses = {k: v / len(train) for k, v in sums.items()}
        recalibrate_batch_norm(model, train, train_cfg.batch_size, device)
        if val:
            losses.update({f"val_{k}": v for k, v in _mean_losses(model, step, val, train_cfg.batch_size, device).items()})
        rows += [{"variant": variant.name, "model": kind, "epoch": epoch, "component": k, "value": v} for k, v in losses.items()]
        bar.set_postfix(loss=f"{losses['total']:.4f}", val=f"{losses.get('val_total', math.nan):.4f}")
        _atomic_save({"spec": spec, "model_state": model.state_dict(), "optimizer_state": optimiser.state_dict(),
                      "epoch": epoch, "curve": rows, "rng": torch.get_rng_state()}, last_path)
    _atomic_save({"spec": spec, "model_state": model.state_dict(), "epochs": epochs}, final_path)
    schema.write_table(pd.DataFrame(rows, columns=schema.TRAINING_CURVE.names), curve_path, schema.TRAINING_CURVE)
    return final_path


