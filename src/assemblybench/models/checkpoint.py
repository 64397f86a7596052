"""A trained model's checkpoint: the spec that rebuilds it, building it, loading it.

Checkpoints hold plain tensors, dicts, lists, strings and numbers only and are
read with ``torch.load(weights_only=True)``, so a results folder from someone
else cannot run code when it is loaded.
"""

from __future__ import annotations

import pickle
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from .config import TRAJECTORY_ONLY_TRAIN_KEYS, ModelConfig, TrainConfig, Variant
from .order import OrderModel
from .trajectory import TrajectoryModel

if TYPE_CHECKING:
    from .data import Sample


def model_spec(kind: str, variant: Variant, model_cfg: ModelConfig, train_cfg: TrainConfig, samples: list[Sample]) -> dict:
    """Everything needed to rebuild a model from its checkpoint (an order model's without the
    train keys it never reads)."""
    s = samples[0]
    train = asdict(train_cfg)
    if kind == "order":
        train = {k: v for k, v in train.items() if k not in TRAJECTORY_ONLY_TRAIN_KEYS}
    return {
        "kind": kind,
        "variant": variant.to_dict(),
        "model": asdict(model_cfg),
        "train": train,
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


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu", stage: str = "train") -> dict:
    """A checkpoint read with ``weights_only=True``; one holding anything else (a file
    from an older version, or not ours) is refused with what to do, never unpickled."""
    try:
        return torch.load(path, map_location=map_location, weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError) as exc:
        raise ValueError(f"{path}: not a plain-tensor checkpoint (written by an older version, damaged, or not "
                         f"ours), so it is not loaded; delete it and rerun the {stage} stage ({exc})") from exc


def load_model(path: str | Path, device: str | torch.device = "cpu") -> tuple[torch.nn.Module, dict]:
    ckpt = load_checkpoint(path, map_location=device)
    model = build_model(ckpt["spec"]).to(device)
    model.load_state_dict(ckpt["model_state"])
    return model.eval(), ckpt["spec"]
