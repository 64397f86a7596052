"""Flat-pack cabinet: two side panels, a top, a bottom and 0-2 shelves joined by
wooden dowels, with an optional back panel sliding in grooves of the sides.

Local frame: x across (sides at +-x), y depth (front at y = 0), z up. Every
horizontal panel sits between the sides; each of its two end joints has one or
two dowels along x, half in a blind hole of the side, half in the panel's end.
"""

from __future__ import annotations

import numpy as np

from ..primitives import EPS, box, cylinder, difference, place, z_to
from .base import MM, PartList, clearance, uniform_mm


def panel_cabinet(rng: np.random.Generator):
    c = clearance(rng)
    t = uniform_mm(rng, 12, 19)  # panel thickness
    width = uniform_mm(rng, 150, 300)
    depth = uniform_mm(rng, 80, 200)
    height = uniform_mm(rng, 120, 300)
    plinth = uniform_mm(rng, 0, 30)
    per_joint = int(rng.choice([1, 2, 2]))
    n_shelves = int(rng.choice([0, 1, 2])) if per_joint == 1 else int(rng.choice([0, 1]))
    with_back = rng.random() < 0.5
    r = min(uniform_mm(rng, 3, 4), t / 2 - 2 * MM)  # dowel radius
    in_side = min(uniform_mm(rng, 8, 12), t - 4 * MM)  # dowel length inside the side
    in_panel = uniform_mm(rng, 12, 20)
    tb = uniform_mm(rng, 3, 6)  # back panel thickness
    groove = min(uniform_mm(rng, 4, 7), t - 6 * MM)
    y_back = depth - uniform_mm(rng, 6, 12) - tb  # front face of the back panel
    panel_depth = (y_back - c) if with_back else depth
    xi = width / 2 - t  # inner face of a side
    levels = [plinth, height - t]
    if n_shelves:
        gaps = np.sort(rng.uniform(0.25, 0.75, n_shelves)) if n_shelves == 1 else np.array([1 / 3, 2 / 3])
        levels[1:1] = [plinth + t + g * (height - 2 * t - plinth) - t / 2 for g in gaps]
    ys = [panel_depth / 2] if per_joint == 1 else [0.22 * panel_depth, 0.78 * panel_depth]
    joints = [(z + t / 2, y) for z in levels for y in ys]
    # blind holes: along -x into the +x side from its inner face, along +x into the -x side
    side_holes = [place(cylinder(r + c, -EPS, in_side + c, 24), z_to("+x"), (xi, y, z)) for z, y in joints]
    side_holes_mirror = [place(cylinder(r + c, -EPS, in_side + c, 24), z_to("-x"), (-xi, y, z)) for z, y in joints]
    side_plus = box((xi, 0.0, 0.0), (width / 2, depth, height))
    side_minus = box((-width / 2, 0.0, 0.0), (-xi, depth, height))
    if with_back:
        side_plus = side_plus - box((xi - EPS, y_back - c, -EPS), (xi + groove, y_back + tb + c, height + EPS))
        side_minus = side_minus - box((-xi - groove, y_back - c, -EPS), (-xi + EPS, y_back + tb + c, height + EPS))
    side_plus = difference(side_plus, side_holes)
    side_minus = difference(side_minus, side_holes_mirror)
    parts = PartList()
    parts.add(side_minus, "panel")
    parts.add(side_plus, "panel")
    # horizontal panels are shortened by c at each end so they never rub the sides
    xp = xi - c
    for z in levels:
        panel = box((-xp, 0.0, z), (xp, panel_depth, z + t))
        holes = [place(cylinder(r + c, -in_panel - c, EPS, 24), z_to("+x"), (xp, y, z + t / 2)) for y in ys]
        holes += [place(cylinder(r + c, -in_panel - c, EPS, 24), z_to("-x"), (-xp, y, z + t / 2)) for y in ys]
        parts.add(difference(panel, holes), "panel")
    if with_back:
        xb = xi + groove - c
        parts.add(box((-xb, y_back, plinth), (xb, y_back + tb, height)), "panel")
    dowel = cylinder(r, 0.0, in_side + in_panel - c, 24)
    for z, y in joints:
        # dowel tip rests on the side hole's floor; its length leaves a gap c at the panel hole's floor
        parts.add(dowel, "dowel", R=z_to("-x"), t=(xi + in_side + c, y, z))
        parts.add(dowel, "dowel", R=z_to("+x"), t=(-xi - in_side - c, y, z))
    return parts
