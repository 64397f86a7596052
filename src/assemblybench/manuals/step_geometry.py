"""What happens in one assembly step, read from the real geometry.

For step j the part moves along its trajectory (T poses) to its assembled pose.
We derive, in manual terms relative to the chosen camera:

* the parts it joins: already placed parts within `contact_tol` of its surface
  points in the final pose (most touching points first); the nearest one when
  none touches;
* the approach side: the direction from the final to the first position,
  classified as above/below (world up) or left/right/front/behind (the camera's
  horizontal axes), whichever component dominates;
* the relation: "into" when more than `min_inside` of the part's surface points
  lie inside a placed part's oriented bounding box (shrunk by the contact
  tolerance) at two or more poses of the path, "through" when the part then
  also sticks out of that box on both sides along the motion, "onto" when it comes from
  above, else "to";
* the twist: the signed rotation about the main rotation axis, summed over
  the trajectory's increments, positive = clockwise for a viewer who looks along
  the motion (screwing in) or, when the axis is not along the motion, along the
  camera's view direction.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..geometry.transforms import apply_pose, quat_multiply, quat_normalize, quat_to_matrix
from .cameras import UP_AXES, Camera


@dataclass
class StepGeometry:
    step: int
    part: int
    targets: list[int] = field(default_factory=list)  # placed parts it joins, best first
    relation: str = "on"  # "on" (step 0), "onto", "into", "through", "to", "next to"
    approach: str | None = None  # "above", "below", "left", "right", "front", "behind"; None: no translation
    twist_deg: float = 0.0  # signed, positive clockwise
    twist_reference: str = "motion"  # "motion" (viewer looks along the motion) or "camera"


def _quat_conj(q: np.ndarray) -> np.ndarray:
    return np.asarray(q, float) * np.array([1, -1, -1, -1])


def _axis_angle(q: np.ndarray) -> tuple[np.ndarray, float]:
    q = quat_normalize(q)
    angle = 2 * np.arccos(np.clip(q[0], -1, 1))
    s = np.linalg.norm(q[1:])
    return (q[1:] / s if s > 1e-12 else np.zeros(3)), float(angle)


def signed_twist(quats: np.ndarray) -> tuple[np.ndarray, float]:
    """(main axis, total signed angle in radians) of a (T, 4) quaternion path.

    Each increment q_{k+1} q_k^-1 is an axis-angle (a_k, theta_k); the main axis
    is the direction of sum_k theta_k a_k, and the total is
    sum_k theta_k sign(a_k . main), so turns beyond 180 degrees add up.
    """
    increments = []
    for k in range(len(quats) - 1):
        increments.append(_axis_angle(quat_multiply(quats[k + 1], _quat_conj(quats[k]))))
    if not increments:
        return np.zeros(3), 0.0
    summed = sum(a * t for a, t in increments)
    norm = np.linalg.norm(summed)
    if norm < 1e-9:
        return np.zeros(3), 0.0
    main = summed / norm
    total = sum(t * np.sign(np.dot(a, main)) for a, t in increments)
    return main, float(total)


def approach_side(from_dir: np.ndarray, camera: Camera) -> str:
    """Name the side a part comes from: the dominant of world up/down and the
    camera's right/left and towards-viewer/away (both horizontal)."""
    up = np.zeros(3)
    up[UP_AXES[camera.up_axis]] = 1.0
    right, _, forward = camera.basis()
    towards_viewer = -(forward - np.dot(forward, up) * up)
    towards_viewer /= np.linalg.norm(towards_viewer)
    comps = {
        ("above", "below"): float(np.dot(from_dir, up)),
        ("right", "left"): float(np.dot(from_dir, right)),
        ("front", "behind"): float(np.dot(from_dir, towards_viewer)),
    }
    # a motion along a world axis seen from a 45-degree azimuth ties right/left with
    # front/behind exactly; rounding first breaks such ties by the order above, not by
    # float noise, so an assembly and its quarter turn (same picture) read the same
    (pos, neg), value = max(comps.items(), key=lambda kv: round(abs(kv[1]), 9))
    return pos if value >= 0 else neg


def _inside_box(points: np.ndarray, pose: np.ndarray, half_extents: np.ndarray, margin: float) -> np.ndarray:
    """Which world points lie in the oriented box (canonical extents, centred at the
    canonical origin) of a part at `pose`."""
    R = quat_to_matrix(pose[:4])
    local = (np.asarray(points) - pose[4:]) @ R
    return np.all(np.abs(local) <= half_extents + margin, axis=1)


def step_geometry(
    step: int,
    trajectories: np.ndarray,
    points: np.ndarray,
    half_extents: np.ndarray,
    camera: Camera,
    size: float,
    contact_frac: float = 0.02,
    twist_min_deg: float = 15.0,
    move_min_frac: float = 0.01,
    max_targets: int = 2,
    min_inside: float = 0.05,
) -> StepGeometry:
    """Describe step `step` of an assembly.

    trajectories (N, T, 7) world poses in assembly order; points (N, P, 3) in each
    part's canonical frame; half_extents (N, 3) of each canonical bounding box
    (about the canonical origin); size = the assembly's largest extent (metres).
    """
    geo = StepGeometry(step=step, part=step)
    if step == 0:
        return geo
    final = trajectories[:, -1]
    world = [apply_pose(final[i], points[i]) for i in range(step + 1)]
    mine = world[step]
    tol = contact_frac * size
    touching, nearest = [], []
    for i in range(step):
        d, _ = cKDTree(world[i]).query(mine, k=1)
        touching.append(int(np.count_nonzero(d <= tol)))
        nearest.append(float(d.min()))
    placed = list(range(step))
    contacts = sorted((i for i in placed if touching[i] > 0), key=lambda i: (-touching[i], nearest[i]))
    path = trajectories[step, :, 4:]
    from_dir = path[0] - path[-1]
    moved = np.linalg.norm(from_dir) > move_min_frac * size
    motion = -from_dir / max(np.linalg.norm(from_dir), 1e-12)

    # insertion: the part's surface points travel into a placed part's box (shrunk
    # by the contact tolerance, so resting on a face is not "inside")
    host, host_depth = None, 0
    if moved:
        for i in placed:
            depth = 0
            for k in range(trajectories.shape[1]):
                pts_k = apply_pose(trajectories[step, k], points[step])
                if np.mean(_inside_box(pts_k, final[i], half_extents[i], -tol)) > min_inside:
                    depth += 1
            if depth > host_depth:
                host, host_depth = i, depth
    if host is not None and host_depth >= 2:
        geo.relation = "into"
        R = quat_to_matrix(final[host][:4])
        box_proj = np.abs(R.T @ motion) @ half_extents[host]  # half-width of the host box along the motion
        s = (mine - final[host][4:]) @ motion
        if s.min() < -box_proj and s.max() > box_proj:
            geo.relation = "through"
        geo.targets = [host] + [i for i in contacts if i != host][: max_targets - 1]
    elif contacts:
        geo.targets = contacts[:max_targets]
        geo.relation = "to"
    else:
        geo.targets = [int(np.argmin(nearest))]
        geo.relation = "next to"
    if moved:
        geo.approach = approach_side(from_dir, camera)
        if geo.approach == "above" and geo.relation == "to":
            geo.relation = "onto"

    axis, total = signed_twist(trajectories[step, :, :4])
    if abs(np.degrees(total)) >= twist_min_deg:
        _, _, forward = camera.basis()
        if moved and abs(np.dot(axis, motion)) >= 0.7:
            view, geo.twist_reference = motion, "motion"
        else:
            view, geo.twist_reference = forward, "camera"
        # right-hand rotation about an axis pointing away from the viewer looks clockwise
        geo.twist_deg = float(np.degrees(total) * np.sign(np.dot(axis, view)))
    return geo
