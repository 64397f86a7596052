"""The canonical frame of a part: origin at its centre of mass, axes along its
principal axes of inertia.

Point clouds are stored in this frame and every pose maps it to the world, so a
model never sees where a part sits in the assembly, only its shape. The signs
of the axes are fixed by the third moment of the vertices, which makes the frame
deterministic for asymmetric parts; for symmetric ones any choice is as good.
"""

from __future__ import annotations

import numpy as np
import trimesh

from .transforms import matrix_to_pose


def canonical_frame(mesh: trimesh.Trimesh) -> np.ndarray:
    """4x4 matrix mapping canonical coordinates to the mesh's (world) coordinates."""
    if mesh.is_volume:
        centre = np.asarray(mesh.center_mass)
        inertia = np.asarray(mesh.moment_inertia)
    else:  # open or broken meshes: fall back to the surface
        centre = np.asarray(mesh.centroid)
        pts = np.asarray(mesh.vertices) - centre
        inertia = np.eye(3) * np.sum(pts**2) - pts.T @ pts
    eigval, eigvec = np.linalg.eigh(inertia)
    axes = eigvec[:, np.argsort(eigval)]
    local = (np.asarray(mesh.vertices) - centre) @ axes
    for i in range(3):
        skew = np.sum(local[:, i] ** 3)
        if skew < -1e-12 * max(1.0, np.sum(np.abs(local[:, i]) ** 3)):
            axes[:, i] *= -1
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    M = np.eye(4)
    M[:3, :3] = axes
    M[:3, 3] = centre
    return M


def to_canonical(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, np.ndarray]:
    """The mesh in its canonical frame, and the (7,) pose that puts it back."""
    M = canonical_frame(mesh)
    local = mesh.copy()
    local.apply_transform(np.linalg.inv(M))
    return local, matrix_to_pose(M)
