"""Pre-norm transformer layers (``nn.TransformerEncoderLayer`` / ``nn.TransformerDecoderLayer``
with ``norm_first=True``, ReLU, batch first) whose dropout masks are cheap to draw on a CPU.

PyTorch's dropout draws one Bernoulli sample per element from the Mersenne twister: on the
2-CPU default about 1 ms for a (1088, 128) activation, 50 times the multiply it masks; the
20 dropouts of the default model's training step took 9 % of it. Here a mask takes 16 bits
per element from 64-bit random words (``torch.Tensor.random_``, about 7x faster), so the
keep probability is 1 - p rounded to 1/65,536. The attention probabilities get the
same dropout (PyTorch applies it inside ``scaled_dot_product_attention``).

The modules and parameter names are PyTorch's (``self_attn.in_proj_weight``, ``linear1``,
``norm1``, ...), so state dicts load either way, and with dropout off (eval mode) each layer
computes what PyTorch's does (a test compares them).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

_LEVELS = 1 << 16  # a mask element is 16 random bits


def dropout_mask(shape: torch.Size, p: float, device: torch.device) -> tuple[torch.Tensor, float]:
    """A (shape) bool keep mask, each element kept with probability 1 - round(p * 65536) / 65536,
    and the scale 1 / that probability; drawn from the default generator (seeded runs repeat)."""
    n = 1
    for s in shape:
        n *= s
    words = torch.empty((n + 3) // 4, dtype=torch.int64, device=device).random_(-(1 << 63), None)
    dropped = round(p * _LEVELS)
    # the 16-bit lanes are uniform on [-32768, 32767]: keep the top 65536 - dropped values
    keep = words.view(torch.int16)[:n].view(shape) >= dropped - _LEVELS // 2
    return keep, _LEVELS / (_LEVELS - dropped)


class FastDropout(nn.Module):
    """Inverted dropout (``nn.Dropout``) with masks from ``dropout_mask``."""

    def __init__(self, p: float = 0.5):
        super().__init__()
        if not 0.0 <= p < 1.0:
            raise ValueError(f"dropout probability {p} is outside [0, 1)")
        self.p = p

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training or self.p == 0.0:
            return x
        keep, scale = dropout_mask(x.shape, self.p, x.device)
        return x * (keep.to(x.dtype) * scale)

    def extra_repr(self) -> str:
        return f"p={self.p}"


def attend(mha: nn.MultiheadAttention, query: torch.Tensor, memory: torch.Tensor,
           key_padding_mask: torch.Tensor | None, dropout: FastDropout) -> torch.Tensor:
    """Multi-head attention of `query` (B, Q, D) over `memory` (B, S, D) with `mha`'s weights;
    `key_padding_mask` (B, S) bool, True where a key is padding. The attention probabilities
    get `dropout` in training (then the product is written out; SDPA's kernel otherwise)."""
    B, Q, D = query.shape
    S, H = memory.shape[1], mha.num_heads
    w_q, w_kv = mha.in_proj_weight[:D], mha.in_proj_weight[D:]
    b_q, b_kv = mha.in_proj_bias[:D], mha.in_proj_bias[D:]
    q = F.linear(query, w_q, b_q).view(B, Q, H, D // H).transpose(1, 2)  # (B, H, Q, d)
    kv = F.linear(memory, w_kv, b_kv).view(B, S, 2, H, D // H).permute(2, 0, 3, 1, 4)  # (2, B, H, S, d)
    k, v = kv[0], kv[1]
    bias = None
    if key_padding_mask is not None:
        bias = torch.zeros(B, 1, 1, S, dtype=q.dtype, device=q.device).masked_fill_(key_padding_mask[:, None, None], -torch.inf)
    if dropout.training and dropout.p > 0.0:
        scores = torch.matmul(q, k.transpose(-1, -2)) * (D // H) ** -0.5
        if bias is not None:
            scores = scores + bias
        out = torch.matmul(dropout(scores.softmax(-1)), v)
    else:
        out = F.scaled_dot_product_attention(q, k, v, attn_mask=bias)
    return mha.out_proj(out.transpose(1, 2).reshape(B, Q, D))


class EncoderLayer(nn.Module):
    """x + SA(LN1 x), then + FF(LN2 x); FF = linear2(dropout(relu(linear1)))."""

    def __init__(self, dim: int, heads: int, hidden: int, dropout: float):
        super().__init__()
        self.self_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.linear1, self.linear2 = nn.Linear(dim, hidden), nn.Linear(hidden, dim)
        self.norm1, self.norm2 = nn.LayerNorm(dim), nn.LayerNorm(dim)
        self.attn_dropout = FastDropout(dropout)
        self.dropout, self.dropout1, self.dropout2 = FastDropout(dropout), FastDropout(dropout), FastDropout(dropout)

    def forward(self, x: torch.Tensor, padding: torch.Tensor | None = None) -> torch.Tensor:
        h = self.norm1(x)
        x = x + self.dropout1(attend(self.self_attn, h, h, padding, self.attn_dropout))
        return x + self.dropout2(self.linear2(self.dropout(F.relu(self.linear1(self.norm2(x))))))


class DecoderLayer(nn.Module):
    """x + SA(LN1 x), + CA(LN2 x, memory), + FF(LN3 x)."""

    def __init__(self, dim: int, heads: int, hidden: int, dropout: float):
        super().__init__()
        self.self_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.multihead_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.linear1, self.linear2 = nn.Linear(dim, hidden), nn.Linear(hidden, dim)
        self.norm1, self.norm2, self.norm3 = nn.LayerNorm(dim), nn.LayerNorm(dim), nn.LayerNorm(dim)
        self.attn_dropout = FastDropout(dropout)
        self.dropout = FastDropout(dropout)
        self.dropout1, self.dropout2, self.dropout3 = FastDropout(dropout), FastDropout(dropout), FastDropout(dropout)

    def forward(self, x: torch.Tensor, memory: torch.Tensor, memory_padding: torch.Tensor | None = None) -> torch.Tensor:
        h = self.norm1(x)
        x = x + self.dropout1(attend(self.self_attn, h, h, None, self.attn_dropout))
        x = x + self.dropout2(attend(self.multihead_attn, self.norm2(x), memory, memory_padding, self.attn_dropout))
        return x + self.dropout3(self.linear2(self.dropout(F.relu(self.linear1(self.norm3(x))))))


class Encoder(nn.Module):
    """A stack of ``EncoderLayer``s (``nn.TransformerEncoder`` without a final norm)."""

    def __init__(self, dim: int, heads: int, hidden: int, dropout: float, n_layers: int):
        super().__init__()
        self.layers = nn.ModuleList(EncoderLayer(dim, heads, hidden, dropout) for _ in range(n_layers))

    def forward(self, x: torch.Tensor, padding: torch.Tensor | None = None) -> torch.Tensor:
        for layer in self.layers:
            x = layer(x, padding)
        return x


class Decoder(nn.Module):
    """A stack of ``DecoderLayer``s (``nn.TransformerDecoder`` without a final norm)."""

    def __init__(self, dim: int, heads: int, hidden: int, dropout: float, n_layers: int):
        super().__init__()
        self.layers = nn.ModuleList(DecoderLayer(dim, heads, hidden, dropout) for _ in range(n_layers))

    def forward(self, x: torch.Tensor, memory: torch.Tensor, memory_padding: torch.Tensor | None = None) -> torch.Tensor:
        for layer in self.layers:
            x = layer(x, memory, memory_padding)
        return x
