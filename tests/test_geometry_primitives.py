"""Solid primitives: hand-computed volumes, gear geometry, thread phase, sliver repair."""

from __future__ import annotations

import math

import numpy as np
import trimesh

from assemblybench.geometry.families.base import axis_aligned_rotations
from assemblybench.geometry.families.drives import retaining_clip
from assemblybench.geometry.primitives import (
    cylinder,
    degenerate_faces,
    flip_degenerate_faces,
    helical,
    hex_prism,
    involute_profile,
    lobed_section,
    place,
    rotation,
    to_manifold,
    to_trimesh,
    tube,
    z_to,
)


def test_cylinder_and_tube_volumes_match_polygon_formula():
    r, h, n = 0.01, 0.02, 32
    prism = 0.5 * n * math.sin(2 * math.pi / n) * r * r * h  # area of the inscribed n-gon times h
    assert math.isclose(cylinder(r, 0.0, h, n).volume(), prism, rel_tol=1e-9)
    inner = 0.5 * n * math.sin(2 * math.pi / n) * 0.005**2 * h
    assert math.isclose(tube(0.005, r, 0.0, h, n).volume(), prism - inner, rel_tol=1e-9)
    mesh = to_trimesh(tube(0.005, r, 0.0, h, n))
    assert mesh.is_watertight and math.isclose(mesh.volume, prism - inner, rel_tol=1e-9)


def test_hex_prism_width_across_flats():
    af, h = 0.013, 0.004
    m = to_trimesh(hex_prism(af, 0.0, h))
    assert math.isclose(m.volume, math.sqrt(3) / 2 * af * af * h, rel_tol=1e-9)
    assert math.isclose(np.ptp(m.vertices[:, 1]), af, rel_tol=1e-9)  # flats face +-y


def test_z_to_maps_axes():
    for name, vec in {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "-z": (0, 0, -1)}.items():
        np.testing.assert_allclose(z_to(name) @ np.array([0, 0, 1.0]), vec, atol=1e-12)
    np.testing.assert_allclose(rotation("z", 90) @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_axis_aligned_rotations():
    R = axis_aligned_rotations()
    assert R.shape == (24, 3, 3)
    assert len({tuple(r.ravel()) for r in R}) == 24
    for r in R:
        np.testing.assert_allclose(r @ r.T, np.eye(3))
        assert math.isclose(np.linalg.det(r), 1.0)


def test_involute_tooth_sizes():
    m, z, backlash = 0.002, 20, 0.0001
    pts = involute_profile(m, z, backlash)
    radius = np.linalg.norm(pts, axis=1)
    r = m * z / 2
    assert math.isclose(radius.max(), r + m, rel_tol=1e-9)  # tip circle
    assert math.isclose(radius.min(), r - 1.25 * m, rel_tol=1e-9)  # root circle
    # tooth thickness on the pitch circle: half the circular pitch minus the backlash
    closed = np.vstack([pts, pts[:1]])
    crossings = []
    for p, q in zip(closed[:-1], closed[1:]):
        rp, rq = np.linalg.norm(p), np.linalg.norm(q)
        if (rp - r) * (rq - r) < 0:
            s = (r - rp) / (rq - rp)
            x = p + s * (q - p)
            crossings.append(math.atan2(x[1], x[0]))
    assert len(crossings) == 2 * z
    width = (crossings[1] - crossings[0]) % (2 * math.pi) * r  # first tooth, centred on +x, spans 2 crossings
    assert math.isclose(width, math.pi * m / 2 - backlash, rel_tol=0.02)


def test_retaining_clip_leaves_sideways_only_through_its_opening():
    r_g, c = 0.008, 0.0003
    clip = retaining_clip(r_g, 0.012, 0.0015, c)
    core = cylinder(r_g, -0.01, 0.01, 32)  # the groove's core
    assert (clip ^ core).volume() == 0.0
    away = [(place(clip, t=(-d, 0, 0)) ^ core).volume() for d in np.linspace(0, 0.03, 13)]
    assert max(away) < 1e-15
    assert (place(clip, t=(0.002, 0, 0)) ^ core).volume() > 1e-9


def test_helices_of_one_section_share_their_phase():
    section = lobed_section(0.01, 0.0015, 3, 36)
    lead = 0.03
    a = helical(section, 0.0, 0.010, lead)
    b = helical(section, 0.005, 0.015, lead)
    common = (a ^ b).volume()
    expected = section.area() * 0.005
    assert math.isclose(common, expected, rel_tol=0.01)
    # a section turned by half a lobe is a different thread
    c = helical(section.rotate(60.0), 0.005, 0.015, lead)
    assert (a ^ c).volume() < 0.95 * expected


def test_sliver_flip_keeps_the_surface_closed():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0, 0]], float)  # a, b, c, d, m on ab
    a, b, c, d, mid = range(5)
    tetra = trimesh.Trimesh(v[:4], [[a, c, b], [a, b, d], [a, d, c], [b, c, d]], process=False)
    assert tetra.volume > 0  # outward winding
    faces = np.array([[a, c, mid], [mid, c, b], [a, mid, b], [a, b, d], [a, d, c], [b, c, d]])
    # (a, mid, b) is a zero-area sliver closing the T-junction at mid
    assert list(degenerate_faces(v, faces)) == [2]
    fixed = flip_degenerate_faces(v, faces)
    mesh = trimesh.Trimesh(v, fixed, process=False)
    assert len(degenerate_faces(v, fixed)) == 0
    assert mesh.is_watertight and math.isclose(mesh.volume, 1 / 6)


def test_round_trip_to_manifold():
    solid = cylinder(0.01, 0.0, 0.02) - cylinder(0.004, -0.001, 0.03)
    again = to_manifold(to_trimesh(solid))
    assert math.isclose(again.volume(), solid.volume(), rel_tol=1e-12)
