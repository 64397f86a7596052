"""Part meshes for the 3D viewer: decimated for display only, quantised, base64-encoded.

The viewer draws each part from its dataset mesh (canonical frame, metres). A
mesh above ``max_faces`` triangles is decimated by quadric edge collapse
(trimesh's ``simplify_quadric_decimation``); the decimation is kept only if its
sampled symmetric Hausdorff distance to the original
(``sim.collision_mesh.surface_hausdorff``) is at most ``max_error`` times the
assembly's longest side, else the face budget doubles until it is (or the
original is used). Vertices are then quantised to 16 bits per axis over the
part's bounding box, which moves a vertex by at most half a step
(``quantisation_error``). Nothing here touches the meshes the metrics or the
simulator use.
"""

from __future__ import annotations

import base64
import hashlib
from dataclasses import dataclass

import numpy as np
import trimesh

from ..sim.collision_mesh import surface_hausdorff

LEVELS = 65535  # 16-bit quantisation steps per axis


@dataclass
class DisplayMesh:
    """One part's display mesh, as the page's JSON carries it."""

    origin: np.ndarray  # (3,) metres: quantised 0 maps here
    step: np.ndarray  # (3,) metres per quantisation level
    positions: bytes  # uint16 little-endian, (V, 3)
    indices: bytes  # uint16 or uint32 little-endian, (F, 3)
    index_bits: int  # 16 or 32
    n_faces: int
    n_faces_original: int
    error_m: float  # decimation (sampled Hausdorff) + quantisation bound, metres

    def to_json(self) -> dict:
        return {
            "origin": [round(float(v), 9) for v in self.origin],
            "step": [float(f"{v:.9g}") for v in self.step],
            "positions": base64.b64encode(self.positions).decode("ascii"),
            "indices": base64.b64encode(self.indices).decode("ascii"),
            "index_bits": self.index_bits,
            "n_faces": self.n_faces,
            "n_faces_original": self.n_faces_original,
            "error_m": float(f"{self.error_m:.4g}"),
        }


def mesh_digest(mesh: trimesh.Trimesh) -> str:
    """Content hash of a mesh: identical parts (a row of bolts) share one display mesh."""
    h = hashlib.sha1(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return h.hexdigest()


def decimate_for_display(mesh: trimesh.Trimesh, max_faces: int, tolerance_m: float,
                         n_samples: int = 4000) -> tuple[trimesh.Trimesh, float]:
    """(mesh to draw, its sampled Hausdorff distance to `mesh` in metres; 0 if not decimated).

    Tries `max_faces`, then twice as many, ... until the error is within `tolerance_m`;
    a mesh the decimation cannot bring under tolerance is drawn as it is."""
    n = len(mesh.faces)
    budget = int(max_faces)
    while 0 < budget < n:
        try:
            simple = mesh.simplify_quadric_decimation(face_count=budget)
        except Exception:  # a degenerate mesh the decimator refuses: draw the original
            break
        if 0 < len(simple.faces) < n:
            error = surface_hausdorff(mesh, simple, n_samples=n_samples)
            if error <= tolerance_m:
                return simple, error
        budget *= 2
    return mesh, 0.0


def quantisation_error(step: np.ndarray) -> float:
    """Largest distance a vertex moves when rounded to the grid of `step` (half a cell's diagonal)."""
    return float(0.5 * np.linalg.norm(step))


def encode(mesh: trimesh.Trimesh, n_faces_original: int, decimation_error: float) -> DisplayMesh:
    """Quantise and pack a mesh; an empty mesh packs to empty buffers."""
    vertices = np.asarray(mesh.vertices, np.float64).reshape(-1, 3)
    faces = np.asarray(mesh.faces, np.int64).reshape(-1, 3)
    if len(vertices) == 0:
        origin, step = np.zeros(3), np.zeros(3)
        q = np.zeros((0, 3), np.uint16)
    else:
        origin = vertices.min(axis=0)
        step = np.maximum(vertices.max(axis=0) - origin, 1e-12) / LEVELS
        q = np.clip(np.rint((vertices - origin) / step), 0, LEVELS).astype("<u2")
    bits = 16 if len(vertices) <= 65536 else 32
    indices = faces.astype("<u2" if bits == 16 else "<u4")
    return DisplayMesh(origin=origin, step=step, positions=q.tobytes(), indices=indices.tobytes(), index_bits=bits,
                       n_faces=len(faces), n_faces_original=int(n_faces_original),
                       error_m=float(decimation_error) + quantisation_error(step))


def display_mesh(mesh: trimesh.Trimesh, max_faces: int, tolerance_m: float) -> DisplayMesh:
    """The packed display mesh of one part (see the module docstring)."""
    drawn, error = decimate_for_display(mesh, max_faces, tolerance_m)
    return encode(drawn, len(mesh.faces), error)


def decode_positions(packed: DisplayMesh) -> np.ndarray:
    """(V, 3) metres, as the page rebuilds them (for tests and size checks)."""
    q = np.frombuffer(packed.positions, "<u2").reshape(-1, 3).astype(np.float64)
    return packed.origin + q * packed.step
