"""The one place a configured device name ("auto", "cpu", "cuda", "cuda:<i>") becomes a device.

Training and feature encoding ask torch; the simulator asks warp, which may see a
GPU that torch's CPU build does not. Both import lazily: this module sits where
the workflow parses.
"""

from __future__ import annotations


def resolve_device(name: str, *, via: str = "torch", key: str = "train.device") -> str:
    """``auto`` -> ``cuda`` when `via` ("torch" or "warp") sees a CUDA device, else ``cpu``.

    Through torch an explicit CUDA device without CUDA is an error naming config key `key`;
    through warp any name other than auto is passed on as given.
    """
    if via == "warp":
        if name != "auto":
            return name
        import warp as wp

        return "cuda" if wp.get_cuda_device_count() > 0 else "cpu"
    if via != "torch":
        raise ValueError(f"resolve_device: via={via!r}; use torch or warp")
    import torch

    if name == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise RuntimeError(f"{key} = {name} but CUDA is not available; use auto or cpu")
    return name


def torch_device(name: str, key: str = "train.device"):
    """``resolve_device`` through torch, as a ``torch.device``."""
    import torch

    return torch.device(resolve_device(name, key=key))
