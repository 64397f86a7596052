"""How far and from where a predicted trajectory brings its part in, against the true approach.

A part's approach is the translation from its last (final) pose back to its first, a = t^1 - t^T
(normalised units), for the prediction a^ and the truth a (of the matched part).
Per moving part, the true length |a| and two numbers:

    reach  = (a^ . a) / |a|^2    the share of the true approach the prediction
                                 covers along the true direction (1: as far out
                                 as the truth, 0: starts at its final position)
    cosine = (a^ . a) / (|a^| |a|)

A start is clear of the parts already placed only a few per cent of the assembly's
size beyond where the truth starts (``start_clearance``), so a prediction in the
right direction that stops short starts inside them: reach below 1 is how an
accurate direction still gives an intersecting start. NaN where the true part does
not move (the base) or a pose is missing.
"""

from __future__ import annotations

import numpy as np

from .chamfer import as_missing

# a true approach shorter than this (normalised units) is a part that does not move
STATIONARY = 1e-6


def approach_agreement(trajectory: np.ndarray, gt_trajectory: np.ndarray,
                       partner: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(reach, cosine, true length), each (N,), of predicted (N, T, 7) against true (N, T, 7)
    trajectories; ``partner[i]`` is the true part that part i is matched to (identity by default)."""
    trajectory = as_missing(trajectory)
    partner = np.arange(len(trajectory)) if partner is None else np.asarray(partner)
    predicted = trajectory[:, 0, 4:] - trajectory[:, -1, 4:]
    true = gt_trajectory[partner][:, 0, 4:] - gt_trajectory[partner][:, -1, 4:]
    length = np.linalg.norm(true, axis=-1)
    moving = length > STATIONARY
    dot = np.einsum("ij,ij->i", predicted, true)
    with np.errstate(invalid="ignore", divide="ignore"):
        reach = np.where(moving, dot / length**2, np.nan)
        cosine = np.where(moving, dot / (np.linalg.norm(predicted, axis=-1) * length), np.nan)
    return reach, cosine, length
