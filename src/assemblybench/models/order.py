"""Order models: which part belongs to which manual step.

Both score part i against step j by s_ij = max_k cos(f^P_i, f^I_jk) (max over
the K patch tokens) and decode a permutation with the Hungarian algorithm.

* AssemblyDyno: InfoNCE on s / tau (the paper's Eq. for L_order).
* ManualPA: s / tau (tau = 0.75), 3 Sinkhorn rounds, symmetric cross-entropy.

Identical parts (one group) are interchangeable: every step whose true part is
in part i's group counts as a positive, so swapping two identical parts leaves
the loss unchanged.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .encoding import InstructionEncoder
from .pointnet import PointNet
from .transformer import Encoder


def max_patch_similarity(parts: torch.Tensor, instructions: torch.Tensor) -> torch.Tensor:
    """parts (B, N, D), instructions (B, N, K, D) -> (B, N parts, N steps) cosine similarity, max over K."""
    p = F.normalize(parts, dim=-1)
    f = F.normalize(instructions, dim=-1)
    return torch.einsum("bid,bjkd->bijk", p, f).max(dim=-1).values


def positives(groups: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(B, N, N) bool: step j is a correct step for part i (parts in step order, same group)."""
    same = groups[:, :, None] == groups[:, None, :]
    return same & mask[:, :, None] & mask[:, None, :]


def _log_ratio(logits: torch.Tensor, pos: torch.Tensor, valid: torch.Tensor, dim: int) -> torch.Tensor:
    """log(sum_pos exp(l) / sum_valid exp(l)) along `dim`."""
    neg_inf = torch.finfo(logits.dtype).min
    num = torch.logsumexp(logits.masked_fill(~pos, neg_inf), dim=dim)
    den = torch.logsumexp(logits.masked_fill(~valid, neg_inf), dim=dim)
    return num - den


def info_nce(similarity: torch.Tensor, groups: torch.Tensor, mask: torch.Tensor, tau: float) -> torch.Tensor:
    """L = -1/M sum_i log( sum_{j in pos(i)} exp(s_ij / tau) / sum_j exp(s_ij / tau) ).

    similarity (B, N, N) part x step with parts in step order (part i's true
    step is i), groups (B, N), mask (B, N); M = number of real parts.
    """
    valid = mask[:, None, :].expand_as(similarity)
    terms = _log_ratio(similarity / tau, positives(groups, mask), valid, dim=-1)
    return -(terms * mask).sum() / mask.sum()


def sinkhorn(logits: torch.Tensor, mask: torch.Tensor, rounds: int = 3) -> torch.Tensor:
    """Log-domain Sinkhorn normalisation of (B, N, N) over the real rows/columns -> log of a soft permutation."""
    valid = mask[:, :, None] & mask[:, None, :]
    neg_inf = torch.finfo(logits.dtype).min
    log_p = logits.masked_fill(~valid, neg_inf)
    for _ in range(rounds):
        log_p = (log_p - torch.logsumexp(log_p, dim=-1, keepdim=True)).masked_fill(~valid, neg_inf)
        log_p = (log_p - torch.logsumexp(log_p, dim=-2, keepdim=True)).masked_fill(~valid, neg_inf)
    return log_p


def symmetric_cross_entropy(log_p: torch.Tensor, groups: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean of the row-wise (part -> step) and column-wise (step -> part) cross-entropies of a soft permutation."""
    valid = mask[:, :, None] & mask[:, None, :]
    pos = positives(groups, mask)
    rows = _log_ratio(log_p, pos, valid, dim=-1)
    cols = _log_ratio(log_p, pos, valid, dim=-2)
    m = mask.sum()
    return -0.5 * ((rows * mask).sum() / m + (cols * mask).sum() / m)


class OrderModel(nn.Module):
    """PointNet parts + a small set transformer (no position encoding: the parts
    are an unordered set) against fused instruction features."""

    def __init__(self, image_dim: int, text_dim: int, dim: int, heads: int, layers: int, use_image: bool, use_text: bool,
                 pointnet_channels: tuple[int, ...], dropout: float = 0.0, kind: str = "assemblydyno", tau: float = 0.07,
                 sinkhorn_rounds: int = 3):
        super().__init__()
        if kind not in ("assemblydyno", "manualpa"):
            raise ValueError(f"order model kind {kind!r}; use assemblydyno or manualpa")
        self.kind, self.tau, self.sinkhorn_rounds = kind, tau, sinkhorn_rounds
        self.points = PointNet(dim, pointnet_channels)
        self.context = Encoder(dim, heads, 2 * dim, dropout, layers) if layers > 0 else None
        self.instructions = InstructionEncoder(image_dim, text_dim, dim, use_image, use_text)

    def forward(self, batch: dict) -> torch.Tensor:
        """(B, N parts, N steps) similarity."""
        mask = batch["mask"]
        parts = self.points(batch["points"], mask)
        if self.context is not None:
            parts = self.context(parts, ~mask)
        instr = self.instructions(batch["image"], batch["text"], batch["visible"])
        return max_patch_similarity(parts, instr)

    def scores(self, similarity: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """What the Hungarian step maximises: s for AssemblyDyno, the Sinkhorn log-permutation for ManualPA."""
        if self.kind == "manualpa":
            return sinkhorn(similarity / self.tau, mask, self.sinkhorn_rounds)
        return similarity

    def loss(self, similarity: torch.Tensor, batch: dict) -> dict[str, torch.Tensor]:
        if self.kind == "manualpa":
            total = symmetric_cross_entropy(self.scores(similarity, batch["mask"]), batch["groups"], batch["mask"])
        else:
            total = info_nce(similarity, batch["groups"], batch["mask"], self.tau)
        return {"total": total}
