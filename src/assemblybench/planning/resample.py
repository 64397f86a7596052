"""Resampling a path to T poses, evenly by arc length.

A path is a sequence of 4x4 displacements D (x_world = D x_assembled) in
assembly order: D[0] where the part starts (free), D[-1] the assembled pose
(identity for planner output). With c the part's centre (default the origin)
and r its radius, the arc length of a piece is

    ds_i = |c_{i+1} - c_i| + r * angle(R_{i+1} R_i^T),      c_i = R_i c + t_i,

so a turn counts as the distance its outermost point travels. The T output
poses sit at arc lengths s_k = L k / (T - 1); between the input poses the
centre moves linearly and the rotation by slerp. A path that does not move
gives T copies of its pose.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


def resample_path(displacements: np.ndarray, T: int = 12, centre: np.ndarray | None = None,
                  radius: float = 1.0) -> np.ndarray:
    D = np.asarray(displacements, float)
    if D.ndim != 3 or D.shape[1:] != (4, 4) or len(D) == 0:
        raise ValueError(f"resample_path: expected (n, 4, 4) displacements, got shape {D.shape}")
    if T < 2:
        raise ValueError(f"resample_path: T must be >= 2, got {T}")
    c = np.zeros(3) if centre is None else np.asarray(centre, float)
    R = D[:, :3, :3]
    centres = R @ c + D[:, :3, 3]
    if len(D) == 1:
        return np.repeat(D, T, axis=0)
    rots = Rotation.from_matrix(R)
    angles = (rots[1:] * rots[:-1].inv()).magnitude()
    pieces = np.linalg.norm(np.diff(centres, axis=0), axis=1) + radius * angles
    s = np.concatenate([[0.0], np.cumsum(pieces)])
    if s[-1] <= 0:
        return np.repeat(D[:1], T, axis=0)
    targets = np.minimum(s[-1] * np.arange(T) / (T - 1), s[-1])
    # drop zero-length pieces so that the interpolation knots are strictly increasing
    keep = np.concatenate([[True], pieces > 0])
    s, centres, rots = s[keep], centres[keep], rots[np.nonzero(keep)[0]]
    targets = np.minimum(targets, s[-1])
    out = np.tile(np.eye(4), (T, 1, 1))
    out[:, :3, :3] = Slerp(s, rots)(targets).as_matrix()
    new_centres = np.stack([np.interp(targets, s, centres[:, a]) for a in range(3)], axis=1)
    out[:, :3, 3] = new_centres - out[:, :3, :3] @ c
    out[-1] = D[-1]  # exact end pose (the assembled pose)
    out[0] = D[0]
    return out
