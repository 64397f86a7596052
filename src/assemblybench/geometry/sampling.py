"""Surface point clouds: a fixed number of area-weighted samples per part."""

from __future__ import annotations

import numpy as np
import trimesh


def sample_surface_points(mesh: trimesh.Trimesh, n_points: int, seed: int) -> np.ndarray:
    """(n_points, 3) points drawn uniformly by area from the mesh surface.

    Deterministic given `seed`: the triangle is chosen with probability
    proportional to its area, then a uniform barycentric point inside it.
    """
    rng = np.random.default_rng(seed)
    areas = np.asarray(mesh.area_faces, dtype=float)
    if areas.sum() <= 0:
        raise ValueError("mesh has zero surface area; it cannot be sampled")
    faces = rng.choice(len(areas), size=n_points, p=areas / areas.sum())
    tri = np.asarray(mesh.triangles)[faces]
    u, v = rng.random((2, n_points))
    flip = u + v > 1  # reflect into the triangle so the density stays uniform
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    return tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
