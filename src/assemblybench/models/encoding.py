"""Sinusoidal position encoding (Vaswani et al. 2017) and instruction features.

PE(pos, 2i) = sin(pos / 10000^(2i/D)),  PE(pos, 2i+1) = cos(pos / 10000^(2i/D)).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def sinusoidal_encoding(n: int, dim: int) -> torch.Tensor:
    """(n, dim) table of position encodings for positions 0..n-1."""
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    div = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * (-math.log(10000.0) / dim))
    pe = torch.zeros(n, dim)
    pe[:, 0::2] = torch.sin(pos * div)
    pe[:, 1::2] = torch.cos(pos * div)[:, : dim // 2]
    return pe


def patch_encoding(n_tokens: int, dim: int) -> torch.Tensor:
    """(K, dim) position encodings of an image's K patch tokens (row-major grid).

    A square grid (K = side^2) gets a 2-D encoding: the first half of the channels
    encode the row, the second half the column; other K the 1-D encoding of the
    token index. Tokens of a CNN feature map carry little of where they are in the
    picture, and a diagram shows where the new part goes by where it is drawn.
    """
    side = math.isqrt(n_tokens)
    if side * side != n_tokens or dim < 4:
        return sinusoidal_encoding(n_tokens, dim)
    half = dim // 2
    row = sinusoidal_encoding(side, half)[:, None].expand(side, side, half)
    col = sinusoidal_encoding(side, dim - half)[None].expand(side, side, dim - half)
    return torch.cat([row, col], dim=-1).reshape(n_tokens, dim)


class _ShownTokens(torch.autograd.Function):
    """x W^T + b for the tokens of the shown diagrams, read from the batch a block of steps at a
    time: the widened (float32) copy of every token, which the backward pass would otherwise keep,
    is never made (the tokens are the largest tensor of a batch; copying them took longer than the
    matmul). The backward pass reads the blocks again for the weight gradient; the tokens are
    data, so they get none."""

    BLOCK = 8  # steps per block: 8 x 49 tokens x 1280 channels x 4 bytes stays in the caches

    @staticmethod
    def forward(ctx, image, rows, weight, bias):
        """image (S, K, C) any float dtype, rows (M,) long, weight (D, C), bias (D,) -> (M, K, D)."""
        out = weight.new_empty(rows.numel(), image.shape[1], weight.shape[0])
        for start in range(0, rows.numel(), _ShownTokens.BLOCK):
            block = slice(start, start + _ShownTokens.BLOCK)
            torch.matmul(image.index_select(0, rows[block]).to(weight.dtype), weight.t(), out=out[block])
        ctx.save_for_backward(image, rows, weight)
        return out.add_(bias)

    @staticmethod
    def backward(ctx, grad):
        image, rows, weight = ctx.saved_tensors
        grad_weight = torch.zeros_like(weight)
        for start in range(0, rows.numel(), _ShownTokens.BLOCK):
            block = slice(start, start + _ShownTokens.BLOCK)
            x = image.index_select(0, rows[block]).to(weight.dtype).flatten(0, 1)
            grad_weight.addmm_(grad[block].flatten(0, 1).t(), x)
        return None, None, grad_weight, grad.sum(dim=(0, 1))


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
        """image (B, N, K, C), text (B, N, E), visible (B, N) bool -> (B, N, K, D).

        With both modalities the fusion is evaluated as W_img' x_img + (W_txt' W_txt x_txt + b),
        W = [W_img' W_txt']: the two image matmuls folded into one (D x C) and the text term
        computed once per step instead of once per token; the same function as W [.; .] + b.
        """
        B, N, K = image.shape[:3]
        if self.fuse is None and not self.use_image:
            return self.text_proj(text.float())[:, :, None].expand(-1, -1, K, -1)
        if self.fuse is None:
            weight, bias, hidden = self.image_proj.weight, self.image_proj.bias, self.mask_token
        else:
            D = self.mask_token.shape[0]
            fuse_img, fuse_txt = self.fuse.weight[:, :D], self.fuse.weight[:, D:]
            weight, bias, hidden = fuse_img @ self.image_proj.weight, fuse_img @ self.image_proj.bias, fuse_img @ self.mask_token
        kind = weight.device.type
        if torch.is_autocast_enabled(kind):  # the projection in autocast's dtype (bfloat16), done by hand below
            dtype = torch.get_autocast_dtype(kind)
            weight, bias, hidden = weight.to(dtype), bias.to(dtype), hidden.to(dtype)
        img = hidden.expand(B, N, K, -1).clone()
        shown = visible.flatten().nonzero().squeeze(1)  # project only the shown diagrams
        with torch.autocast(kind, enabled=False):
            img.view(B * N, K, -1)[shown] = _ShownTokens.apply(image.reshape(B * N, K, -1), shown, weight, bias)
        if self.fuse is None:
            return img
        return img + F.linear(self.text_proj(text.float()), fuse_txt, self.fuse.bias)[:, :, None]
