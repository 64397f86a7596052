"""Normalised units: every metric is computed after this change of units.

The paper computes chamfer distances on a dataset normalised to unit size, and
its 0.01 threshold for a correct part assumes that size. Our tables are in
metres, so before any metric each assembly's coordinates are mapped by

    x' = scale * (x - c)

where ``scale`` is the assembly's ``assemblies.scale`` (1 / longest side of the
ground-truth assembled bounding box) and ``c`` is the centre of the bounding box
of the ground-truth assembled points. For a part with canonical points p and a
pose (R, t), ``scale * (R p + t - c) = R (scale * p) + scale * (t - c)``: the
canonical points are scaled and the translations shifted and scaled, rotations
are unchanged. The metrics are therefore the same whether an assembly is stored
in metres or in millimetres (with the matching scale).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.transforms import quat_to_matrix


def place(points: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Move canonical points by poses.

    points (N, P, 3) and poses (N, 7) -> (N, P, 3); poses (N, T, 7) -> (N, T, P, 3).
    world = R(q) p + t for each part (and time step).
    """
    points = np.asarray(points, float)
    poses = np.asarray(poses, float)
    R = quat_to_matrix(poses[..., :4])
    if poses.ndim == 2:
        return np.einsum("nij,npj->npi", R, points) + poses[:, None, 4:]
    return np.einsum("ntij,npj->ntpi", R, points) + poses[:, :, None, 4:]


@dataclass
class Normalised:
    """Canonical points and trajectories of one assembly, in normalised units."""

    points: np.ndarray  # (N, P, 3)
    trajectories: list[np.ndarray]  # each (N, T, 7) (or (N, 7)), same order as given


def normalise(points: np.ndarray, gt_trajectory: np.ndarray, scale: float, *others: np.ndarray) -> Normalised:
    """Change one assembly to normalised units (see the module docstring).

    `gt_trajectory` is (N, T, 7); its last time step is the assembled pose that
    defines the centre c. `others` are further pose arrays ((N, T, 7) or
    (N, 7)) of the same parts (predicted, executed); NaN poses stay NaN.
    Returns the scaled points and [gt, *others] with translations
    ``scale * (t - c)``.
    """
    if not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"assembly scale must be a positive number, got {scale}")
    points = np.asarray(points, float)
    gt_trajectory = np.asarray(gt_trajectory, float)
    assembled = place(points, gt_trajectory[:, -1]).reshape(-1, 3)
    centre = 0.5 * (assembled.min(axis=0) + assembled.max(axis=0))
    out = []
    for poses in (gt_trajectory, *others):
        poses = np.array(poses, float, copy=True)
        poses[..., 4:] = scale * (poses[..., 4:] - centre)
        out.append(poses)
    return Normalised(points=scale * points, trajectories=out)
