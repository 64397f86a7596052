"""Principal components of the cached image tokens, fit on the training split.

The frozen encoder's tokens are wide (1280 channels for MobileNetV2) and the models'
first layer maps them to 64; projecting every token of the training split's shown
diagrams onto their leading principal components first keeps most of their variance
(the features stage logs how much) at a fraction of that layer's cost, and the layer
after the projection learns as before. The basis depends only on training diagrams,
never on validation or test ones.

``<features>/token_pca.pt`` holds plain tensors: ``mean`` (C,), ``basis`` (C, r) with
orthonormal columns, ``explained`` (r,) the variances along them, ``total_variance``,
``n_tokens`` and ``channels`` = r (0: no projection, the tokens are used as cached).
"""

from __future__ import annotations

from pathlib import Path

import torch

FILE = "token_pca.pt"


class TokenMoments:
    """Running first and second moments (float64) of the shown tokens of a set of assemblies."""

    def __init__(self) -> None:
        self.sum: torch.Tensor | None = None
        self.outer: torch.Tensor | None = None
        self.n = 0

    def add(self, image: torch.Tensor, visible: torch.Tensor) -> None:
        """`image` (N, K, C) tokens of one assembly's steps, `visible` (N,) bool: hidden steps carry no tokens."""
        x = image[visible].reshape(-1, image.shape[-1]).double()
        if self.sum is None:
            C = image.shape[-1]
            self.sum, self.outer = torch.zeros(C, dtype=torch.float64), torch.zeros(C, C, dtype=torch.float64)
        self.sum += x.sum(dim=0)
        self.outer += x.T @ x
        self.n += x.shape[0]

    def fit(self, channels: int) -> dict:
        """The `channels` leading principal components; each basis vector's largest entry is made
        positive, so that the basis does not depend on the eigen-solver's choice of signs."""
        if self.sum is None or self.n < 2:
            raise ValueError("features.pca_channels: the training split has no shown diagram to fit the token "
                             "projection on; set features.pca_channels: 0 or check the manuals stage")
        C = self.sum.shape[0]
        if not 0 < channels <= C:
            raise ValueError(f"features.pca_channels = {channels}: the tokens have {C} channels; choose 1..{C}, "
                             "or 0 for no projection")
        mean = self.sum / self.n
        covariance = (self.outer - self.n * torch.outer(mean, mean)) / (self.n - 1)
        values, vectors = torch.linalg.eigh(covariance)  # ascending
        values, vectors = values.flip(0)[:channels], vectors.flip(1)[:, :channels]
        largest = vectors.abs().argmax(dim=0)
        vectors = vectors * torch.sign(vectors[largest, torch.arange(channels)])
        return {"mean": mean.float(), "basis": vectors.float(), "explained": values.float(),
                "total_variance": float(covariance.diagonal().sum()), "n_tokens": self.n, "channels": channels}


def identity() -> dict:
    """The file's content when the tokens are used as cached."""
    return {"channels": 0}


def save(pca: dict, features_dir: str | Path) -> Path:
    path = Path(features_dir) / FILE
    tmp = path.with_suffix(".pt.tmp")
    torch.save(pca, tmp)
    tmp.replace(path)
    return path


def load(features_dir: str | Path) -> dict | None:
    """The projection of a features folder; None where it uses the tokens as cached (channels 0,
    or a folder written before the projection existed)."""
    path = Path(features_dir) / FILE
    if not path.exists():
        return None
    pca = torch.load(path, map_location="cpu", weights_only=True)
    return pca if int(pca.get("channels", 0)) > 0 else None


def project(pca: dict, image: torch.Tensor, visible: torch.Tensor, source: str | Path = "") -> torch.Tensor:
    """(N, K, C) tokens -> (N, K, r) coordinates along the basis, in the tokens' dtype; hidden
    steps stay zero (they carry no image)."""
    basis = pca["basis"]
    if image.shape[-1] != basis.shape[0]:
        raise ValueError(f"{source}: tokens of {image.shape[-1]} channels, but {FILE} projects {basis.shape[0]}; "
                         "the cache and the projection are of different encoders: rerun the features stage")
    out = (image.float() - pca["mean"]) @ basis
    out[~visible] = 0.0
    return out.to(image.dtype)
