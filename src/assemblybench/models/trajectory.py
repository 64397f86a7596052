"""AssemblyDyno's trajectory model (and, with T = 1 and no text, the ManualPA pose model).

1. part features f^P (PointNet) + Pi PE: each part gets the position encoding
   of the step the permutation Pi assigns it;
2. a self-attention transformer over the parts;
3. a cross-attention decoder over the temporal axis: T queries per part
   (part feature + PE(k)) attend to position-encoded instruction features
   (the part's own step's K tokens + one pooled token per step, each + PE(step),
   the patch tokens also + a 2-D encoding of their place in the diagram, as a
   ViT's patch tokens carry it);
4. a pose head (Manual-PA): Linear(D, 256) + ReLU, translation = Linear(256, 3),
   quaternion = Linear(256, 4) + (1, 0, 0, 0), normalised.

Output (B, N, T, 7) poses (qw, qx, qy, qz, tx, ty, tz) in normalised units.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .encoding import InstructionEncoder, patch_encoding, sinusoidal_encoding
from .pointnet import PointNet
from .transformer import Decoder, Encoder


class PoseHead(nn.Module):
    def __init__(self, dim: int, hidden: int = 256):
        super().__init__()
        self.hidden = nn.Sequential(nn.Linear(dim, hidden), nn.ReLU(inplace=True))
        self.translation = nn.Linear(hidden, 3)
        self.rotation = nn.Linear(hidden, 4)
        self.register_buffer("identity", torch.tensor([1.0, 0.0, 0.0, 0.0]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.hidden(x)
        # the normalisation and the output in float32, also under autocast
        q = F.normalize(self.rotation(h).float() + self.identity, dim=-1)
        return torch.cat([q, self.translation(h).float()], dim=-1)


class TrajectoryModel(nn.Module):
    def __init__(self, image_dim: int, text_dim: int, dim: int, heads: int, part_layers: int, time_layers: int,
                 n_times: int, use_image: bool, use_text: bool, pointnet_channels: tuple[int, ...],
                 dropout: float = 0.0, max_steps: int = 256):
        super().__init__()
        self.n_times = n_times
        self.points = PointNet(dim, pointnet_channels)
        self.instructions = InstructionEncoder(image_dim, text_dim, dim, use_image, use_text)
        self.register_buffer("step_pe", sinusoidal_encoding(max_steps, dim))
        self.register_buffer("time_pe", sinusoidal_encoding(n_times, dim))
        self.parts = Encoder(dim, heads, 2 * dim, dropout, part_layers)
        self.time = Decoder(dim, heads, 2 * dim, dropout, time_layers)
        self.head = PoseHead(dim)

    def forward(self, batch: dict, step_of_part: torch.Tensor | None = None) -> torch.Tensor:
        """batch: points (B, N, P, 3), mask (B, N), image/text/visible in step order;
        step_of_part (B, N) long (the permutation Pi), or None for the true order (part i at
        step i, as samples are stored: no gather) -> (B, N, T, 7)."""
        mask = batch["mask"]
        B, N = mask.shape
        if N > self.step_pe.shape[0]:
            raise ValueError(f"{N} parts exceed the model's max_steps = {self.step_pe.shape[0]}")
        if step_of_part is None:
            part_pe = self.step_pe[:N]
        else:
            step_of_part = step_of_part.clamp(0, N - 1)
            part_pe = self.step_pe[step_of_part]
        x = self.points(batch["points"], mask) + part_pe
        x = self.parts(x, ~mask)

        instr = self.instructions(batch["image"], batch["text"], batch["visible"])  # (B, N steps, K, D)
        K, D = instr.shape[2], instr.shape[3]
        # where in the diagram (patch position) and which step each token belongs to
        instr = instr + self.step_pe[:N][None, :, None] + patch_encoding(K, D).to(instr)[None, None]
        own = instr if step_of_part is None else torch.gather(instr, 1, step_of_part[:, :, None, None].expand(B, N, K, D))
        pooled = instr.mean(dim=2)  # (B, N steps, D)
        memory = torch.cat([own, pooled[:, None].expand(B, N, N, D)], dim=2)
        memory_pad = torch.cat([torch.zeros(B, N, K, dtype=torch.bool, device=mask.device),
                                (~mask)[:, None].expand(B, N, N)], dim=2)
        # padded parts need no poses: decode only the real ones
        memory, memory_pad = memory[mask], memory_pad[mask]

        queries = x[mask][:, None] + self.time_pe[None]  # (M, T, D)
        h = self.time(queries, memory, memory_pad)
        poses = self.head(h)
        out = poses.new_zeros(B, N, self.n_times, 7)
        out[..., 0] = 1.0  # identity poses in the padding
        out[mask] = poses
        return out
