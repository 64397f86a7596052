"""Chamfer distance as in Manual-PA (pytorch3d defaults).

CD(X, Y) = mean_x min_y |x - y|^2 + mean_y min_x |y - x|^2  (squared distances,
the mean each way, the two summed).

The nearest neighbours are found without autograd from |x|^2 + |y|^2 - 2 x.y
(a batched matmul, two for large sets); the distances to them are then recomputed directly,
|x - y_nn(x)|^2, with autograd. Values are the exact squared distances, and the
gradient is min's (it reaches each point and its nearest neighbour), while the
backward pass never touches the n x m distance matrix.
"""

from __future__ import annotations

import torch

# from this many pairs (n x m) the two ways get a product each (one CPU thread, with the
# backward pass: 8 x 640 x 640 pairs 6.5 instead of 8.5 ms; 1088 x 32 x 32 no faster)
SEPARATE_PRODUCTS = 128 * 128


def _nearest(x: torch.Tensor, y: torch.Tensor, x_mask: torch.Tensor | None, y_mask: torch.Tensor | None):
    """Index of the nearest real y of every x (..., n) and of the nearest real x of every y (..., m).

    A matmul gives the squared distances |x|^2 + |y|^2 - 2 x.y of every pair ([x, |x|^2, 1]
    times [-2y, 1, |y|^2]); its row minima are the x -> y neighbours, its column minima (for a
    large matrix: the row minima of the transposed product) the y -> x ones. Rounding is about
    1e-7 (|x|^2 + |y|^2): near ties may pick the other neighbour, never a far one. A padded point gets a huge norm, so it is nobody's nearest."""
    with torch.no_grad():
        x, y = x.detach(), y.detach()
        x_norm, y_norm = x.square().sum(-1, keepdim=True), y.square().sum(-1, keepdim=True)
        if x_mask is not None:
            x_norm = x_norm.masked_fill(~x_mask[..., None], 1e30)
        if y_mask is not None:
            y_norm = y_norm.masked_fill(~y_mask[..., None], 1e30)
        x_aug = torch.cat([x, x_norm, torch.ones_like(x_norm)], -1)
        y_aug = torch.cat([-2 * y, torch.ones_like(y_norm), y_norm], -1)
        distances = torch.matmul(x_aug, y_aug.transpose(-1, -2))  # (..., n, m)
        to_y = distances.min(-1).indices  # (..., n); min: faster than argmin on CPU
        if distances.shape[-1] * distances.shape[-2] < SEPARATE_PRODUCTS:
            return to_y, distances.min(-2).indices
        # a large matrix: the y -> x way as row minima of the transposed product (a reduction
        # along the last axis is nearly twice as fast on a CPU, more than the matmul costs)
        return to_y, torch.matmul(y_aug, x_aug.transpose(-1, -2)).min(-1).indices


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
