"""Frozen image encoders that turn a 224 px image into K patch tokens (K x C).

* ``mobilenet_v2`` (default): torchvision's ImageNet MobileNetV2; its last
  feature map is a 7 x 7 grid at 224 px, so K = 49 tokens of C = 1280.
* ``dino``: a DINOv2/DINOv3 checkpoint in a local folder, loaded with
  ``transformers.AutoModel``; the patch tokens of the last hidden state
  (CLS and register tokens dropped), K = (224 / patch size)^2.

``grid`` > 0 average-pools a square token grid to grid x grid tokens (``PooledTokens``):
fewer tokens for the models to project and attend to. The models' first layer on the
tokens is linear, so pooling the tokens equals pooling what that layer makes of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from .mobilenet import IMAGENET_MEAN, IMAGENET_STD, load_mobilenet_v2


def _normalise(images: np.ndarray, mean, std) -> torch.Tensor:
    x = torch.as_tensor(np.asarray(images, np.float32)).permute(0, 3, 1, 2)
    return (x - torch.tensor(mean).view(1, 3, 1, 1)) / torch.tensor(std).view(1, 3, 1, 1)


class MobileNetTokens:
    """(B, H, W, 3) images in [0, 1] -> (B, K, 1280) tokens of the final 7 x 7 grid (row-major)."""

    def __init__(self, path: str | Path | None = None, device: str = "cpu"):
        self.model = load_mobilenet_v2(path).to(device)
        self.device = device
        self.channels = self.model.out_channels

    @torch.no_grad()
    def __call__(self, images: np.ndarray) -> torch.Tensor:
        grid = self.model.features(_normalise(images, IMAGENET_MEAN, IMAGENET_STD).to(self.device))
        return grid.flatten(2).transpose(1, 2).cpu()


class DinoTokens:
    """(B, H, W, 3) images in [0, 1] -> (B, K, C) patch tokens of a local DINOv2/DINOv3 checkpoint."""

    def __init__(self, path: str | Path, device: str = "cpu"):
        from transformers import AutoConfig, AutoModel

        path = Path(path)
        if not (path / "config.json").exists():
            raise FileNotFoundError(f"{path}: no config.json; point features.image_encoder.path at a DINO checkpoint folder")
        config = AutoConfig.from_pretrained(path, local_files_only=True)
        self.model = AutoModel.from_pretrained(path, local_files_only=True).to(device).eval()
        self.device = device
        self.channels = int(config.hidden_size)
        self.patch = int(config.patch_size)
        # DINOv2 with registers / DINOv3 carry extra tokens after CLS
        self.n_prefix = 1 + int(getattr(config, "num_register_tokens", 0) or 0)
        mean = getattr(config, "image_mean", None) or IMAGENET_MEAN
        std = getattr(config, "image_std", None) or IMAGENET_STD
        self.mean, self.std = tuple(mean), tuple(std)

    @torch.no_grad()
    def __call__(self, images: np.ndarray) -> torch.Tensor:
        x = _normalise(images, self.mean, self.std).to(self.device)
        hidden = self.model(pixel_values=x).last_hidden_state
        k = (x.shape[-2] // self.patch) * (x.shape[-1] // self.patch)
        return hidden[:, -k:].cpu() if hidden.shape[1] >= k + self.n_prefix else hidden[:, self.n_prefix :].cpu()


class PooledTokens:
    """An encoder's (B, K, C) tokens of a square side x side grid, average-pooled to (B, grid^2, C)
    (``F.adaptive_avg_pool2d``: cells of the grid x grid split may overlap by a token)."""

    def __init__(self, encoder, grid: int):
        self.encoder, self.grid, self.channels = encoder, grid, encoder.channels

    def __call__(self, images: np.ndarray) -> torch.Tensor:
        tokens = self.encoder(images)
        B, K, C = tokens.shape
        side = math.isqrt(K)
        if side * side != K:
            raise ValueError(f"features.image_encoder.grid = {self.grid} pools a square token grid, but the encoder "
                             f"gives {K} tokens; set grid: 0")
        if self.grid >= side:
            return tokens
        square = tokens.float().transpose(1, 2).reshape(B, C, side, side)
        return F.adaptive_avg_pool2d(square, self.grid).flatten(2).transpose(1, 2)


@dataclass
class ImageEncoderConfig:
    kind: str = "mobilenet_v2"  # mobilenet_v2 | dino
    path: str | None = None  # weights file (mobilenet_v2) or checkpoint folder (dino)
    size: int = 224  # input side in pixels
    batch_size: int = 32
    grid: int = 0  # > 0: tokens average-pooled to grid x grid (0: the encoder's own grid)


def build_image_encoder(cfg: ImageEncoderConfig, device: str = "cpu"):
    if cfg.kind == "mobilenet_v2":
        encoder = MobileNetTokens(cfg.path, device)
    elif cfg.kind == "dino":
        if not cfg.path:
            raise ValueError("features.image_encoder.kind = dino needs features.image_encoder.path (a local checkpoint folder)")
        encoder = DinoTokens(cfg.path, device)
    else:
        raise ValueError(f"features.image_encoder.kind = {cfg.kind!r}; use mobilenet_v2 or dino")
    return PooledTokens(encoder, cfg.grid) if cfg.grid > 0 else encoder
