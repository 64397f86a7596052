"""Solid building blocks for the procedural families (manifold3d, metres).

Every function returns a watertight `manifold3d.Manifold` built in a local frame
(z is the axis of anything round); the families place copies with `place` and
convert them once at the end with `to_trimesh`. Booleans stay inside manifold3d,
which keeps every result a closed 2-manifold.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh
from manifold3d import CrossSection, Manifold, Mesh64, OpType

SEGMENTS = 32  # default facets of a cylinder: coarse meshes keep the simulator's contacts sane
EPS = 1e-4  # 0.1 mm: how far a cutter pokes past the faces it opens, so no sliver faces remain


# --------------------------------------------------------------------------- transforms


def rotation(axis: str | np.ndarray, degrees: float) -> np.ndarray:
    """3x3 rotation about a unit axis ('x', 'y', 'z' or a vector), right-handed."""
    if isinstance(axis, str):
        axis = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}[axis]
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    t = math.radians(degrees)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K


def place(m: Manifold, R: np.ndarray | None = None, t=(0.0, 0.0, 0.0)) -> Manifold:
    """x -> R x + t applied to a manifold (a rigid copy: identical parts share geometry)."""
    R = np.eye(3) if R is None else np.asarray(R, float)
    M = np.concatenate([R, np.asarray(t, float).reshape(3, 1)], axis=1)
    return m.transform(M)


def z_to(axis: str) -> np.ndarray:
    """Rotation that maps the local z axis onto the world axis '+x', '-x', '+y', ..., '-z'."""
    return {
        "+z": np.eye(3),
        "-z": rotation("x", 180),
        "+x": rotation("y", 90),
        "-x": rotation("y", -90),
        "+y": rotation("x", -90),
        "-y": rotation("x", 90),
    }[axis]


# --------------------------------------------------------------------------- basic solids


def box(lo, hi) -> Manifold:
    """Axis-aligned box between corners lo and hi."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    return Manifold.cube(tuple(hi - lo)).translate(tuple(lo))


def cylinder(r: float, z0: float, z1: float, segments: int = SEGMENTS) -> Manifold:
    """Solid cylinder of radius r on the z axis from z0 to z1."""
    return Manifold.cylinder(z1 - z0, r, r, segments).translate((0.0, 0.0, z0))


def tube(r_in: float, r_out: float, z0: float, z1: float, segments: int = SEGMENTS) -> Manifold:
    """Hollow cylinder (ring) on the z axis."""
    return cylinder(r_out, z0, z1, segments) - cylinder(r_in, z0 - EPS, z1 + EPS, segments)


def hex_prism(across_flats: float, z0: float, z1: float) -> Manifold:
    """Hexagonal prism with the given width across flats (flats normal to +-y)."""
    circumradius = across_flats / math.sqrt(3.0)
    return Manifold.cylinder(z1 - z0, circumradius, circumradius, 6).translate((0.0, 0.0, z0))


def extrude(points, z0: float, z1: float) -> Manifold:
    """Prism of a simple counter-clockwise polygon (n, 2) from z0 to z1."""
    return CrossSection([np.asarray(points, float)]).extrude(z1 - z0).translate((0.0, 0.0, z0))


def sector(r_in: float, r_out: float, deg0: float, deg1: float, z0: float, z1: float, step_deg: float = 7.5) -> Manifold:
    """Annular sector between angles deg0 < deg1 (degrees from +x), radii r_in..r_out."""
    n = max(2, int(math.ceil((deg1 - deg0) / step_deg)) + 1)
    angles = np.radians(np.linspace(deg0, deg1, n))
    outer = np.stack([r_out * np.cos(angles), r_out * np.sin(angles)], 1)
    inner = np.stack([r_in * np.cos(angles[::-1]), r_in * np.sin(angles[::-1])], 1)
    return extrude(np.concatenate([outer, inner]), z0, z1)


def union(parts: list[Manifold]) -> Manifold:
    return Manifold.batch_boolean(parts, OpType.Add)


def difference(base: Manifold, cutters: list[Manifold]) -> Manifold:
    """base minus every cutter (one batched boolean)."""
    if not cutters:
        return base
    return base - Manifold.batch_boolean(cutters, OpType.Add)


# --------------------------------------------------------------------------- fasteners


def hex_bolt(d: float, length: float, head_af: float | None = None, head_h: float | None = None) -> Manifold:
    """Hex-head bolt: head z in [0, head_h] above the bearing face z = 0, shank z in [-length, 0]."""
    head_af = 1.6 * d if head_af is None else head_af
    head_h = 0.65 * d if head_h is None else head_h
    return hex_prism(head_af, 0.0, head_h) + cylinder(d / 2, -length, EPS, 24)


def cap_screw(d: float, length: float) -> Manifold:
    """Socket-head cap screw: round head z in [0, d], hex socket recess, shank z in [-length, 0]."""
    head = cylinder(0.75 * d, 0.0, d, 24) - hex_prism(0.5 * d, 0.45 * d, d + EPS)
    return head + cylinder(d / 2, -length, EPS, 24)


def nut(hole_r: float, across_flats: float, height: float) -> Manifold:
    """Plain hex nut (thread not modelled: a clearance bore), z in [0, height]."""
    return hex_prism(across_flats, 0.0, height) - cylinder(hole_r, -EPS, height + EPS, 24)


def washer(r_in: float, r_out: float, t: float) -> Manifold:
    """Flat washer, z in [0, t]."""
    return tube(r_in, r_out, 0.0, t, 32)


def plate_with_holes(size_x: float, size_y: float, z0: float, z1: float, holes_xy, hole_r: float,
                     segments: int = 24) -> Manifold:
    """Rectangular plate centred on the z axis with vertical through holes at holes_xy."""
    plate = box((-size_x / 2, -size_y / 2, z0), (size_x / 2, size_y / 2, z1))
    cutters = [cylinder(hole_r, z0 - EPS, z1 + EPS, segments).translate((x, y, 0.0)) for x, y in holes_xy]
    return difference(plate, cutters)


# --------------------------------------------------------------------------- gears


def involute_profile(module: float, teeth: int, backlash: float, pressure_deg: float = 20.0,
                     flank_points: int = 5) -> np.ndarray:
    """(n, 2) outline of a spur gear, one tooth centred on +x.

    Pitch radius r = m z / 2, base radius r_b = r cos(alpha), tip r + m, root
    r - 1.25 m. A flank point at radius rho lies at polar angle
    theta(rho) = pi / (2 z) + inv(alpha) - inv(alpha_rho) - backlash / (2 r),
    inv(a) = tan a - a, alpha_rho = arccos(r_b / rho); below the base circle the
    flank runs radially. Backlash is the circular tooth-thickness reduction.
    """
    alpha = math.radians(pressure_deg)
    r = module * teeth / 2
    rb = r * math.cos(alpha)
    ra = r + module
    rf = r - 1.25 * module

    def inv(a):
        return math.tan(a) - a

    half_pitch = math.pi / (2 * teeth) + inv(alpha) - backlash / (2 * r)
    rho_start = max(rb, rf)
    radii = np.linspace(rho_start, ra, flank_points)
    half = np.array([half_pitch - inv(math.acos(min(1.0, rb / rho))) for rho in radii])
    if rf < rb:
        radii = np.concatenate([[rf], radii])
        half = np.concatenate([[half[0]], half])
    pts = []
    step = 2 * math.pi / teeth
    for k in range(teeth):
        c = k * step
        flank = [(rho, c - h) for rho, h in zip(radii, half)]  # rising flank
        flank += [(rho, c + h) for rho, h in zip(radii[::-1], half[::-1])]  # falling flank
        # root arc to the next tooth, kept coarse
        a_end = c + step - half[0]
        a_mid = (c + half[0] + a_end) / 2
        flank += [(rf, a_mid)]
        pts += flank
    pts = np.array([(rho * math.cos(a), rho * math.sin(a)) for rho, a in pts])
    return pts


def spur_gear(module: float, teeth: int, width: float, bore_r: float, backlash: float,
              hub_r: float | None = None, hub_h: float = 0.0) -> Manifold:
    """Spur gear z in [0, width] (+ optional hub above) with a round bore."""
    g = extrude(involute_profile(module, teeth, backlash), 0.0, width)
    if hub_h > 0 and hub_r:
        g = g + cylinder(hub_r, width - EPS, width + hub_h, 32)
    return g - cylinder(bore_r, -EPS, width + hub_h + EPS, 32)


# --------------------------------------------------------------------------- profiles along x


def prism_x(profile_yz, x0: float, x1: float) -> Manifold:
    """Extrude a counter-clockwise (y, z) polygon along +x from x0 to x1."""
    m = extrude(profile_yz, 0.0, x1 - x0)
    # local (u, v, w) = (y, z, x): rotate so local z -> world x, local x -> world y, local y -> world z
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return place(m, R, (x0, 0.0, 0.0))


def dovetail_yz(w_top: float, w_bottom: float, z0: float, z1: float) -> np.ndarray:
    """Counter-clockwise trapezoid in (y, z): width w_bottom at z0, w_top at z1 (w_top > w_bottom: dovetail)."""
    return np.array([(-w_bottom / 2, z0), (w_bottom / 2, z0), (w_top / 2, z1), (-w_top / 2, z1)])


# --------------------------------------------------------------------------- threads


def lobed_section(r_mean: float, lobe: float, lobes: int, segments: int = 48) -> CrossSection:
    """Closed curve r(phi) = r_mean + lobe cos(lobes phi): the cross-section of a multi-start round thread."""
    phi = np.linspace(0, 2 * math.pi, segments, endpoint=False)
    rr = r_mean + lobe * np.cos(lobes * phi)
    return CrossSection([np.stack([rr * np.cos(phi), rr * np.sin(phi)], 1)])


def helical(section: CrossSection, z0: float, z1: float, lead: float, deg_per_division: float = 12.0) -> Manifold:
    """Twisted extrusion of `section` along z: a helix that advances `lead` per turn.

    Sliced every `deg_per_division` degrees so a screw motion of the matching
    mate stays within the clearance (chord error r (1 - cos(d/2)) is small).
    The phase is referenced to z = 0 (the section as given lies at z = 0), so
    every helix made from one section and lead belongs to the same thread,
    whatever its z range: a point follows phi(z) = phi_0 + 360 z / lead degrees.
    """
    h = z1 - z0
    twist = 360.0 * h / lead
    n = max(1, int(math.ceil(abs(twist) / deg_per_division)) - 1)
    # positive twist turns the section counter-clockwise (seen from +z) as z grows
    return section.rotate(360.0 * z0 / lead).extrude(h, n, twist).translate((0.0, 0.0, z0))


# --------------------------------------------------------------------------- conversion


def to_trimesh(m: Manifold) -> trimesh.Trimesh:
    """Manifold -> trimesh (float64 vertices, merged, no degenerate faces)."""
    mesh = m.to_mesh64()
    v = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    f = np.asarray(mesh.tri_verts, dtype=np.int64)
    if len(degenerate_faces(v, f)):
        fixed = flip_degenerate_faces(v, drop_folded_pairs(v, f))
        candidate = trimesh.Trimesh(vertices=v, faces=fixed, process=False)
        if candidate.is_watertight:
            candidate.remove_unreferenced_vertices()
            return candidate
    return trimesh.Trimesh(vertices=v, faces=f, process=False)


def drop_folded_pairs(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Remove back-to-back pairs of zero-area triangles (a, b, c) and (a, c, b).

    Their edges pair only with each other, so the rest of the surface stays closed.
    """
    bad = set(degenerate_faces(v, f).tolist())
    key = {}
    for i in bad:
        key.setdefault(frozenset(f[i].tolist()), []).append(i)
    drop = set()
    for ids in key.values():
        if len(ids) == 2:
            drop.update(ids)
    return np.array([tri for i, tri in enumerate(f) if i not in drop], dtype=np.int64)


def degenerate_faces(v: np.ndarray, f: np.ndarray, rel: float = 1e-9) -> np.ndarray:
    """Indices of sliver triangles: twice their area < rel x (longest edge)^2 (collinear corners)."""
    p = v[f]
    cross = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    longest = np.max(np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2), axis=1)
    return np.flatnonzero(cross <= rel * longest**2)


def flip_degenerate_faces(v: np.ndarray, f: np.ndarray, max_rounds: int = 10) -> np.ndarray:
    """Remove collinear slivers that booleans leave at T-junctions by flipping their longest edge.

    A sliver (a, b, c) with c on segment ab and its neighbour (b, a, d) become
    (a, d, c) and (d, b, c): same surface, same vertices, still closed.
    """
    f = np.array(f, dtype=np.int64)
    for _ in range(max_rounds):
        bad = degenerate_faces(v, f)
        if len(bad) == 0:
            return f
        edge_face = {}
        for i, tri in enumerate(f):
            for k in range(3):
                edge_face[(tri[k], tri[(k + 1) % 3])] = i
        touched = set()
        for i in bad:
            if i in touched:
                continue
            tri = f[i]
            lengths = [np.linalg.norm(v[tri[(k + 1) % 3]] - v[tri[k]]) for k in range(3)]
            k = int(np.argmax(lengths))
            a, b, c = tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]
            j = edge_face.get((b, a))
            if j is None or j in touched:
                continue
            rest = [x for x in f[j] if x != a and x != b]
            if len(rest) != 1 or rest[0] == c:
                continue
            d = rest[0]
            f[i] = (a, d, c)
            f[j] = (d, b, c)
            touched.update((i, j))
    return f


def to_manifold(tm: trimesh.Trimesh) -> Manifold:
    """trimesh -> manifold3d (for boolean checks on finished meshes)."""
    mesh = Mesh64(
        np.array(tm.vertices, dtype=np.float64, order="C", copy=True),
        np.array(tm.faces, dtype=np.uint64, order="C", copy=True),
    )
    m = Manifold(mesh)
    if m.status().name != "NoError":
        raise ValueError(f"mesh is not a closed 2-manifold ({m.status().name}); repair it before boolean checks")
    return m
