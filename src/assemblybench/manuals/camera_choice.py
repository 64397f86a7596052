"""Choose the manual's camera from per-part visibility (appendix, "Choose Diagram
Camera Views").

For camera c and part p, n_A is the number of pixels of p in the diagram of the
step where p is added and n_F in the diagram of the final step. Then

    s_cp = log(1 + lam n_A) + log(1 + lam n_F)   if n_A > 0, else 0,
    s^_cp = s_cp / max_c s_cp,                   (parts with max_c s_cp = 0 are
                                                  skipped and flagged)
    S_c = sum_p s^_cp,

and the cameras are ranked by decreasing S_c; the manual uses the first one
for all its steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def pixel_counts(step_maps: np.ndarray, n_parts: int) -> tuple[np.ndarray, np.ndarray]:
    """Visibility counts from part-index maps of one camera.

    `step_maps` is (N, H, W): the map after each step j (parts 0..j drawn), -1 on
    background. Returns (n_A, n_F), each (N,): pixels of part p in step p's map
    and in the final map.
    """
    n_A = np.array([np.count_nonzero(step_maps[p] == p) for p in range(n_parts)])
    final = np.bincount(step_maps[-1][step_maps[-1] >= 0].ravel(), minlength=n_parts)[:n_parts]
    return n_A, final


def visibility_scores(n_A: np.ndarray, n_F: np.ndarray, lam: float = 0.05) -> np.ndarray:
    """s_cp for (C, P) pixel counts."""
    n_A = np.asarray(n_A, float)
    n_F = np.asarray(n_F, float)
    s = np.log1p(lam * n_A) + np.log1p(lam * n_F)
    return np.where(n_A > 0, s, 0.0)


@dataclass
class CameraRanking:
    scores: np.ndarray  # (C,) S_c
    ranks: np.ndarray  # (C,) 0 = best
    invisible_parts: np.ndarray  # (P,) bool: max_c s_cp = 0 (skipped in S_c)

    @property
    def best(self) -> int:
        return int(np.argmin(self.ranks))


def rank_cameras(n_A: np.ndarray, n_F: np.ndarray, lam: float = 0.05) -> CameraRanking:
    """Rank cameras from (C, P) pixel counts. Ties keep camera order (stable sort)."""
    s = visibility_scores(n_A, n_F, lam)
    best = s.max(axis=0)
    invisible = best <= 0
    normalised = np.divide(s, best, out=np.zeros_like(s), where=~invisible)
    S = normalised.sum(axis=1)
    order = np.argsort(-S, kind="stable")
    ranks = np.empty(len(S), dtype=int)
    ranks[order] = np.arange(len(S))
    return CameraRanking(scores=S, ranks=ranks, invisible_parts=invisible)
