"""Chamfer distance, as Manual-PA computes it (pytorch3d defaults).

    CD(X, Y) = mean_{x in X} min_{y in Y} |x - y|^2 + mean_{y in Y} min_{x in X} |y - x|^2

squared Euclidean distances, a mean over each cloud, the two directions summed.
Nearest neighbours come from scipy's cKDTree.

A pose is missing when it has a non-finite value or a quaternion too short to
normalise (norm below ``MIN_QUAT_NORM``, the simulator's zero-quaternion test):
it has no rotation, so it is scored like a NaN pose (see `missing_poses`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..geometry.transforms import quat_to_matrix

MIN_QUAT_NORM = 1e-6


def missing_poses(poses: np.ndarray) -> np.ndarray:
    """(...,) bool: which of the (..., 7) poses are unusable (non-finite, or a zero quaternion)."""
    poses = np.asarray(poses, float)
    with np.errstate(invalid="ignore", over="ignore"):
        return ~np.isfinite(poses).all(axis=-1) | ~(np.linalg.norm(poses[..., :4], axis=-1) >= MIN_QUAT_NORM)


def as_missing(poses: np.ndarray) -> np.ndarray:
    """A copy of `poses` with every missing pose (`missing_poses`) set to NaN."""
    out = np.array(poses, float, copy=True)
    out[missing_poses(out)] = np.nan
    return out


def chamfer_distance(x: np.ndarray, y: np.ndarray) -> float:
    """CD(X, Y) of two (n, 3) and (m, 3) clouds; NaN anywhere gives +inf (a failed part)."""
    x = np.asarray(x, float).reshape(-1, 3)
    y = np.asarray(y, float).reshape(-1, 3)
    if len(x) == 0 or len(y) == 0:
        raise ValueError("chamfer distance of an empty point cloud")
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        return float("inf")
    d_xy, _ = cKDTree(y).query(x)
    d_yx, _ = cKDTree(x).query(y)
    return float(np.mean(d_xy**2) + np.mean(d_yx**2))


def relative_pose_chamfer(points: np.ndarray, poses_a: np.ndarray, poses_b: np.ndarray, tree: cKDTree | None = None) -> np.ndarray:
    """CD(place(P, a_k), place(P, b_k)) for one part's cloud P under many pose pairs.

    points (P, 3); poses_a, poses_b (K, 7) -> (K,). Chamfer is unchanged by a
    rigid motion applied to both clouds, so with A = b^-1 a,
    CD = mean_p d(A p, P)^2 + mean_p d(A^-1 p, P)^2, and one k-d tree of P
    serves every pose pair. A missing pose (NaN, inf, zero quaternion) gives +inf.
    """
    points = np.asarray(points, float)
    poses_a = np.atleast_2d(np.asarray(poses_a, float))
    poses_b = np.atleast_2d(np.asarray(poses_b, float))
    tree = cKDTree(points) if tree is None else tree
    out = np.full(len(poses_a), np.inf)
    ok = ~missing_poses(poses_a) & ~missing_poses(poses_b)
    if not ok.any():
        return out
    Ra = quat_to_matrix(poses_a[ok, :4])
    Rb = quat_to_matrix(poses_b[ok, :4])
    ta, tb = poses_a[ok, 4:], poses_b[ok, 4:]
    # A p = Rb^T (Ra p + ta - tb);  A^-1 p = Ra^T (Rb p + tb - ta)
    M = np.matmul(Rb.transpose(0, 2, 1), Ra)  # (K, 3, 3) relative rotations
    fwd = points @ M.transpose(0, 2, 1) + np.matmul(Rb.transpose(0, 2, 1), (ta - tb)[..., None]).transpose(0, 2, 1)
    bwd = points @ M + np.matmul(Ra.transpose(0, 2, 1), (tb - ta)[..., None]).transpose(0, 2, 1)
    d_f, _ = tree.query(fwd.reshape(-1, 3))
    d_b, _ = tree.query(bwd.reshape(-1, 3))
    n = len(points)
    out[ok] = (d_f**2).reshape(-1, n).mean(axis=1) + (d_b**2).reshape(-1, n).mean(axis=1)
    return out
