"""Families held together by straight fasteners: bolted plate stacks, dowelled
blocks, housings with screwed lids and bolted flange couplings.

All are built with z up; a fastener's bearing face sits exactly on the face it
clamps (touching), its shank runs in a hole with the assembly's radial clearance.
"""

from __future__ import annotations

import math

import numpy as np

from ..primitives import (
    EPS,
    box,
    cap_screw,
    cylinder,
    difference,
    hex_bolt,
    nut,
    plate_with_holes,
    rotation,
    washer,
)
from .base import MM, PartList, clearance, uniform_mm

BOLT_SIZES_MM = (4.0, 5.0, 6.0, 8.0, 10.0)


def _bolt_pattern(rng, sx, sy, margin, count):
    """Hole centres: 2 (diagonal or in a row), 3 (row) or 4/6 (grid) inside a sx x sy rectangle."""
    hx, hy = sx / 2 - margin, sy / 2 - margin
    if count == 2:
        return [(-hx, -hy), (hx, hy)] if rng.random() < 0.5 else [(-hx, 0.0), (hx, 0.0)]
    if count == 3:
        return [(-hx, 0.0), (0.0, 0.0), (hx, 0.0)]
    if count == 4:
        return [(-hx, -hy), (hx, -hy), (-hx, hy), (hx, hy)]
    return [(x, y) for y in (-hy, hy) for x in (-hx, 0.0, hx)]


def bolted_plates(rng: np.random.Generator):
    """2-3 plates clamped by hex bolts with nuts and optional washers."""
    c = clearance(rng)
    d = float(rng.choice(BOLT_SIZES_MM)) * MM
    n_plates = int(rng.choice([2, 2, 3]))
    n_bolts = int(rng.choice([2, 2, 3, 4, 4]))
    head_washer = rng.random() < 0.4
    nut_washer = rng.random() < 0.3
    margin = 2.2 * d
    sx = max(uniform_mm(rng, 50, 200), 6 * margin)
    sy = max(uniform_mm(rng, 30, 120), 3 * margin)
    holes = _bolt_pattern(rng, sx, sy, margin, n_bolts)
    parts = PartList()
    z = 0.0
    for _ in range(n_plates):
        t = uniform_mm(rng, 4, 14)
        parts.add(plate_with_holes(sx, sy, z - t, z, holes, d / 2 + c), "plate")
        z -= t
    bottom = z
    wt, w_out = 0.18 * d, 1.0 * d
    nut_h = 0.8 * d
    top = 0.0
    z_head = top + (wt if head_washer else 0.0)
    z_nut = bottom - (wt if nut_washer else 0.0)
    length = z_head - z_nut + nut_h + float(rng.uniform(0.3, 1.5)) * d
    bolt = hex_bolt(d, length)
    the_nut = nut(d / 2 + c, 1.6 * d, nut_h)
    the_washer = washer(d / 2 + c, w_out, wt)
    for x, y in holes:
        parts.add(bolt, "hex bolt", t=(x, y, z_head))
    if head_washer:
        for x, y in holes:
            parts.add(the_washer, "washer", t=(x, y, top))
    if nut_washer:
        for x, y in holes:
            parts.add(the_washer, "washer", t=(x, y, bottom - wt))
    for x, y in holes:
        parts.add(the_nut, "nut", t=(x, y, z_nut - nut_h))
    return parts


def dowel_blocks(rng: np.random.Generator):
    """Two blocks located by 2-4 dowel pins and optionally held by cap screws."""
    c = clearance(rng)
    r = uniform_mm(rng, 2, 5)
    sx, sy = uniform_mm(rng, 50, 160), uniform_mm(rng, 40, 100)
    h1, h2 = uniform_mm(rng, 25, 60), uniform_mm(rng, 15, 40)
    d1 = min(float(rng.uniform(2.0, 4.0)) * 2 * r, 0.7 * h1)  # dowel depth in the base
    d2 = min(float(rng.uniform(1.5, 3.0)) * 2 * r, 0.7 * h2)
    through = rng.random() < 0.4  # top block drilled through: the dowels can also leave upward
    n_dowels = int(rng.choice([2, 2, 3, 4]))
    n_screws = int(rng.choice([0, 2, 2]))
    mx, my = 0.15 * sx + 2 * r, 0.2 * sy + 2 * r
    corners = [(-sx / 2 + mx, -sy / 2 + my), (sx / 2 - mx, sy / 2 - my),
               (sx / 2 - mx, -sy / 2 + my), (-sx / 2 + mx, sy / 2 - my)][:n_dowels]
    # on a narrow block the corner holes run into each other: keep only those with a wall between
    dowel_xy = []
    for xy in corners:
        if all(np.hypot(xy[0] - x, xy[1] - y) > 2 * (r + c) + 2 * MM for x, y in dowel_xy):
            dowel_xy.append(xy)
    ds = float(rng.choice([4.0, 5.0, 6.0])) * MM
    screw_xy = [(0.0, -sy / 2 + 2 * ds), (0.0, sy / 2 - 2 * ds)][:n_screws]
    screw_depth = min(2.0 * ds, 0.6 * h1)
    base_cut = [cylinder(r + c, -d1, EPS, 24).translate((x, y, 0.0)) for x, y in dowel_xy]
    base_cut += [cylinder(ds / 2 + c, -screw_depth - c, EPS, 24).translate((x, y, 0.0)) for x, y in screw_xy]
    top_cut = [cylinder(r + c, -EPS, (h2 + EPS) if through else d2 + c, 24).translate((x, y, 0.0))
               for x, y in dowel_xy]
    top_cut += [cylinder(ds / 2 + c, -EPS, h2 + EPS, 24).translate((x, y, 0.0)) for x, y in screw_xy]
    parts = PartList()
    parts.add(difference(box((-sx / 2, -sy / 2, -h1), (sx / 2, sy / 2, 0.0)), base_cut), "block")
    top_w = sx * float(rng.uniform(0.6, 1.0))
    top_w = max(top_w, 2 * (sx / 2 - mx + 2 * r))
    parts.add(difference(box((-top_w / 2, -sy / 2, 0.0), (top_w / 2, sy / 2, h2)), top_cut), "block")
    dowel = cylinder(r, -d1, d2, 24)  # rests on the base hole's floor
    for x, y in dowel_xy:
        parts.add(dowel, "dowel", t=(x, y, 0.0))
    screw = cap_screw(ds, h2 + screw_depth)
    for x, y in screw_xy:
        parts.add(screw, "screw", t=(x, y, h2))
    return parts


def housing_lid(rng: np.random.Generator):
    """Open box housing with corner posts, a lid with a locating lip, 4 or 6 screws, maybe a block inside."""
    c = clearance(rng)
    ds = float(rng.choice([3.0, 4.0, 5.0])) * MM
    wall = max(uniform_mm(rng, 2.5, 6), 0.8 * ds)
    post = 3.0 * ds  # square corner post
    sx, sy = uniform_mm(rng, 70, 220), uniform_mm(rng, 50, 160)
    h = uniform_mm(rng, 30, 120)
    floor = wall
    six = sx > 120 * MM and rng.random() < 0.5
    ix, iy = sx / 2 - wall, sy / 2 - wall  # inner half sizes
    post_centres = [(sgx * (ix - post / 2), sgy * (iy - post / 2)) for sgy in (-1, 1) for sgx in (-1, 1)]
    if six:
        post_centres += [(0.0, -(iy - post / 2)), (0.0, iy - post / 2)]
    housing = box((-sx / 2, -sy / 2, 0.0), (sx / 2, sy / 2, h)) - box((-ix, -iy, floor), (ix, iy, h + EPS))
    for x, y in post_centres:
        # a post reaches EPS into the walls (and floor) it stands against, so the union is one body
        ex = np.sign(x) * EPS
        ey = np.sign(y) * EPS
        lo = (x - post / 2 + min(ex, 0.0), y - post / 2 + min(ey, 0.0), floor - EPS)
        hi = (x + post / 2 + max(ex, 0.0), y + post / 2 + max(ey, 0.0), h)
        housing = housing + box(lo, hi)
    depth = min(2.5 * ds, h - floor - 2 * MM)
    housing = difference(housing, [cylinder(ds / 2 + c, h - depth, h + EPS, 24).translate((x, y, 0.0))
                                   for x, y in post_centres])
    tl = uniform_mm(rng, 3, 8)
    lid = plate_with_holes(sx, sy, h, h + tl, post_centres, ds / 2 + c)
    lip_h = 0.0
    if rng.random() < 0.6:
        # a locating lip inside the opening, notched around the posts
        lip_h = min(uniform_mm(rng, 2, 6), h - floor - 5 * MM)
        lip = box((-ix + c, -iy + c, h - lip_h), (ix - c, iy - c, h + EPS))
        notches = [box((x - post / 2 - c, y - post / 2 - c, h - lip_h - EPS), (x + post / 2 + c, y + post / 2 + c, h + 2 * EPS))
                   for x, y in post_centres]
        lid = lid + difference(lip, notches)
    parts = PartList()
    parts.add(housing, "housing")
    parts.add(lid, "lid")
    screw = cap_screw(ds, tl + depth - 0.5 * MM)
    for x, y in post_centres:
        parts.add(screw, "screw", t=(x, y, h + tl))
    if rng.random() < 0.5:
        # a loose block inside (a board or a motor), clear of the posts and the lip
        bx = ix - post - 2 * c
        by = iy - (post if six else 0.0) - 2 * c
        bh = min(uniform_mm(rng, 5, 40), h - floor - lip_h - 2 * MM)
        parts.add(box((-bx * 0.8, -by * 0.8, floor), (bx * 0.8, by * 0.8, floor + bh)), "block")
    return parts


def flange_coupling(rng: np.random.Generator):
    """Two flanged hubs with a spigot register, a bolt circle of 3-6 bolts (nuts or tapped holes), maybe shafts."""
    c = clearance(rng)
    rs = uniform_mm(rng, 6, 20)  # shaft radius
    r_hub = rs + uniform_mm(rng, 5, 12)
    n = int(rng.choice([3, 4, 4, 6]))
    d = float(rng.choice([5.0, 6.0, 8.0])) * MM
    with_nuts = rng.random() < 0.5
    af = 1.6 * d
    r_bc = r_hub + 1.2 * af + c
    r_f = r_bc + 1.2 * af
    tf = max(uniform_mm(rng, 8, 18), 1.2 * d)
    lh = uniform_mm(rng, 15, 45)
    sp = uniform_mm(rng, 2, 4)  # spigot height
    r_sp = r_hub + 0.3 * (r_bc - af / 2 - r_hub)
    holes = [(r_bc * math.cos(2 * math.pi * k / n), r_bc * math.sin(2 * math.pi * k / n)) for k in range(n)]
    hole_cut = [cylinder(d / 2 + c, -tf - lh - EPS, tf + lh + EPS, 24).translate((x, y, 0.0)) for x, y in holes]
    bore = cylinder(rs + c, -tf - lh - 1.0, tf + lh + 1.0, 32)
    # lower flange: hub below, spigot above z = 0
    a = cylinder(r_f, -tf, 0.0, 48) + cylinder(r_hub, -tf - lh, -tf + EPS, 32) + cylinder(r_sp, -EPS, sp, 48)
    b = cylinder(r_f, 0.0, tf, 48) + cylinder(r_hub, tf - EPS, tf + lh, 32)
    b = b - cylinder(r_sp + c, -EPS, sp + c, 48)
    a = difference(a, [bore] + hole_cut)
    if with_nuts:
        b = difference(b, [bore] + hole_cut)
    else:
        # tapped blind holes in the upper flange: bolts come from below
        b = difference(b, [bore] + [cylinder(d / 2 + c, -EPS, 0.8 * tf, 24).translate((x, y, 0.0)) for x, y in holes])
    parts = PartList()
    parts.add(a, "flange")
    parts.add(b, "flange")
    flip = rotation("x", 180)
    if with_nuts:
        nut_h = 0.8 * d
        bolt = hex_bolt(d, 2 * tf + nut_h + float(rng.uniform(0.3, 1.0)) * d)
        the_nut = nut(d / 2 + c, af, nut_h)
        for x, y in holes:
            parts.add(bolt, "hex bolt", t=(x, y, tf))
        for x, y in holes:
            parts.add(the_nut, "nut", t=(x, y, -tf - nut_h))
    else:
        bolt = hex_bolt(d, tf + 0.8 * tf - 0.5 * MM)
        for x, y in holes:
            parts.add(bolt, "hex bolt", R=flip, t=(x, y, -tf))
    if rng.random() < 0.5:
        ls = uniform_mm(rng, 30, 90)
        gap = uniform_mm(rng, 1, 3)
        parts.add(cylinder(rs, -tf - lh - ls, -gap, 32), "shaft")
        parts.add(cylinder(rs, gap, tf + lh + ls, 32), "shaft")
    return parts
