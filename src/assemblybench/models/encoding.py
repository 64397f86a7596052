"""Sinusoidal position encoding (Vaswani et al. 2017) and instruction features.

PE(pos, 2i) = sin(pos / 10000^(2i/D)),  PE(pos, 2i+1) = cos(pos / 10000^(2i/D)).
"""

from __future__ import annotations

import math

import torch
from torch import nn


def sinusoidal_encoding(n: int, dim: int) -> torch.Tensor:
    """(n, dim) table of position encodings for positions 0..n-1."""
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    div = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * (-math.log(10000.0) / dim))
    pe = torch.zeros(n, dim)
    pe[:, 0::2] = torch.sin(pos * div)
    pe[:, 1::2] = torch.cos(pos * div)[:, : dim // 2]
    return pe


class InstructionEncoder(nn.Module):
    """Frozen step features -> instruction features f^I (B, N, K, D).

    Image tokens (K x C) and the text embedding (E) are each projected to D by
    a linear layer; the text is repeated along the patch axis, concatenated with
    the image tokens and projected: f^I = W [W_img x_img ; W_txt x_txt] + b.
    A hidden diagram (``visible`` false) is replaced by a learned mask token so
    the model can tell "no diagram" from "empty diagram". Without text
    (``use_text`` false) f^I = W_img x_img; without images, the text alone is
    repeated over K.
    """

    def __init__(self, image_dim: int, text_dim: int, dim: int, use_image: bool = True, use_text: bool = True):
        super().__init__()
        if not (use_image or use_text):
            raise ValueError("a model needs at least one instruction modality (use_image or use_text)")
        self.use_image, self.use_text = use_image, use_text
        self.image_proj = nn.Linear(image_dim, dim) if use_image else None
        self.text_proj = nn.Linear(text_dim, dim) if use_text else None
        self.mask_token = nn.Parameter(torch.zeros(dim)) if use_image else None
        self.fuse = nn.Linear(2 * dim, dim) if (use_image and use_text) else None

    def forward(self, image: torch.Tensor, text: torch.Tensor, visible: torch.Tensor) -> torch.Tensor:
        """image (B, N, K, C), text (B, N, E), visible (B, N) bool -> (B, N, K, D)."""
        K = image.shape[2]
        parts = []
        if self.use_image:
            B, N = visible.shape
            img = self.mask_token.expand(B, N, K, -1).clone()
            img[visible] = self.image_proj(image[visible].float())  # project only the shown diagrams
            parts.append(img)
        if self.use_text:
            parts.append(self.text_proj(text.float())[:, :, None].expand(-1, -1, K, -1))
        return self.fuse(torch.cat(parts, dim=-1)) if self.fuse is not None else parts[0]
