"""Deterministic train/val/test splits by assembly."""

from __future__ import annotations

import numpy as np


def assign_splits(assembly_ids: list[str], fractions: dict[str, float], seed: int) -> dict[str, str]:
    """Map each assembly id to a split name.

    The ids are sorted, shuffled with `seed` and cut by the fractions (which
    must sum to 1), so the result depends only on the set of ids and the seed
    and no assembly is in two splits. With at least as many assemblies as
    splits, every split gets at least one.
    """
    names = list(fractions)
    weights = np.asarray([fractions[n] for n in names], float)
    if np.any(weights < 0) or not np.isclose(weights.sum(), 1.0):
        raise ValueError(f"split fractions must be >= 0 and sum to 1, got {fractions}")
    ids = sorted(assembly_ids)
    order = np.random.default_rng(seed).permutation(len(ids))
    counts = np.floor(weights * len(ids)).astype(int)
    # hand the remainder to the largest fractional parts, then make sure no split is empty
    for i in np.argsort(-(weights * len(ids) - counts))[: len(ids) - counts.sum()]:
        counts[i] += 1
    if len(ids) >= len(names):
        for i in np.flatnonzero((counts == 0) & (weights > 0)):
            donor = int(np.argmax(counts))
            counts[donor] -= 1
            counts[i] += 1
    out, start = {}, 0
    for name, count in zip(names, counts):
        for idx in order[start : start + count]:
            out[ids[idx]] = name
        start += count
    return out
