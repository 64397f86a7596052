"""Motion categories of an assembly step, from its trajectory.

For a path of T displacements (assembly order, D[T-1] the assembled pose), with
ℓ the part's length (longest side of its bounding box) and c its centre:

- translation  τ = Σ |c_{k+1} - c_k|        (centre path length)
- rotation     θ = Σ angle(R_{k+1} R_k^T)   (total turning, so a twist counts even if undone)
- engaged length e: the part of τ travelled while the part still overlapped the
  parts already assembled (the planner knows it: travel before its convex hull
  left theirs); without it, e = τ (the planner's paths start only a small exit
  margin beyond the freeing point).

Category:
- ``stationary``     τ < stationary_rel ℓ and θ < stationary_rel rad   (the base)
- ``insert+rotate``  e >= insertion_part_rel ℓ and θ >= rotation_deg
- ``insertion``      e >= insertion_part_rel ℓ                          (a long push into a hole or slot)
- ``rotational``     θ >= rotation_deg                                  (a twist, bayonet, screw)
- ``translational``  anything else                                      (a short straight or L move)

Defaults: stationary_rel 1e-4, rotation_deg 30 (a twist worth a manual's
arrow), insertion_part_rel 0.5 (it slides in at least half its own length).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .config import CategoryConfig

CATEGORIES = ("stationary", "translational", "rotational", "insertion", "insert+rotate")


def path_motion(path: np.ndarray, centre: np.ndarray | None = None) -> tuple[float, float]:
    """(centre path length, total rotation angle in radians) of a (T, 4, 4) path."""
    P = np.asarray(path, float)
    c = np.zeros(3) if centre is None else np.asarray(centre, float)
    centres = P[:, :3, :3] @ c + P[:, :3, 3]
    tau = float(np.sum(np.linalg.norm(np.diff(centres, axis=0), axis=1)))
    rots = Rotation.from_matrix(P[:, :3, :3])
    theta = float(np.sum((rots[1:] * rots[:-1].inv()).magnitude())) if len(P) > 1 else 0.0
    return tau, theta


def categorize(path: np.ndarray, part_extent, config: CategoryConfig | None = None,
               centre: np.ndarray | None = None, engaged_length: float | None = None) -> str:
    cfg = config or CategoryConfig()
    length = float(np.max(part_extent))
    if length <= 0:
        raise ValueError(f"categorize: part_extent must be positive, got {part_extent}")
    tau, theta = path_motion(path, centre)
    if tau < cfg.stationary_rel * length and theta < cfg.stationary_rel:
        return "stationary"
    engaged = tau if engaged_length is None else float(engaged_length)
    inserted = engaged >= cfg.insertion_part_rel * length
    rotated = theta >= np.deg2rad(cfg.rotation_deg)
    if inserted and rotated:
        return "insert+rotate"
    if inserted:
        return "insertion"
    if rotated:
        return "rotational"
    return "translational"
