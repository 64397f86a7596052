"""Lightweight PointNet (Qi et al. 2017) part encoder, as in Image-PA / Manual-PA.

Shared 1-D convolutions 3-64-64-64-128-1024 with batch norm and ReLU, a max
pool over the points, then a linear layer to the model width D. A kernel-size-1
convolution shared over points is a linear layer applied to every point, which
is how it is written here (same function, faster on CPU than Conv1d).
"""

from __future__ import annotations

import torch
from torch import nn


class PointNet(nn.Module):
    def __init__(self, out_dim: int, channels: tuple[int, ...] = (64, 64, 64, 128, 1024)):
        super().__init__()
        layers: list[nn.Module] = []
        c_in = 3
        for c in channels:
            layers += [nn.Linear(c_in, c), nn.BatchNorm1d(c), nn.ReLU(inplace=True)]
            c_in = c
        self.convs = nn.Sequential(*layers)
        self.head = nn.Linear(c_in, out_dim)

    def forward(self, points: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        """(B, N, P, 3) part point clouds -> (B, N, D); `mask` (B, N) bool marks real parts.

        Only real parts go through the network, so padding never touches the
        batch-norm statistics.
        """
        B, N, P, _ = points.shape
        mask = torch.ones(B, N, dtype=torch.bool, device=points.device) if mask is None else mask
        real = points[mask]  # (M, P, 3)
        M = real.shape[0]
        per_point = self.convs(real.reshape(M * P, 3)).reshape(M, P, -1)
        feats = self.head(per_point.max(dim=1).values)  # max: cheaper backward than amax
        out = feats.new_zeros(B, N, feats.shape[-1])  # feats' dtype: bfloat16 under autocast
        out[mask] = feats
        return out
