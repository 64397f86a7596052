"""Motion categories of an assembly step, from its trajectory.

For a path of T displacements (assembly order, D[T-1] the assembled pose), with
ℓ the part's length (longest side of its bounding box) and c its centre:

- translation  τ = Σ |c_{k+1} - c_k|        (centre path length)
- rotation     θ = Σ angle(R_{k+1} R_k^T)   (total turning, so a twist counts even if undone)
- engaged length e: the part of τ travelled while the part still overlapped the
  parts already assembled (the planner knows it: travel before its convex hull
  left theirs); without it, e = τ (the planner's paths start only a small exit
  margin beyond the freeing point).
- engaged depth d: how deep the part sits in the others along its motion, the
  overlap of its extent and theirs along the direction from its assembled centre
  to where it came free (``sequence.engaged_depth``); without it, d = ℓ.

Category:
- ``stationary``     τ < stationary_rel ℓ and θ < stationary_rel rad   (the base)
- ``insert+rotate``  θ >= rotation_deg and e >= insertion_part_rel ℓ   (a long insertion with a turn)
- ``rotational``     θ >= rotation_deg otherwise                       (a twist, bayonet, screw: the
                     short lift out of its slot after the turn does not make it an insertion)
- ``insertion``      no turn, and e >= insertion_part_rel ℓ (it slides along the others at least half
                     its length: a washer onto a bolt), or d >= MIN_DEPTH_REL ℓ and
                     e >= insertion_part_rel d (it slides out over most of the depth it sits in them)
- ``translational``  anything else                                      (a short straight or L move)

A plug 16 mm deep in its socket is inserted whatever the length of its handle
(the old rule, e >= 0.5 ℓ, called such plugs translational); a part lifted off a
stack (d about 0) or moved away from a neighbour it only touches (e about 0) is not.

Defaults: stationary_rel 1e-4, rotation_deg 30 (a twist worth a manual's
arrow), insertion_part_rel 0.5 (engaged over at least half its length or depth),
MIN_DEPTH_REL 0.1 (sunk at least a tenth of its length: not a face contact).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .config import CategoryConfig

# an engagement shallower than this x part length is a face contact, not an insertion
MIN_DEPTH_REL = 0.1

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
               centre: np.ndarray | None = None, engaged_length: float | None = None,
               engaged_depth: float | None = None) -> str:
    cfg = config or CategoryConfig()
    length = float(np.max(part_extent))
    if length <= 0:
        raise ValueError(f"categorize: part_extent must be positive, got {part_extent}")
    tau, theta = path_motion(path, centre)
    if tau < cfg.stationary_rel * length and theta < cfg.stationary_rel:
        return "stationary"
    engaged = tau if engaged_length is None else float(engaged_length)
    depth = length if engaged_depth is None else float(engaged_depth)
    slid_long = engaged >= cfg.insertion_part_rel * length
    slid_deep = depth >= MIN_DEPTH_REL * length and engaged >= cfg.insertion_part_rel * depth
    if theta >= np.deg2rad(cfg.rotation_deg):
        # a twist that then lifts out of its short slot (bayonet, cap) stays a twist: only a long
        # insertion with a turn is insert+rotate (the paper's rare "long insertion and rotation")
        return "insert+rotate" if slid_long else "rotational"
    if slid_long or slid_deep:
        return "insertion"
    return "translational"
