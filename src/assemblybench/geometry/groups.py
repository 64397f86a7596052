"""Groups of identical or near-identical parts (six screws of one size).

Two parts are in one group when their sorted canonical extents and their volumes
agree within a relative tolerance. Identical parts are interchangeable: the
model's matching, the losses and the metrics treat a swap inside a group as
correct.
"""

from __future__ import annotations

import numpy as np


def group_identical(extents: np.ndarray, volumes: np.ndarray, rel_tol: float = 0.02) -> np.ndarray:
    """(N,) group ids, numbered 0.. in order of first appearance.

    `extents` is (N, 3) canonical bounding-box sizes, `volumes` (N,).
    """
    keys = np.sort(np.asarray(extents, float), axis=1)
    volumes = np.abs(np.asarray(volumes, float))
    groups = -np.ones(len(keys), dtype=np.int32)
    next_id = 0
    for i in range(len(keys)):
        if groups[i] >= 0:
            continue
        groups[i] = next_id
        for j in range(i + 1, len(keys)):
            if groups[j] >= 0:
                continue
            size_ok = np.all(np.abs(keys[i] - keys[j]) <= rel_tol * np.maximum(keys[i], keys[j]))
            vol_ok = abs(volumes[i] - volumes[j]) <= rel_tol * max(volumes[i], volumes[j], 1e-30)
            if size_ok and vol_ok:
                groups[j] = next_id
        next_id += 1
    return groups
