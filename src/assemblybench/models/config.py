"""Configuration of the learned models: the ``model:`` and ``train:`` config
sections, and one row of ``config/variants.tsv``."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

if TYPE_CHECKING:  # .losses imports torch; the workflow reads variants without it
    from .losses import LossWeights

VARIANT_COLUMNS = {
    "name": str, "model": str, "use_text": bool, "use_image": bool, "predict_trajectory": bool,
    "lambda_p": float, "lambda_t": float, "lambda_r": float, "lambda_st": float, "lambda_sr": float,
    "lambda_rmse": float, "mask_steps": int, "simulate": str, "description": str,
}


LEARNED_MODELS = ("assemblydyno", "manualpa")
BASELINE_MODELS = ("origin_identity", "mean_pose")  # baselines.sanity


@dataclass
class ModelConfig:
    dim: int = 64  # D, the common feature width
    heads: int = 4
    order_layers: int = 1  # set-transformer layers of the order model
    part_layers: int = 2  # self-attention layers over parts (trajectory model)
    time_layers: int = 2  # cross-attention layers over the temporal axis
    dropout: float = 0.0
    pointnet_channels: list[int] = field(default_factory=lambda: [64, 64, 64, 128, 1024])
    max_parts: int = 20  # larger assemblies are skipped by name at load time (the paper's range is 2..20)

    @classmethod
    def from_dict(cls, d: dict | None) -> "ModelConfig":
        from ..config.builder import build

        return build(cls, d, "model")


@dataclass
class TrainConfig:
    epochs: int = 15  # trajectory model
    order_epochs: int = 30
    batch_size: int = 16
    lr: float = 5e-4  # paper: 4e-5 (config/paper.yaml)
    weight_decay: float = 1e-4
    betas: list[float] = field(default_factory=lambda: [0.9, 0.999])
    lr_step_epochs: int = 0  # multiply lr by lr_gamma every this many epochs (0: constant)
    lr_gamma: float = 0.9
    grad_clip: float = 20.0
    tau: float = 0.07  # InfoNCE temperature
    manualpa_tau: float = 0.75  # ManualPA's Sinkhorn temperature
    sinkhorn_rounds: int = 3
    n_points: int = 64  # points per part fed to PointNet
    loss_points: int = 32  # points per part in the chamfer losses
    device: str = "auto"  # auto | cpu | cuda | cuda:<i>
    steps: int = 0  # > 0: optimiser steps of a trajectory model (sets its epochs); 0: epochs
    n_train: int = 0  # > 0: the first n of a seeded shuffle of the training split
    select: str = "val"  # keep the epoch of lowest validation loss ("val") or the last ("last")
    seed: int = 0

    @classmethod
    def from_dict(cls, d: dict | None, seed: int = 0) -> "TrainConfig":
        from ..config.builder import build

        return build(cls, {"seed": seed, **(d or {})}, "train")


@dataclass
class Variant:
    name: str
    model: str = "assemblydyno"  # assemblydyno | manualpa (learned) | origin_identity | mean_pose (no training)
    use_text: bool = True
    use_image: bool = True
    predict_trajectory: bool = True  # false: final pose + heuristic trajectory
    lambda_p: float = 20.0
    lambda_t: float = 1.0
    lambda_r: float = 20.0
    lambda_st: float = 1.0
    lambda_sr: float = 20.0
    lambda_rmse: float = 0.0
    mask_steps: int = 0  # 0: every diagram; > 0: the masked token set of the features stage
    # settings whose predictions are executed in the simulator: "standard,gt_order", "gt_order" or "none"
    simulate: str = "standard,gt_order"
    description: str = ""

    @property
    def simulated_settings(self) -> list[str]:
        settings = [] if self.simulate.strip() == "none" else [s.strip() for s in self.simulate.split(",") if s.strip()]
        unknown = sorted(set(settings) - {"standard", "gt_order"})
        if unknown:
            raise ValueError(f"variant {self.name!r}: simulate lists unknown settings {unknown}")
        return settings

    @property
    def learned(self) -> bool:
        """False for the sanity baselines, which have no models to train."""
        return self.model in LEARNED_MODELS

    @property
    def weights(self) -> LossWeights:
        from .losses import LossWeights

        return LossWeights(**{f.name: getattr(self, f.name) for f in fields(LossWeights)})

    @property
    def order_key(self) -> str:
        """Variants that agree on everything the order model sees share one order model."""
        return f"{self.model}-img{int(self.use_image)}-txt{int(self.use_text)}-mask{self.mask_steps}"

    def to_dict(self) -> dict:
        return asdict(self)


def _parse(value, kind):
    if kind is bool:
        if isinstance(value, bool):
            return value
        text = str(value).strip().lower()
        if text not in ("true", "false", "1", "0", "yes", "no"):
            raise ValueError(f"expected true/false, got {value!r}")
        return text in ("true", "1", "yes")
    if kind is str:
        return "" if pd.isna(value) else str(value)
    return kind(value)


def read_variants(path: str | Path) -> pd.DataFrame:
    """The variants table (tab-separated, one row per variant, unique names)."""
    path = Path(path)
    frame = pd.read_csv(path, sep="\t", dtype=str, keep_default_na=False)
    unknown = [c for c in frame.columns if c not in VARIANT_COLUMNS]
    if unknown or "name" not in frame.columns:
        raise ValueError(f"{path}: unknown columns {unknown} (known: {list(VARIANT_COLUMNS)}; 'name' is required)")
    if frame.name.duplicated().any():
        raise ValueError(f"{path}: duplicate variant names {sorted(frame.name[frame.name.duplicated()])}")
    return frame


def load_variant(path: str | Path, name: str) -> Variant:
    frame = read_variants(path)
    rows = frame[frame.name == name]
    if rows.empty:
        raise KeyError(f"{path}: no variant named {name!r}; known: {list(frame.name)}")
    row = rows.iloc[0]
    values = {}
    for col in frame.columns:
        if row[col] == "" and col != "description":
            continue  # empty cell: the default
        try:
            values[col] = _parse(row[col], VARIANT_COLUMNS[col])
        except ValueError as exc:
            raise ValueError(f"{path}: variant {name!r}, column {col}: {exc}") from exc
    variant = Variant(**values)
    if variant.model not in LEARNED_MODELS + BASELINE_MODELS:
        raise ValueError(f"{path}: variant {name!r}: model {variant.model!r}; use one of "
                         f"{', '.join(LEARNED_MODELS + BASELINE_MODELS)}")
    return variant
