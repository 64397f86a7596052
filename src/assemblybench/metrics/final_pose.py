"""Final-pose metrics: SCD, per-part chamfer with identical-part matching, PA, SR.

All inputs are in normalised units (see ``units``); points (N, P, 3) canonical,
poses (N, 7). A NaN pose marks a part with no prediction (or a failed rollout);
a pose with inf or a zero quaternion counts as missing too (``chamfer.missing_poses``).

- SCD = CD(union_i place(P_i, pred_i), union_i place(P_i, gt_i)): chamfer of the
  whole assembled shape; parts without a prediction are absent from the
  predicted shape (so they raise SCD); NaN if no part has a pose.
- Part chamfer: cd_i = CD(place(P_i, pred_i), place(P_j, gt_j)) where j is the
  part i is matched to. Parts of one group (identical parts) are matched by
  the Hungarian method on the pairwise chamfer clamped at 1 (Manual-PA); a
  singleton is matched to itself. A missing part has cd_i = +inf.
- PA of an assembly = mean_i [cd_i <= threshold] (threshold 0.01, inclusive as
  in Manual-PA); SR = 1 if every part is correct else 0. Both are averaged over
  assemblies by the caller (per-shape mean, then mean).
- Seat distance (``seat_distances``): the largest distance between the part's
  points placed at a pose and at its matched true final pose, both ways (the
  symmetric Hausdorff distance of the two placed point sets); +inf for a
  missing pose. A chamfer averages squared distances, so a plug resting on
  its socket's rim, a few percent of the assembly's size short, still counts
  as correct in PA; the largest distance does not forgive that. Nearest points
  rather than corresponding ones, so that a round plug turned about its own
  axis (the same surface in the same place) is not called unseated.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from .chamfer import as_missing, chamfer_distance, missing_poses, relative_pose_chamfer
from .units import place


def shape_chamfer(points: np.ndarray, pred_poses: np.ndarray, gt_poses: np.ndarray) -> float:
    """SCD of one assembly (module docstring)."""
    pred_poses = as_missing(pred_poses)
    have = np.isfinite(pred_poses).all(axis=1)
    if not have.any():
        return float("nan")
    pred = place(points[have], pred_poses[have]).reshape(-1, 3)
    gt = place(points, gt_poses).reshape(-1, 3)
    return chamfer_distance(pred, gt)


def match_identical_parts(points: np.ndarray, pred_poses: np.ndarray, gt_poses: np.ndarray, group_ids: np.ndarray, clamp: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Per-part chamfer after matching identical parts.

    Returns (cd (N,), partner (N,)): partner[i] is the true part whose final
    pose part i's prediction is compared with. Within each group, cost[i, j] =
    min(CD(place(P_i, pred_i), place(P_j, gt_j)), clamp), solved with
    scipy's linear_sum_assignment; cd_i is the unclamped chamfer of the pair.
    """
    n = len(points)
    pred_poses = as_missing(pred_poses)
    group_ids = np.asarray(group_ids)
    cd = np.full(n, np.inf)
    partner = np.arange(n)
    for g in np.unique(group_ids):
        members = np.flatnonzero(group_ids == g)
        if len(members) == 1:
            i = members[0]
            cd[i] = relative_pose_chamfer(points[i], pred_poses[i][None], gt_poses[i][None])[0]
            continue
        pred_world = place(points[members], pred_poses[members])
        gt_world = place(points[members], gt_poses[members])
        cost = np.array([[chamfer_distance(p, q) for q in gt_world] for p in pred_world])
        rows, cols = linear_sum_assignment(np.minimum(cost, clamp))
        partner[members[rows]] = members[cols]
        cd[members[rows]] = cost[rows, cols]
    return cd, partner


def part_accuracy(cd: np.ndarray, threshold: float = 0.01) -> float:
    """PA of one assembly: share of parts with cd <= threshold."""
    return float(np.mean(np.asarray(cd) <= threshold))


def success(cd: np.ndarray, threshold: float = 0.01) -> float:
    """SR of one assembly: 1.0 if every part has cd <= threshold, else 0.0."""
    return float(np.all(np.asarray(cd) <= threshold))


def seat_distances(points: np.ndarray, poses: np.ndarray, gt_poses: np.ndarray, partner: np.ndarray | None = None) -> np.ndarray:
    """(N,) seat distance of each part (module docstring): part i at `poses[i]` against
    its points at ``gt_poses[partner[i]]`` (partner defaults to itself); +inf where
    ``poses[i]`` is missing."""
    n = len(points)
    partner = np.arange(n) if partner is None else np.asarray(partner)
    out = np.full(n, np.inf)
    missing = missing_poses(poses)
    for i in np.flatnonzero(~missing):
        x = place(points[i][None], np.asarray(poses[i], float)[None])[0]
        y = place(points[partner[i]][None], np.asarray(gt_poses[partner[i]], float)[None])[0]
        out[i] = max(float(cKDTree(y).query(x)[0].max()), float(cKDTree(x).query(y)[0].max()))
    return out
