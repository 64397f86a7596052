"""A split padded once; a training batch is an index into it.

``data.collate`` pads a list of samples to the largest N of the list. Training
pads the same samples batch after batch, epoch after epoch; here the split is
padded once, by collate itself, to the split's largest N, and a batch is the
rows of its assemblies cut to the batch's largest N: the tensors collate makes
for those samples, with no loop over them. Image tokens are kept at the
samples' precision (float16 features: half the memory; the encoder widens the
shown diagrams it projects).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import torch

if TYPE_CHECKING:
    from .data import Sample


@dataclass
class PaddedSplit:
    tensors: dict[str, torch.Tensor]  # each (S, N_max, ...) as collate pads them, on the training device
    n_parts: torch.Tensor  # (S,) long, on the CPU

    @classmethod
    def of(cls, samples: Sequence[Sample], device: str | torch.device = "cpu", chunk: int = 64) -> "PaddedSplit":
        """Pad `samples` to their largest N, `chunk` samples at a time (bounded memory for float32 images)."""
        from .data import collate  # the dataset readers, only when real samples are padded

        if not samples:
            raise ValueError("no samples to pad")
        widest = max(samples, key=lambda s: s.n_parts)
        image_dtype = samples[0].image.dtype
        parts: dict[str, list[torch.Tensor]] = {}
        for start in range(0, len(samples), chunk):
            # the widest sample goes along, so that collate pads every chunk to the split's N; its row is dropped
            padded = collate(list(samples[start : start + chunk]) + [widest], device)
            for k, v in padded.items():
                parts.setdefault(k, []).append((v.to(image_dtype) if k == "image" else v)[:-1])
        tensors = {k: torch.cat(v) for k, v in parts.items()}
        return cls(tensors, torch.tensor([s.n_parts for s in samples]))

    def __len__(self) -> int:
        return len(self.n_parts)

    def batch(self, rows: Sequence[int] | torch.Tensor) -> dict[str, torch.Tensor]:
        """The padded batch of the assemblies at `rows`, padded to their largest N."""
        rows = torch.as_tensor(rows, dtype=torch.long)
        n = int(self.n_parts[rows].max())
        index = rows.to(next(iter(self.tensors.values())).device)
        return {k: v[:, :n].index_select(0, index) for k, v in self.tensors.items()}
