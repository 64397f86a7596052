"""Assignments: predicted assembly order from a similarity matrix, and the
matching of interchangeable (identical) parts before a loss."""

from __future__ import annotations

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment


def hungarian_order(similarity: np.ndarray) -> np.ndarray:
    """(N parts, N steps) similarity -> (N,) step of each part, maximising the total similarity."""
    sim = np.asarray(similarity, dtype=np.float64)
    rows, cols = linear_sum_assignment(-sim)
    step = np.empty(len(rows), dtype=np.int64)
    step[rows] = cols
    return step


def match_identical_parts(cost: torch.Tensor, groups: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Best target for each part when parts of one group are interchangeable.

    cost (B, N, N): cost[b, a, c] of giving part a the target of part c
    (e.g. two-way chamfer of a's predicted and c's true placement).
    groups (B, N) group ids, mask (B, N) real parts. Returns (B, N) long: the
    index of the part whose target part a gets; Hungarian inside each group of
    two or more parts, the identity elsewhere.
    """
    B, N = groups.shape
    target = torch.arange(N, device=groups.device).repeat(B, 1)
    cost_np = cost.detach().cpu().numpy()
    groups_np, mask_np = groups.cpu().numpy(), mask.cpu().numpy()
    for b in range(B):
        real = np.flatnonzero(mask_np[b])
        for g in np.unique(groups_np[b, real]):
            members = real[groups_np[b, real] == g]
            if len(members) < 2:
                continue
            rows, cols = linear_sum_assignment(cost_np[b][np.ix_(members, members)])
            target[b, torch.as_tensor(members[rows])] = torch.as_tensor(members[cols], device=groups.device)
    return target
