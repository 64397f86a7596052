"""Assignments: predicted assembly order from a similarity matrix, and the
matching of interchangeable (identical) parts before a loss."""

from __future__ import annotations

import functools
import itertools

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment

# groups of identical parts up to this size are matched by trying all s! assignments at once
MAX_ENUMERATED = 6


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
    (e.g. two-way chamfer of a's predicted and c's true placement); only entries
    inside a group are read. groups (B, N) group ids, mask (B, N) real parts.
    Returns (B, N) long: the index of the part whose target part a gets; the
    assignment of least total cost inside each group of two or more parts (the
    identity elsewhere). Groups of one size are solved together: by trying every
    permutation up to ``MAX_ENUMERATED`` parts (the first least-cost one in
    lexicographic order, so the identity wins ties), by Hungarian above.
    """
    B, N = groups.shape
    target = torch.arange(N, device=groups.device).repeat(B, 1)
    same = (groups[:, :, None] == groups[:, None, :]) & mask[:, :, None] & mask[:, None, :]
    size = same.sum(-1)  # (B, N): members of each part's group, 0 for padding
    first = ~same.tril(-1).any(-1)  # no earlier member: the part that stands for its group
    leaders = first & (size >= 2)
    for s in size[leaders].unique().tolist():
        b, a = (leaders & (size == s)).nonzero(as_tuple=True)  # one row per group of s parts
        members = same[b, a].nonzero(as_tuple=True)[1].view(-1, s)  # (G, s) in ascending order
        sub = cost[b[:, None, None], members[:, :, None], members[:, None, :]]  # (G, s, s)
        best = _least_cost_permutations(sub)  # (G, s): column of each row
        target[b[:, None].expand_as(members), members] = members.gather(1, best)
    return target


def _least_cost_permutations(cost: torch.Tensor) -> torch.Tensor:
    """(G, s, s) square costs -> (G, s) long: the column each row takes, least total cost."""
    G, s, _ = cost.shape
    if s > MAX_ENUMERATED:
        cols = [linear_sum_assignment(c)[1] for c in cost.detach().double().cpu().numpy()]  # rows come back 0..s-1
        return torch.as_tensor(np.stack(cols), dtype=torch.long, device=cost.device)
    perms = _permutations(s, cost.device)  # (s!, s)
    totals = cost[:, torch.arange(s, device=cost.device), perms].sum(-1)  # (G, s!)
    return perms[totals.argmin(-1)]


@functools.cache
def _permutations(s: int, device: torch.device) -> torch.Tensor:
    return torch.tensor(list(itertools.permutations(range(s))), dtype=torch.long, device=device)
