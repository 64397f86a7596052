"""Trajectory metrics: ACD, FCD and translation error along a trajectory.

Inputs in normalised units (see ``units``): canonical points (N, P, 3),
executed (or predicted) trajectories (N, T, 7), true trajectories (N, T, 7),
and partner (N,): the true part each part is compared with (itself, or the
identical part it was matched to on its final pose, see
``final_pose.match_identical_parts``).

For part i with partner j and time steps k = 0..T-1:

    C_ik  = CD(place(P_i, exec_ik), place(P_j, gt_jk))
    ACD_i = (1 / T) sum_k C_ik          FCD_i = C_i,T-1

A part whose rollout blew up (or has no rollout) has ACD = FCD = +inf, so it
sits above every finite value in the quartiles. The paper reports the 25/50/75 %
quartiles of ACD and FCD over all parts of all assemblies (x 1e3).

Translation error: e_ik = |t(exec_ik) - t(gt_jk)|, the distance between the
parts' canonical origins (centres of mass), in normalised units.
"""

from __future__ import annotations

import numpy as np

from .chamfer import as_missing, chamfer_distance, relative_pose_chamfer
from .units import place


def trajectory_chamfers(points: np.ndarray, trajectory: np.ndarray, gt_trajectory: np.ndarray, partner: np.ndarray | None = None, failed: np.ndarray | None = None) -> np.ndarray:
    """C (N, T): chamfer of each part against its partner at every time step.

    `failed` (N,) bool marks parts whose rollout is unusable (blown up,
    missing): their row is +inf. Missing poses (NaN, inf, zero quaternion) also give +inf.
    """
    trajectory = as_missing(trajectory)
    n, T = trajectory.shape[:2]
    if gt_trajectory.shape[:2] != (n, T):
        raise ValueError(f"trajectory shapes differ: {trajectory.shape} vs true {gt_trajectory.shape}")
    partner = np.arange(n) if partner is None else np.asarray(partner)
    failed = np.zeros(n, bool) if failed is None else np.asarray(failed, bool)
    out = np.full((n, T), np.inf)
    for i in range(n):
        if failed[i]:
            continue
        j = partner[i]
        if j == i:
            out[i] = relative_pose_chamfer(points[i], trajectory[i], gt_trajectory[i])
        else:  # identical parts may differ slightly in their sampled points
            a = place(points[i][None], trajectory[i][None])[0]
            b = place(points[j][None], gt_trajectory[j][None])[0]
            out[i] = [chamfer_distance(a[k], b[k]) for k in range(T)]
    return out


def average_chamfer(C: np.ndarray) -> np.ndarray:
    """ACD_i = mean over time steps of C_ik; (N, T) -> (N,)."""
    return np.mean(C, axis=1)


def final_chamfer(C: np.ndarray) -> np.ndarray:
    """FCD_i = C_i,T-1; (N, T) -> (N,)."""
    return C[:, -1]


def translation_errors(trajectory: np.ndarray, gt_trajectory: np.ndarray, partner: np.ndarray | None = None) -> np.ndarray:
    """e (N, T) = |t_ik - t_(partner i)k|; NaN where a pose is missing (a zero quaternion too)."""
    trajectory = as_missing(trajectory)
    partner = np.arange(len(trajectory)) if partner is None else np.asarray(partner)
    return np.linalg.norm(trajectory[..., 4:] - gt_trajectory[partner][..., 4:], axis=-1)
