"""Reference scenes for checking and timing the simulator: a peg and a block with a
hole (built with manifold3d), and the real AutoMate plug/socket pairs.

Each returns a `RolloutTask` whose trajectory is a straight insertion from
``lift`` above the assembled pose, optionally shifted sideways by ``offset``
(metres, world frame) for its whole length, T waypoints evenly spaced.
"""

from __future__ import annotations

from pathlib import Path

import manifold3d as m3d
import numpy as np
import trimesh

from ..geometry.frames import to_canonical
from ..geometry.transforms import pose_to_matrix
from .rollout import RolloutTask


def _to_trimesh(man: "m3d.Manifold") -> trimesh.Trimesh:
    mesh = man.to_mesh()
    return trimesh.Trimesh(np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts), process=True)


def block_with_hole(size=(0.1, 0.1, 0.05), hole_radius=0.015, segments=48, square=False) -> trimesh.Trimesh:
    """Block centred on the z axis, bottom at z = 0, with a through hole along z (world frame):
    round of radius `hole_radius`, or square of half width `hole_radius`."""
    sx, sy, sz = size
    block = m3d.Manifold.cube([sx, sy, sz], center=True).translate([0, 0, sz / 2])
    if square:
        hole = m3d.Manifold.cube([2 * hole_radius, 2 * hole_radius, sz * 3], center=True).translate([0, 0, sz / 2])
    else:
        hole = m3d.Manifold.cylinder(sz * 3, hole_radius, hole_radius, segments, center=True).translate([0, 0, sz / 2])
    return _to_trimesh(block - hole)


def peg(radius=0.014, length=0.06, segments=48, box=False) -> trimesh.Trimesh:
    """Cylinder (or square box) peg along z, centred at the origin (world frame)."""
    if box:
        man = m3d.Manifold.cube([2 * radius, 2 * radius, length], center=True)
    else:
        man = m3d.Manifold.cylinder(length, radius, radius, segments, center=True)
    return _to_trimesh(man)


def insertion_trajectory(assembled_pose: np.ndarray, lift: np.ndarray, offset=(0.0, 0.0, 0.0), T: int = 12) -> np.ndarray:
    """(T, 7) straight line from assembled + lift to assembled, shifted by `offset`."""
    s = np.linspace(1.0, 0.0, T)[:, None]
    traj = np.repeat(np.asarray(assembled_pose, float)[None], T, axis=0)
    traj[:, 4:] += s * np.asarray(lift, float) + np.asarray(offset, float)
    return traj


def _task(fixed_world: list[trimesh.Trimesh], moving_world: trimesh.Trimesh, lift, offset, T) -> RolloutTask:
    fixed = [to_canonical(m) for m in fixed_world]
    moving, pose = to_canonical(moving_world)
    allm = trimesh.util.concatenate(fixed_world + [moving_world])
    scale = 1.0 / float(np.max(np.ptp(allm.bounds, axis=0)))
    return RolloutTask(
        fixed_meshes=[m for m, _ in fixed],
        fixed_poses=np.stack([p for _, p in fixed]),
        moving_mesh=moving,
        trajectory=insertion_trajectory(pose, lift, offset, T),
        scale=scale,
    )


def peg_in_hole_task(
    offset=(0.0, 0.0, 0.0), clearance=0.001, box_peg=False, start_height=0.06, T=12, segments=48
) -> RolloutTask:
    """Peg (radius, or half width, 15 mm - clearance) inserted from `start_height` above to
    5 mm above the block's bottom face (block 0.1 x 0.1 x 0.05 m, hole radius 15 mm, or
    a square hole of half width 15 mm for the box peg).
    `segments` per circle sets the triangle count (48: ~400 in all, 256: ~2k)."""
    block = block_with_hole(segments=segments, square=box_peg)
    p = peg(radius=0.015 - clearance, box=box_peg, segments=segments)
    p.apply_translation([0, 0, 0.005 + 0.03])  # assembled: peg bottom 5 mm above the block's bottom
    return _task([block], p, (0, 0, start_height), offset, T)


def automate_task(folder: str | Path, lift: float, offset=(0.0, 0.0, 0.0), T: int = 12) -> RolloutTask:
    """AutoMate plug/socket: plug from `lift` metres above (+z) straight into the socket."""
    folder = Path(folder)
    socket = trimesh.load(folder / "asset_socket.obj", force="mesh")
    plug = trimesh.load(folder / "asset_plug.obj", force="mesh")
    return _task([socket], plug, (0, 0, lift), offset, T)


def final_error(task: RolloutTask, executed_final: np.ndarray) -> float:
    """Largest vertex distance (metres) between the executed and the commanded final pose."""
    v = np.asarray(task.moving_mesh.vertices)
    a = v @ pose_to_matrix(executed_final)[:3, :3].T + executed_final[4:]
    b = v @ pose_to_matrix(task.trajectory[-1])[:3, :3].T + task.trajectory[-1][4:]
    return float(np.linalg.norm(a - b, axis=1).max())
