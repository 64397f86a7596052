"""Chamfer distance as in Manual-PA (pytorch3d defaults).

CD(X, Y) = mean_x min_y |x - y|^2 + mean_y min_x |y - x|^2  (squared distances,
the mean each way, the two summed).

The nearest neighbours are found without autograd from |y|^2 - 2 x.y (one
batched matmul each way); the distances to them are then recomputed directly,
|x - y_nn(x)|^2, with autograd. Values are the exact squared distances, and the
gradient is min's (it reaches each point and its nearest neighbour), while the
backward pass never touches the n x m distance matrix.
"""

from __future__ import annotations

import torch


def _nearest_index(x: torch.Tensor, y: torch.Tensor, y_mask: torch.Tensor | None) -> torch.Tensor:
    """(..., n) index of the nearest real y of every x: argmin_j |y_j|^2 - 2 x.y_j (|x|^2 does
    not change the argmin), one matmul of x with a 1 appended by -2y with |y|^2 appended.
    Rounding is about 1e-7 |y|^2: near ties may pick the other neighbour, never a far one."""
    y_norm = y.square().sum(-1, keepdim=True)
    if y_mask is not None:
        y_norm = y_norm.masked_fill(~y_mask[..., None], 1e30)  # never the nearest
    x_aug = torch.cat([x, torch.ones_like(x[..., :1])], -1)
    y_aug = torch.cat([-2 * y, y_norm], -1)
    return torch.matmul(x_aug, y_aug.transpose(-1, -2)).min(-1).indices  # faster than argmin on CPU


def _nearest(x: torch.Tensor, y: torch.Tensor, x_mask: torch.Tensor | None, y_mask: torch.Tensor | None):
    """Index of the nearest real y of every x (..., n) and of the nearest real x of every y (..., m)."""
    with torch.no_grad():
        x, y = x.detach(), y.detach()
        return _nearest_index(x, y, y_mask), _nearest_index(y, x, x_mask)


def _gather_points(points: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """points (..., m, 3), index (..., n) -> (..., n, 3)."""
    return torch.gather(points, -2, index[..., None].expand(*index.shape, points.shape[-1]))


def chamfer(x: torch.Tensor, y: torch.Tensor, x_mask: torch.Tensor | None = None, y_mask: torch.Tensor | None = None) -> torch.Tensor:
    """Batched chamfer of (..., n, 3) and (..., m, 3) -> (...); masks (..., n)/(..., m) mark real points."""
    to_y, to_x = _nearest(x, y, x_mask, y_mask)
    x_to_y = (x - _gather_points(y, to_y)).square().sum(-1)  # (..., n)
    y_to_x = (y - _gather_points(x, to_x)).square().sum(-1)  # (..., m)
    if x_mask is None and y_mask is None:
        return x_to_y.mean(-1) + y_to_x.mean(-1)
    x_mask = torch.ones(x.shape[:-1], dtype=torch.bool, device=x.device) if x_mask is None else x_mask
    y_mask = torch.ones(y.shape[:-1], dtype=torch.bool, device=y.device) if y_mask is None else y_mask
    # where() rather than a product: a padded point's distance may be anything, even inf
    x_term = torch.where(x_mask, x_to_y, 0).sum(-1) / x_mask.sum(-1).clamp(min=1)
    y_term = torch.where(y_mask, y_to_x, 0).sum(-1) / y_mask.sum(-1).clamp(min=1)
    return x_term + y_term
