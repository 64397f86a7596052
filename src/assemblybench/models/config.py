"""Configuration of the learned models: the ``model:`` and ``train:`` config
sections, and one row of ``config/variants.tsv``."""

from __future__ import annotations

import math
import re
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


# train keys only the trajectory model reads: an order model's checkpoint and its workflow job
# leave them out, so that editing them retrains the trajectory models alone
TRAJECTORY_ONLY_TRAIN_KEYS = ("epochs", "steps", "loss_points")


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
    lr_cosine: bool = False  # decay lr to 0 along a half cosine over the run's optimiser steps
    lr_warmup_steps: int = 0  # with lr_cosine: rise linearly from 0 over this many steps first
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
    bn_assemblies: int = 0  # > 0: precise batch norm over a fixed seeded subset of this many training assemblies
    precision: str = "fp32"  # fp32 | bf16 (forward under bfloat16 autocast)
    fused_optimizer: bool = False  # AdamW's fused kernel
    compile: bool = False  # torch.compile the model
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


NAME_PATTERN = r"[A-Za-z0-9_-]+"  # names go into file paths, wildcards and shell commands
LAMBDAS = ("lambda_p", "lambda_t", "lambda_r", "lambda_st", "lambda_sr", "lambda_rmse")


class VariantTableError(ValueError):
    """A bad variants table; the message names the file, the row and the column."""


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
    if kind is int:
        try:
            return int(str(value).strip())
        except ValueError:
            raise ValueError(f"expected an integer, got {value!r}") from None
    try:
        number = float(value)
    except ValueError:
        raise ValueError(f"expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"expected a finite number, got {value!r}")
    return number


def _row_variant(values: dict, mask_steps: int | None) -> Variant:
    """The variant of one row's parsed cells; raises ValueError(column, message) on a bad cell."""
    name = values.get("name", "")
    if not re.fullmatch(NAME_PATTERN, name):
        raise ValueError("name", f"{name!r} is not a valid variant name; use letters, digits, '_' and '-' only "
                         "(names become file paths and command-line arguments)")
    for col in LAMBDAS:
        if col in values and values[col] < 0:
            raise ValueError(col, f"{values[col]} is negative; loss weights must be >= 0")
    if "mask_steps" in values:
        if values["mask_steps"] < 0:
            raise ValueError("mask_steps", f"{values['mask_steps']} is negative; use 0 (no masking) or features.mask_steps")
        if mask_steps is not None and values["mask_steps"] not in (0, mask_steps):
            raise ValueError("mask_steps", f"{values['mask_steps']} must be 0 or features.mask_steps = {mask_steps} "
                             "(the masked token set the features stage caches)")
    variant = Variant(**values)
    if variant.model not in LEARNED_MODELS + BASELINE_MODELS:
        raise ValueError("model", f"{variant.model!r}; use one of {', '.join(LEARNED_MODELS + BASELINE_MODELS)}")
    try:
        variant.simulated_settings
    except ValueError as exc:
        raise ValueError("simulate", str(exc)) from None
    return variant


def load_variants(path: str | Path, mask_steps: int | None = None) -> dict[str, Variant]:
    """Every row of the variants table as a checked `Variant`, by name, in table order.

    Each row must have as many cells as the header, a name of ``[A-Za-z0-9_-]+``, finite
    loss weights >= 0 and ``mask_steps`` >= 0 (with `mask_steps` given, the features
    stage's ``features.mask_steps``: 0 or that value). An empty cell is the column's
    default. A bad row raises `VariantTableError` naming the file, the row (its line
    number and name) and the column.
    """
    path = Path(path)
    if not path.is_file():
        raise VariantTableError(f"{path}: variants table not found; set `variants:` in the config to a TSV file")
    lines = path.read_text().splitlines()
    if not lines or not lines[0].strip():
        raise VariantTableError(f"{path}: empty; the first line must name the columns (tab-separated)")
    header = lines[0].split("\t")
    unknown = [c for c in header if c not in VARIANT_COLUMNS]
    if unknown or "name" not in header or len(set(header)) != len(header):
        raise VariantTableError(f"{path}: unknown or repeated columns {unknown or header} (known: {list(VARIANT_COLUMNS)}; "
                                "'name' is required)")
    variants: dict[str, Variant] = {}
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split("\t")
        where = f"{path}: row {number}"
        if len(cells) != len(header):
            raise VariantTableError(f"{where}: {len(cells)} tab-separated cells, the header has {len(header)}; "
                                    "fill every column (an empty cell means the default)")
        row = dict(zip(header, cells))
        where += f" (variant {row['name']!r})"
        values = {}
        for col, cell in row.items():
            if cell == "" and col not in ("description", "name"):
                continue  # empty cell: the default
            try:
                values[col] = _parse(cell, VARIANT_COLUMNS[col])
            except ValueError as exc:
                raise VariantTableError(f"{where}, column {col}: {exc}") from None
        try:
            variant = _row_variant(values, mask_steps)
        except ValueError as exc:
            col, message = exc.args if len(exc.args) == 2 else ("?", str(exc))
            raise VariantTableError(f"{where}, column {col}: {message}") from None
        if variant.name in variants:
            raise VariantTableError(f"{where}, column name: {variant.name!r} appears twice; names must be unique")
        variants[variant.name] = variant
    if not variants:
        raise VariantTableError(f"{path}: no variant rows")
    return variants


def read_variants(path: str | Path, mask_steps: int | None = None) -> pd.DataFrame:
    """The variants table (tab-separated, one row per variant, unique names), every row checked (`load_variants`)."""
    load_variants(path, mask_steps)
    return pd.read_csv(Path(path), sep="\t", dtype=str, keep_default_na=False)


def load_variant(path: str | Path, name: str, mask_steps: int | None = None) -> Variant:
    variants = load_variants(path, mask_steps)
    if name not in variants:
        raise KeyError(f"{path}: no variant named {name!r}; known: {list(variants)}")
    return variants[name]
