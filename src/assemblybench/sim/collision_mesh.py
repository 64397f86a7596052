"""Collision geometry: the real part meshes, decimated where they have more faces than Newton's CPU path takes.

Without CUDA Newton has no signed-distance fields and collides triangle meshes
directly; above roughly 2.5k triangles per part that produced spurious
penetrations of several millimetres on collision-free paths. A mesh with more
than ``max_triangles`` faces is therefore decimated by quadric edge collapse
(``fast_simplification`` through trimesh) once, to ``max_triangles`` faces, on every
device; the decimation is kept only where its error is under a bound, else the
original mesh is used (see `collision_mesh`). The error is the symmetric Hausdorff distance
between the two surfaces, estimated from area-uniform samples on each.

The bound respects clearances: a relative bound alone (1 % of the part's
diagonal, 0.54 mm on AutoMate 00030) is as large as the fits' clearances
(procedural families 0.2-1 mm, AutoMate 0.3-1 mm) and closed the gap of 00030
(its true replay ended 0.86 mm short). So the error must also stay under
``MAX_ABS_ERROR`` = 0.05 mm, a quarter of the smallest clearance in either
dataset: two mating surfaces decimated to the limit close at most half of it.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree


@dataclass
class CollisionMesh:
    vertices: np.ndarray  # (V, 3) float64, the part's canonical frame, metres
    faces: np.ndarray  # (F, 3) int32
    n_faces_original: int
    hausdorff: float  # metres; 0 when the mesh was not decimated

    @property
    def decimated(self) -> bool:
        return len(self.faces) < self.n_faces_original


def surface_hausdorff(a: trimesh.Trimesh, b: trimesh.Trimesh, n_samples: int = 20000, seed: int = 0) -> float:
    """Sampled symmetric Hausdorff distance max(max_a d(a, B), max_b d(b, A)).

    Distances are from samples of one surface to the closest *point on the
    other surface* (trimesh's exact point-triangle query), so the estimate is
    a lower bound that converges as ``n_samples`` grows.
    """
    rng = np.random.default_rng(seed)
    pa = trimesh.sample.sample_surface(a, n_samples, seed=int(rng.integers(2**31)))[0]
    pb = trimesh.sample.sample_surface(b, n_samples, seed=int(rng.integers(2**31)))[0]
    return max(_one_sided(pa, b), _one_sided(pb, a))


def _one_sided(points: np.ndarray, mesh: trimesh.Trimesh) -> float:
    # candidates from vertex distance first, the exact query only for the worst ones (the query is slow)
    tree = cKDTree(mesh.vertices)
    approx, _ = tree.query(points)
    worst = points[np.argsort(approx)[-2000:]]
    _, dist, _ = trimesh.proximity.closest_point(mesh, worst)
    return float(np.max(dist))


# metres: a quarter of the smallest radial clearance of the data (0.2 mm), see the module docstring
MAX_ABS_ERROR = 0.05e-3

_CACHE: dict[tuple, CollisionMesh] = {}


def mesh_key(mesh: trimesh.Trimesh) -> str:
    h = hashlib.sha1(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return h.hexdigest()


def collision_mesh(mesh: trimesh.Trimesh, max_triangles: int, max_error: float = 0.01,
                   max_abs_error: float = MAX_ABS_ERROR) -> CollisionMesh:
    """The mesh Newton collides with (cached); the mesh is in metres.

    A mesh of at most ``max_triangles`` faces is used as it is. A finer one is
    decimated to ``max_triangles``; the result is used only if it reached that
    count and its sampled Hausdorff error is at most
    ``min(max_error * diagonal, max_abs_error)``, with diagonal the part's
    bounding-box diagonal and ``max_abs_error`` an absolute bound below the
    assembly's clearances (module docstring). Otherwise the original mesh is
    kept (slower, but intermediate decimations were worse than either: on
    AutoMate socket 00007 a 5k-face decimation gave spurious contacts that threw
    the plug, and on 00004 a 20k-face one, 0.3 mm off, closed the clearance,
    while both the original meshes and the 2.5k-face 00007 socket behaved).
    """
    key = (mesh_key(mesh), int(max_triangles), float(max_error), float(max_abs_error))
    if key in _CACHE:
        return _CACHE[key]
    n = len(mesh.faces)
    out = CollisionMesh(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int32), n, 0.0)
    if n > max_triangles:
        tolerance = min(max_error * float(np.linalg.norm(np.ptp(mesh.vertices, axis=0))), max_abs_error)
        simple = mesh.simplify_quadric_decimation(face_count=int(max_triangles))
        if 0 < len(simple.faces) <= max_triangles:
            err = surface_hausdorff(mesh, simple)
            if err <= tolerance:
                out = CollisionMesh(np.asarray(simple.vertices, float), np.asarray(simple.faces, np.int32), n, err)
    _CACHE[key] = out
    return out
