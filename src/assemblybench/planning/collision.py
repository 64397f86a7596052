"""Collision and freeness tests on the real part geometry.

Method (as Assemble-Them-All's contact model, without the simulator): every
part carries surface sample points (its vertices plus area-uniform samples,
spacing `sample_spacing_rel` x L) and an exact signed-distance query on its
triangle mesh (a BVH in NVIDIA Warp, run on the CPU). Moving part i at
displacement D collides with fixed part j when

    max( -sdf_j(D p) for p in samples_i,  -sdf_i(D^-1 q) for q in samples_j ) > tol_ij,
    tol_ij = max(pen0_ij, 0) + contact_margin_rel * L,

where pen0_ij is that same penetration in the assembled pose (D = I): whatever
contact or interpenetration the CAD data has is tolerated, per pair of parts,
and nothing more. Checking both directions catches edges of one part poking
into faces of the other between sample points.

Why this and not the alternatives: python-fcl answers yes/no for mesh pairs but
gives no penetration depth for meshes, so it cannot tolerate the assembled
pose's contacts; a precomputed SDF grid with trilinear lookup has errors of
order h^2/r at curved walls, larger than the 0.2-1 mm clearances unless the grid
is very fine; trimesh's proximity queries are exact but ~100x slower. Warp's
BVH queries are exact and take ~0.2 us per point when the search radius is
bounded, which it can be: a query only needs to see points within
tol + one step of a surface (a point deeper than that must have crossed the band
on an earlier step, where it was caught), so points farther away count as clear.
Points are first culled against the other part's inflated bounding box in numpy.

Freeness (ATA's success test, made exact): the moving part is free when its
convex hull and the convex hull of all fixed parts are disjoint as solids.
python-fcl's GJK on two `fcl.Convex` shapes answers this, containment
included, which ATA approximates with "neither bounding box contains the other".
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np
import trimesh
import warp as wp

from ..geometry.frames import canonical_frame


@wp.kernel
def _signed_distance_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    use_winding: int,
    out: wp.array(dtype=float),
):
    i = wp.tid()
    p = points[i]
    if use_winding == 1:
        q = wp.mesh_query_point_sign_winding_number(mesh, p, max_dist, 2.0, 0.5)
    else:
        q = wp.mesh_query_point_sign_normal(mesh, p, max_dist)
    if q.result:
        c = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        out[i] = q.sign * wp.length(p - c)
    else:
        out[i] = max_dist  # farther than max_dist from the surface: counts as clear


@dataclass
class PartGeometry:
    """What the collision tests need of one part, built once per assembly."""

    vertices: np.ndarray  # (v, 3)
    faces: np.ndarray  # (f, 3)
    samples: np.ndarray  # (n, 3) surface points
    lo: np.ndarray  # (3,) bounding box
    hi: np.ndarray
    centre: np.ndarray  # (3,) centre of mass (or centroid of an open mesh)
    axes: np.ndarray  # (3, 3) principal axes as columns
    radius: float  # farthest sample from the centre
    thickness: float  # smallest extent along the principal axes
    length: float  # largest side of the bounding box
    volume: float
    hull_vertices: np.ndarray
    hull: fcl.Convex
    wp_mesh: wp.Mesh
    use_winding: bool

    @classmethod
    def build(cls, mesh: trimesh.Trimesh, spacing: float, min_samples: int, max_samples: int, seed: int) -> "PartGeometry":
        frame = canonical_frame(mesh)
        centre, axes = frame[:3, 3], frame[:3, :3]
        # all vertices (corners and edges matter) unless there are very many, then an even share
        rng = np.random.default_rng(seed)
        vertices = np.asarray(mesh.vertices)
        if len(vertices) > max_samples // 2:
            vertices = vertices[np.sort(rng.choice(len(vertices), max_samples // 2, replace=False))]
        n = int(np.clip(mesh.area / spacing**2, min_samples, max_samples - len(vertices)))
        surface, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
        samples = np.vstack([vertices, surface])
        local = (samples - centre) @ axes
        hull_mesh = mesh.convex_hull
        hull_faces = np.hstack([np.full((len(hull_mesh.faces), 1), 3), hull_mesh.faces]).ravel()
        wp_mesh = wp.Mesh(
            points=wp.array(np.asarray(mesh.vertices, np.float32), dtype=wp.vec3, device="cpu"),
            indices=wp.array(np.asarray(mesh.faces, np.int32).ravel(), dtype=wp.int32, device="cpu"),
        )
        return cls(
            vertices=np.asarray(mesh.vertices),
            faces=np.asarray(mesh.faces),
            samples=samples,
            lo=mesh.bounds[0].copy(),
            hi=mesh.bounds[1].copy(),
            centre=centre,
            axes=axes,
            radius=float(np.max(np.linalg.norm(samples - centre, axis=1))),
            thickness=float(np.min(np.ptp(local, axis=0))),
            length=float(np.max(mesh.extents)),
            volume=float(abs(mesh.volume)) if mesh.is_volume else float(mesh.convex_hull.volume),
            hull_vertices=np.asarray(hull_mesh.vertices),
            hull=fcl.Convex(np.asarray(hull_mesh.vertices, float), len(hull_mesh.faces), hull_faces),
            wp_mesh=wp_mesh,
            use_winding=not mesh.is_watertight,
        )

    def signed_distance(self, points: np.ndarray, max_dist: float) -> np.ndarray:
        """Signed distance (negative inside) of (n, 3) points; max_dist where farther than max_dist."""
        if len(points) == 0:
            return np.zeros(0)
        pts = wp.array(np.ascontiguousarray(points, dtype=np.float32), dtype=wp.vec3, device="cpu")
        out = wp.empty(len(points), dtype=float, device="cpu")
        wp.launch(
            _signed_distance_kernel,
            dim=len(points),
            inputs=[self.wp_mesh.id, pts, float(max_dist), int(self.use_winding), out],
            device="cpu",
        )
        return out.numpy().astype(float)


def _apply(D: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(S, 4, 4) displacements applied to (n, 3) points -> (S, n, 3)."""
    return np.einsum("sij,nj->sni", D[:, :3, :3], points) + D[:, None, :3, 3]


def _inside_box(x: np.ndarray, lo: np.ndarray, hi: np.ndarray, pad: float) -> np.ndarray:
    return np.all((x >= lo - pad) & (x <= hi + pad), axis=-1)


def fcl_transform(D: np.ndarray) -> fcl.Transform:
    return fcl.Transform(np.ascontiguousarray(D[:3, :3], float), np.ascontiguousarray(D[:3, 3], float))


class CollisionWorld:
    """Collision and freeness queries for one assembly (all parts in the assembled pose)."""

    def __init__(self, parts: list[PartGeometry], size: float, contact_margin: float, probe_depth: float):
        self.parts = parts
        self.size = size
        self.margin = contact_margin
        self.probe_depth = probe_depth  # search radius for the assembled-pose penetration
        self._tol: dict[tuple[int, int], float] = {}
        self._hulls: dict[frozenset, tuple[fcl.Convex, np.ndarray]] = {}

    # --- tolerances -----------------------------------------------------------
    def penetration(self, i: int, j: int, D: np.ndarray, max_dist: float) -> float:
        """Deepest penetration between part i displaced by D and part j in place (both directions)."""
        a, b = self.parts[i], self.parts[j]
        x = _apply(D[None], a.samples)[0]
        m = _inside_box(x, b.lo, b.hi, max_dist)
        d1 = b.signed_distance(x[m], max_dist)
        y = _apply(np.linalg.inv(D)[None], b.samples)[0]
        m = _inside_box(y, a.lo, a.hi, max_dist)
        d2 = a.signed_distance(y[m], max_dist)
        d = np.concatenate([d1, d2, [max_dist]])
        return float(max(-d.min(), 0.0))

    def tolerance(self, i: int, j: int) -> float:
        key = (min(i, j), max(i, j))
        if key not in self._tol:
            self._tol[key] = self.penetration(key[0], key[1], np.eye(4), self.probe_depth) + self.margin
        return self._tol[key]

    # --- collision along a batch of poses -------------------------------------
    def blocked(self, i: int, fixed: list[int], D: np.ndarray, step: float) -> np.ndarray:
        """(S,) bool: part i at each displacement D[s] penetrates some fixed part beyond tolerance.

        `step` bounds how far any point moved since the previous checked pose.
        """
        S = len(D)
        out = np.zeros(S, bool)
        a = self.parts[i]
        x = _apply(D, a.samples)  # (S, n, 3)
        box_lo, box_hi = x.min(axis=(0, 1)), x.max(axis=(0, 1))
        Dinv = None
        for j in fixed:
            b = self.parts[j]
            tol = self.tolerance(i, j)
            reach = tol + 1.5 * step
            if np.any(box_lo > b.hi + reach) or np.any(box_hi < b.lo - reach):
                continue
            # moving samples against the fixed part
            m = _inside_box(x, b.lo, b.hi, reach) & ~out[:, None]
            if m.any():
                s_idx = np.nonzero(m)[0]
                d = b.signed_distance(x[m], reach)
                out[np.unique(s_idx[d < -tol])] = True
            # fixed samples against the moving part
            near = _inside_box(b.samples, box_lo, box_hi, reach)
            if not near.any():
                continue
            if Dinv is None:
                Dinv = np.linalg.inv(D)
            y = _apply(Dinv, b.samples[near])
            m = _inside_box(y, a.lo, a.hi, reach) & ~out[:, None]
            if m.any():
                s_idx = np.nonzero(m)[0]
                d = a.signed_distance(y[m], reach)
                out[np.unique(s_idx[d < -tol])] = True
        return out

    # --- freeness ---------------------------------------------------------------
    def fixed_hull(self, fixed: list[int]) -> tuple[fcl.Convex, np.ndarray]:
        key = frozenset(fixed)
        if key not in self._hulls:
            pts = np.vstack([self.parts[j].hull_vertices for j in fixed])
            hull = trimesh.convex.convex_hull(pts)
            faces = np.hstack([np.full((len(hull.faces), 1), 3), hull.faces]).ravel()
            convex = fcl.Convex(np.asarray(hull.vertices, float), len(hull.faces), faces)
            self._hulls[key] = (convex, hull.bounds.copy())
        return self._hulls[key]

    def free(self, i: int, fixed: list[int], D: np.ndarray) -> np.ndarray:
        """(S,) bool: part i's convex hull at D[s] is disjoint from the fixed parts' convex hull."""
        convex, bounds = self.fixed_hull(fixed)
        a = self.parts[i]
        fixed_obj = fcl.CollisionObject(convex, fcl.Transform())
        request = fcl.CollisionRequest()
        out = np.zeros(len(D), bool)
        hv = _apply(D, a.hull_vertices)
        for s in range(len(D)):
            lo, hi = hv[s].min(axis=0), hv[s].max(axis=0)
            if np.any(lo > bounds[1]) or np.any(hi < bounds[0]):
                out[s] = True
                continue
            moving = fcl.CollisionObject(a.hull, fcl_transform(D[s]))
            out[s] = fcl.collide(moving, fixed_obj, request) == 0
        return out
