"""Step diagrams as encoder inputs: difference images of consecutive steps.

Diagram j shows the object after part j is added, so the difference image
D_j = |I_j - I_prev| highlights the newly added part. For step 0, I_prev is a
blank white page (all ones), so D_0 is the base part's line art on black.
When some diagrams are masked out (the multiple-parts-per-step study), a masked
step gets no image, and the next visible step is differenced against the last
visible diagram, so it shows every part added since then.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image


def load_diagram(path: str | Path, size: int) -> np.ndarray:
    """(size, size, 3) float32 RGB in [0, 1]; resized (bilinear) if the PNG is another size."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: step diagram missing; rebuild the manuals stage")
    img = Image.open(path).convert("RGB")
    if img.size != (size, size):
        img = img.resize((size, size), Image.BILINEAR)
    return np.asarray(img, dtype=np.float32) / 255.0


def difference_images(diagrams: np.ndarray, visible: np.ndarray | None = None) -> np.ndarray:
    """(N, H, W, 3) diagrams -> (N, H, W, 3) |I_j - I_prev|, I_prev the last visible one before j.

    `visible` (N,) bool; a masked step's difference image is all zeros (it is
    replaced by a mask token downstream). Step 0 is differenced against white.
    """
    diagrams = np.asarray(diagrams, dtype=np.float32)
    n = len(diagrams)
    visible = np.ones(n, bool) if visible is None else np.asarray(visible, bool)
    out = np.zeros_like(diagrams)
    prev = np.ones_like(diagrams[0])  # blank white page
    for j in range(n):
        if visible[j]:
            out[j] = np.abs(diagrams[j] - prev)
            prev = diagrams[j]
    return out


def choose_masked_steps(n_steps: int, max_masked: int, rng: np.random.Generator) -> np.ndarray:
    """(N,) bool visibility: 1..max_masked random steps among 1..N-1 hidden (never the base step)."""
    visible = np.ones(n_steps, bool)
    candidates = np.arange(1, n_steps)
    if max_masked <= 0 or len(candidates) == 0:
        return visible
    count = min(int(rng.integers(1, max_masked + 1)), len(candidates))
    visible[rng.choice(candidates, size=count, replace=False)] = False
    return visible
