"""Heuristic trajectory from a final pose (the paper's baseline for pose-only models).

From the predicted final pose, the part is moved outward from the centre of
mass of the predicted final assembly (no rotation) by half the diagonal of its
predicted (world axis-aligned) bounding box; that path reversed is the
assembly motion, sampled at T poses with linear spacing:

    c   = mean of all parts' posed points (the assembly's centre of mass,
          uniform point density)
    u_i = (c_i - c) / |c_i - c|,  c_i the mean of part i's posed points
          (+z when c_i = c)
    d_i = |bbox_max - bbox_min| / 2 of part i's posed points
    t_i^k = t_i + (1 - k / (T - 1)) d_i u_i,   q_i^k = q_i,   k = 0..T-1

The base part (step 0) is stationary, as in the dataset's trajectories.
"""

from __future__ import annotations

import numpy as np

from ..geometry.transforms import apply_pose

UP = np.array([0.0, 0.0, 1.0])


def heuristic_trajectories(final_poses: np.ndarray, points: list[np.ndarray] | np.ndarray, n_times: int,
                           stationary: np.ndarray | None = None) -> np.ndarray:
    """(N, 7) final poses + per-part canonical points -> (N, T, 7) trajectories.

    `stationary` (N,) bool marks parts that do not move (default: part 0, the base).
    Units follow the inputs (metres in, metres out).
    """
    final_poses = np.asarray(final_poses, dtype=float)
    n = len(final_poses)
    if stationary is None:
        stationary = np.zeros(n, bool)
        stationary[0] = True
    posed = [apply_pose(final_poses[i], points[i]) for i in range(n)]
    centre = np.concatenate(posed).mean(axis=0)
    out = np.repeat(final_poses[:, None], n_times, axis=1)
    remaining = 1.0 - np.arange(n_times) / max(n_times - 1, 1)  # 1 at k = 0, 0 at k = T-1
    for i in range(n):
        if stationary[i]:
            continue
        offset = posed[i].mean(axis=0) - centre
        norm = np.linalg.norm(offset)
        direction = offset / norm if norm > 1e-9 else UP
        half_diagonal = 0.5 * np.linalg.norm(posed[i].max(axis=0) - posed[i].min(axis=0))
        out[i, :, 4:] = final_poses[i, 4:] + remaining[:, None] * half_diagonal * direction
    return out
