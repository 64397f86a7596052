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

from dataclasses import dataclass, field

import fcl
import numpy as np
import trimesh
import warp as wp
from scipy.spatial import cKDTree

from ..geometry.frames import canonical_frame


@wp.kernel
def _signed_distance_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dists: wp.array(dtype=float),
    use_winding: int,
    out: wp.array(dtype=float),
):
    i = wp.tid()
    p = points[i]
    max_dist = max_dists[i]
    if use_winding == 1:
        q = wp.mesh_query_point_sign_winding_number(mesh, p, max_dist, 2.0, 0.5)
    else:
        q = wp.mesh_query_point_sign_normal(mesh, p, max_dist)
    if q.result:
        c = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        out[i] = q.sign * wp.length(p - c)
    else:
        out[i] = max_dist  # farther than max_dist from the surface: counts as clear


@wp.kernel
def _parity_sign_kernel(mesh: wp.uint64, points: wp.array(dtype=wp.vec3), max_dist: float, out: wp.array(dtype=float)):
    i = wp.tid()
    q = wp.mesh_query_point_sign_parity(mesh, points[i], max_dist, 5, 0.1)
    if q.result:
        out[i] = q.sign
    else:
        out[i] = 1.0


class _QueryBuffers:
    """Host arrays the BVH queries read their points and bounds from and write their answers to,
    kept between calls and grown by doubling. The planner makes tens of thousands of small
    queries per assembly; allocating Warp arrays for each took about as long as the queries.
    A query launches over its first n entries only, so what lies beyond them is never read."""

    def __init__(self):
        self.capacity = 0

    def take(self, n: int) -> tuple[list[wp.array], list[np.ndarray]]:
        """The Warp arrays (points, bounds, answers), each with room for at least n entries, and
        numpy views of them that share their memory (CPU arrays)."""
        if n > self.capacity:
            self.capacity = max(n, 2 * self.capacity, 1024)
            self.arrays = [wp.empty(self.capacity, dtype=dtype, device="cpu") for dtype in (wp.vec3, float, float)]
            self.views = [a.numpy() for a in self.arrays]
        return self.arrays, self.views


_QUERY_BUFFERS = _QueryBuffers()  # one per process: the planner's queries run one at a time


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
    cluster_centres: np.ndarray  # (c, 3) a sample per cluster (farthest-point sampling)
    cluster_radius: np.ndarray  # (c,) farthest member from its centre
    cluster_start: np.ndarray  # (c + 1,) samples are sorted by cluster: members of k are [start[k], start[k+1])
    leads: dict = field(default_factory=dict)  # cache of detected helix leads per axis (see motions.helix_lead)

    @classmethod
    def build(cls, mesh: trimesh.Trimesh, spacing: float, min_samples: int, max_samples: int, seed: int,
              n_clusters: int = 256) -> "PartGeometry":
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
        samples, centres_c, radius_c, start_c = _clusters(samples, n_clusters)
        local = (samples - centre) @ axes
        hull_mesh = mesh.convex_hull
        hull_faces = np.hstack([np.full((len(hull_mesh.faces), 1), 3), hull_mesh.faces]).ravel()
        wp_mesh = wp.Mesh(
            points=wp.array(np.asarray(mesh.vertices, np.float32), dtype=wp.vec3, device="cpu"),
            indices=wp.array(np.asarray(mesh.faces, np.int32).ravel(), dtype=wp.int32, device="cpu"),
            support_winding_number=not mesh.is_watertight,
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
            cluster_centres=centres_c,
            cluster_radius=radius_c,
            cluster_start=start_c,
        )

    def signed_distance(self, points: np.ndarray, max_dist) -> np.ndarray:
        """Signed distance (negative inside) of (n, 3) points; max_dist where farther than max_dist.

        `max_dist` is a scalar or one value per point; a small one keeps the BVH query cheap.
        """
        n = len(points)
        if n == 0:
            return np.zeros(0)
        (pts, dists, out), (pts_np, dists_np, out_np) = _QUERY_BUFFERS.take(n)
        pts_np[:n] = points
        dists_np[:n] = max_dist
        wp.launch(_signed_distance_kernel, dim=n, inputs=[self.wp_mesh.id, pts, dists, int(self.use_winding), out],
                  device="cpu")
        return out_np[:n].astype(float)


    def confirm_inside(self, points: np.ndarray, max_dist: float) -> np.ndarray:
        """(n,) bool: inside by ray parity (5 rays), a second opinion for points the fast query put inside.

        The pseudo-normal sign skips nearly degenerate triangles (slivers left by boolean
        operations), which can put a point just outside a sharp edge "inside".
        """
        n = len(points)
        if n == 0:
            return np.zeros(0, bool)
        (pts, _, out), (pts_np, _, out_np) = _QUERY_BUFFERS.take(n)
        pts_np[:n] = points
        wp.launch(_parity_sign_kernel, dim=n, inputs=[self.wp_mesh.id, pts, float(max_dist), out], device="cpu")
        return out_np[:n] < 0


def _clusters(samples: np.ndarray, n_clusters: int):
    """Group samples around farthest-point-sampled centres; samples come back sorted by cluster."""
    n = len(samples)
    c = min(n_clusters, n)
    chosen = np.zeros(c, int)
    dist = np.linalg.norm(samples - samples[0], axis=1)
    for k in range(1, c):
        chosen[k] = int(np.argmax(dist))
        dist = np.minimum(dist, np.linalg.norm(samples - samples[chosen[k]], axis=1))
    centres = samples[chosen]
    _, label = cKDTree(centres).query(samples)
    order = np.argsort(label, kind="stable")
    samples, label = samples[order], label[order]
    radius = np.zeros(c)
    np.maximum.at(radius, label, np.linalg.norm(samples - centres[label], axis=1))
    start = np.searchsorted(label, np.arange(c + 1))
    return samples, centres, radius, start


def _apply(D: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(S, 4, 4) displacements applied to (n, 3) points -> (S, n, 3)."""
    return np.matmul(points[None], np.swapaxes(D[:, :3, :3], 1, 2)) + D[:, None, :3, 3]


def _penetrating(src: PartGeometry, dst: PartGeometry, T: np.ndarray, tol: float, reach: float) -> np.ndarray:
    """(k,) bool: some sample of `src`, mapped by T[k] into `dst`'s frame, lies deeper than tol in `dst`.

    Two levels: a cluster whose centre has sdf - radius >= -tol cannot hold a
    penetrating sample (the sdf is 1-Lipschitz), so only the members of the
    other clusters are transformed and queried.
    """
    k = len(T)
    hit = np.zeros(k, bool)
    rad = src.cluster_radius
    C = _apply(T, src.cluster_centres)  # (k, c, 3)
    pad = (rad + reach)[None, :, None]
    inside = np.all((C >= dst.lo - pad) & (C <= dst.hi + pad), axis=2)
    si, ci = np.nonzero(inside)
    if len(si) == 0:
        return hit
    d = dst.signed_distance(C[si, ci], rad[ci] + reach)
    near = d - rad[ci] < -tol
    si, ci = si[near], ci[near]
    if len(si) == 0:
        return hit
    lo, hi = src.cluster_start[ci], src.cluster_start[ci + 1]
    counts = hi - lo
    members = np.repeat(lo - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())
    step_of = np.repeat(si, counts)
    p = src.samples[members]
    R, t = T[step_of, :3, :3], T[step_of, :3, 3]
    y = np.einsum("nij,nj->ni", R, p) + t
    keep = np.all((y >= dst.lo - reach) & (y <= dst.hi + reach), axis=1)
    if keep.any():
        y, step_of = y[keep], step_of[keep]
        d = dst.signed_distance(y, reach)
        deep = d < -tol
        if deep.any():
            inside = dst.confirm_inside(y[deep], reach)
            hit[np.unique(step_of[deep][inside])] = True
    return hit


def _invert(D: np.ndarray) -> np.ndarray:
    """Inverse of rigid (S, 4, 4) displacements."""
    out = np.tile(np.eye(4), (len(D), 1, 1))
    Rt = np.swapaxes(D[:, :3, :3], 1, 2)
    out[:, :3, :3] = Rt
    out[:, :3, 3] = -np.einsum("sij,sj->si", Rt, D[:, :3, 3])
    return out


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
        y_near = y[m]
        x_near = x[_inside_box(x, b.lo, b.hi, max_dist)]
        pen = 0.0
        for d, pts, part in ((d1, x_near, b), (d2, y_near, a)):
            neg = d < 0
            if neg.any():
                inside = part.confirm_inside(pts[neg], max_dist)
                if inside.any():
                    pen = max(pen, float(-d[neg][inside].min()))
        return pen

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
        out = np.zeros(len(D), bool)
        a = self.parts[i]
        hull = _apply(D, a.hull_vertices)  # exact bounding box of the moving part per pose
        mlo, mhi = hull.min(axis=1), hull.max(axis=1)
        Dinv = None
        for j in fixed:
            b = self.parts[j]
            tol = self.tolerance(i, j)
            reach = tol + 1.5 * step
            near = np.all(mlo <= b.hi + reach, axis=1) & np.all(mhi >= b.lo - reach, axis=1) & ~out
            steps = np.nonzero(near)[0]
            if len(steps) == 0:
                continue
            out[steps[_penetrating(a, b, D[steps], tol, reach)]] = True  # moving samples in the fixed part
            steps = steps[~out[steps]]
            if len(steps) == 0:
                continue
            if Dinv is None:
                Dinv = _invert(D)
            out[steps[_penetrating(b, a, Dinv[steps], tol, reach)]] = True  # fixed samples in the moving part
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
        lo, hi = hv.min(axis=1), hv.max(axis=1)
        apart = np.any(lo > bounds[1], axis=1) | np.any(hi < bounds[0], axis=1)
        out[apart] = True
        for s in np.nonzero(~apart)[0]:
            moving = fcl.CollisionObject(a.hull, fcl_transform(D[s]))
            out[s] = fcl.collide(moving, fixed_obj, request) == 0
        return out
