"""The canonical frame of a part: origin at its centre of mass, axes along its
principal axes of inertia.

Point clouds are stored in this frame and every pose maps it to the world, so a
model never sees where a part sits in the assembly, only its shape. The signs
of the axes are fixed by the third moment of the vertices, which makes the frame
deterministic for asymmetric parts.

A symmetric part (a washer, a nut, a wheel, a cube) has equal principal moments,
and within their subspace any orthonormal pair is principal: the eigensolver then
returns whatever its rounding gives, which differs between CPUs (numpy's and
OpenBLAS's AVX-512 kernels against their AVX2 ones), and so would the dataset.
Such axes are therefore chosen by rule instead: the world axes projected into the
symmetric subspace, and a sign that no third moment decides set so that the
axis's largest component is positive.
"""

from __future__ import annotations

import numpy as np
import trimesh

from .transforms import matrix_to_pose

# principal moments this close (relative to the largest) are taken as equal; float
# noise is ~1e-15, and a real gap this small leaves the principal axes ill-defined anyway
MOMENT_TIE = 1e-6
# a third moment below this share of the absolute one does not decide an axis's sign
SKEW_TIE = 1e-9
# components (or projections) this close count as equal when a rule picks the largest
COMPONENT_TIE = 1e-9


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
    order = np.argsort(eigval, kind="stable")
    moments, axes = eigval[order], eigvec[:, order]
    vertices = np.asarray(mesh.vertices) - centre

    groups = _equal_moment_groups(moments)
    for group in groups:  # a single axis first: a pair's basis is built around it
        if len(group) == 1:
            axes[:, group[0]] *= _sign(vertices @ axes[:, group[0]], axes[:, group[0]])
    for group in groups:
        if len(group) == 3:
            axes = np.eye(3)
        elif len(group) == 2:
            (single,) = set(range(3)) - set(group)
            axes[:, group[0]], axes[:, group[1]] = _plane_basis(axes[:, single])
        if len(group) > 1:
            for i in group:
                axes[:, i] *= _sign(vertices @ axes[:, i], axes[:, i])
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    M = np.eye(4)
    M[:3, :3] = axes
    M[:3, 3] = centre
    return M


def _equal_moment_groups(moments: np.ndarray) -> list[list[int]]:
    """Indices of the sorted moments, grouped where neighbours are equal within MOMENT_TIE."""
    tol = MOMENT_TIE * max(float(np.max(np.abs(moments))), np.finfo(float).tiny)
    groups = [[0]]
    for i in range(1, len(moments)):
        if moments[i] - moments[i - 1] <= tol:
            groups[-1].append(i)
        else:
            groups.append([i])
    return groups


def _plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An orthonormal pair spanning the plane normal to `normal`, by rule: the first is the
    world axis that lies most in the plane (the lowest of equals), projected into it."""
    projected = np.eye(3) - np.outer(normal, normal)  # row j: world axis j projected
    lengths = np.linalg.norm(projected, axis=1)
    first = int(np.flatnonzero(lengths >= lengths.max() - COMPONENT_TIE)[0])
    a = projected[first] / lengths[first]
    return a, np.cross(normal, a)


def _sign(local: np.ndarray, axis: np.ndarray) -> float:
    """+1 or -1 for an axis: the sign of the vertices' third moment along it, or where that
    is zero within SKEW_TIE (a part symmetric about the plane), the sign of the axis's
    largest component (the lowest of equals)."""
    skew = float(np.sum(local**3))
    if abs(skew) > SKEW_TIE * max(float(np.sum(np.abs(local) ** 3)), np.finfo(float).tiny):
        return 1.0 if skew > 0 else -1.0
    size = np.abs(axis)
    largest = int(np.flatnonzero(size >= size.max() - COMPONENT_TIE)[0])
    return 1.0 if axis[largest] > 0 else -1.0


def to_canonical(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, np.ndarray]:
    """The mesh in its canonical frame, and the (7,) pose that puts it back."""
    M = canonical_frame(mesh)
    local = mesh.copy()
    local.apply_transform(np.linalg.inv(M))
    return local, matrix_to_pose(M)
