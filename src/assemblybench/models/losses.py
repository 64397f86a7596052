"""Trajectory losses of AssemblyDyno (normalised units), with identical parts matched first.

With R_i^k, t_i^k the true and R^_i^k, t^_i^k the predicted poses of part i at
time k (k = T is assembled), P_i its canonical points and CD the chamfer
distance of ``chamfer.py``:

* L_P  = CD( U_i R^_i^T P_i + t^_i^T , U_i R_i^T P_i + t_i^T )   (whole assembly, final time)
* L_T  = 1/(NT) sum_i,k || t^_i^k - t_i^k ||_2
* L_R  = 1/(NT) sum_i,k CD( R^_i^k P_i , R_i^k P_i )
* L_ST = 1/(N(T-1)) sum_i,k || t^_i^(k+1) - t^_i^k ||^2
* L_SR = 1/(N(T-1)) sum_i,k || q^_i^(k+1) - q^_i^k ||^2
* L_RMSE = 1/(NTP) sum || R^ p - R p ||^2   (Manual-PA's point error under rotation)

L = sum of lambda_X L_X. L_P is averaged over assemblies, the others over real parts.
Every term is computed for the whole batch at once (padded parts masked or taken out).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from .chamfer import chamfer
from .matching import match_identical_parts

LOSS_NAMES = ("L_P", "L_T", "L_R", "L_ST", "L_SR", "L_RMSE")


@dataclass
class LossWeights:
    lambda_p: float = 20.0
    lambda_t: float = 1.0
    lambda_r: float = 20.0
    lambda_st: float = 1.0
    lambda_sr: float = 20.0
    lambda_rmse: float = 0.0

    def of(self, name: str) -> float:
        return getattr(self, "lambda_" + name[2:].lower())


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """(..., 4) quaternions (w, x, y, z) -> (..., 3, 3)."""
    q = q / q.norm(dim=-1, keepdim=True)
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        -1,
    ).reshape(q.shape[:-1] + (3, 3))


def rotate(q: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """q (..., T, 4), points (..., P, 3) -> (..., T, P, 3): the points under each rotation."""
    return torch.matmul(points[..., None, :, :], quat_to_matrix(q).transpose(-1, -2))


def place(pose: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """pose (..., 7), points (..., P, 3) -> (..., P, 3): the points at the pose."""
    return rotate(pose[..., None, :4], points)[..., 0, :, :] + pose[..., None, 4:]


def match_targets(pred: torch.Tensor, target: torch.Tensor, points: torch.Tensor, groups: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Reorder `target` (B, N, T, 7) inside each group of identical parts to best fit `pred`.

    Cost of giving part a the trajectory of part c: two-way chamfer of a's points
    at its predicted final pose and c's points (the same shape) at c's true one,
    clamped at 1 (Manual-PA). Only pairs inside groups of two or more are computed.
    """
    with torch.no_grad():
        same = (groups[:, :, None] == groups[:, None, :]) & mask[:, :, None] & mask[:, None, :]
        b, a, c = (same & (same.sum(-1) >= 2)[:, :, None]).nonzero(as_tuple=True)
        B, N = mask.shape
        cost = pred.new_full((B, N, N), torch.inf)
        cost[b, a, c] = chamfer(place(pred[b, a, -1], points[b, a]), place(target[b, c, -1], points[b, c])).clamp(max=1.0)
        index = match_identical_parts(cost, groups, mask)
    return torch.gather(target, 1, index[:, :, None, None].expand_as(target))


def trajectory_losses(pred: torch.Tensor, target: torch.Tensor, points: torch.Tensor, mask: torch.Tensor) -> dict[str, torch.Tensor]:
    """Each loss term, pred/target (B, N, T, 7) already matched, points (B, N, P, 3), mask (B, N)."""
    B, N, T, _ = pred.shape
    P = points.shape[2]

    # L_P: the whole assembly at the final time, padded parts masked out
    final_pred = place(pred[:, :, -1], points).reshape(B, N * P, 3)
    final_true = place(target[:, :, -1], points).reshape(B, N * P, 3)
    point_mask = mask[:, :, None].expand(B, N, P).reshape(B, N * P)
    l_p = chamfer(final_pred, final_true, point_mask, point_mask).mean()

    # every other term is a mean over the real parts: take them out of the padding once
    pred, target, points = pred[mask], target[mask], points[mask]  # (M, T, 7), (M, T, 7), (M, P, 3)
    n_parts = max(pred.shape[0], 1)

    # L_T: l2 norm (eps keeps the gradient finite at zero error)
    dist = ((pred[..., 4:] - target[..., 4:]).square().sum(-1) + 1e-12).sqrt()  # (M, T)
    l_t = dist.mean(-1).sum() / n_parts

    # L_R and L_RMSE: rotated-only points
    rot_pred, rot_true = rotate(pred[..., :4], points), rotate(target[..., :4], points)  # (M, T, P, 3)
    l_r = chamfer(rot_pred, rot_true).mean(-1).sum() / n_parts
    l_rmse = (rot_pred - rot_true).square().sum(-1).mean(dim=(-1, -2)).sum() / n_parts

    if T > 1:
        l_st = (pred[:, 1:, 4:] - pred[:, :-1, 4:]).square().sum(-1).mean(-1).sum() / n_parts
        l_sr = (pred[:, 1:, :4] - pred[:, :-1, :4]).square().sum(-1).mean(-1).sum() / n_parts
    else:
        l_st = l_sr = pred.new_zeros(())
    return {"L_P": l_p, "L_T": l_t, "L_R": l_r, "L_ST": l_st, "L_SR": l_sr, "L_RMSE": l_rmse}


def total_loss(terms: dict[str, torch.Tensor], weights: LossWeights) -> torch.Tensor:
    return sum(weights.of(name) * terms[name] for name in LOSS_NAMES)
