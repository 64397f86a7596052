"""Chamfer distance as in Manual-PA (pytorch3d defaults).

CD(X, Y) = mean_x min_y |x - y|^2 + mean_y min_x |y - x|^2  (squared distances,
the mean each way, the two summed).
"""

from __future__ import annotations

import torch


def squared_distances(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """(..., n, 3), (..., m, 3) -> (..., n, m) |x - y|^2; direct differences for small
    clouds (exact, and faster than cdist on many tiny batches), cdist for large ones."""
    if x.shape[-2] * y.shape[-2] * x[..., 0, 0].numel() <= 4_000_000:
        return (x[..., :, None, :] - y[..., None, :, :]).square().sum(-1)
    return torch.cdist(x, y).square()


def chamfer(x: torch.Tensor, y: torch.Tensor, x_mask: torch.Tensor | None = None, y_mask: torch.Tensor | None = None) -> torch.Tensor:
    """Batched chamfer of (..., n, 3) and (..., m, 3) -> (...); masks (..., n)/(..., m) mark real points."""
    d = squared_distances(x, y)
    if x_mask is None and y_mask is None:
        return d.min(dim=-1).values.mean(-1) + d.min(dim=-2).values.mean(-1)
    x_mask = torch.ones(x.shape[:-1], dtype=torch.bool, device=x.device) if x_mask is None else x_mask
    y_mask = torch.ones(y.shape[:-1], dtype=torch.bool, device=y.device) if y_mask is None else y_mask
    big = torch.finfo(d.dtype).max / 4
    d = d.masked_fill(~y_mask[..., None, :], big).masked_fill(~x_mask[..., :, None], big)
    x_to_y = (d.min(dim=-1).values * x_mask).sum(-1) / x_mask.sum(-1).clamp(min=1)
    y_to_x = (d.min(dim=-2).values * y_mask).sum(-1) / y_mask.sum(-1).clamp(min=1)
    return x_to_y + y_to_x
