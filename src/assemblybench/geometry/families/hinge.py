"""Butt hinge: two leaves with interleaved knuckles on a headed pin, optionally
screwed to two blocks (a door and its frame).

The pin's axis is local z; leaf A lies on the -y side, leaf B on +y, both as
plates of thickness t in x around the axis. Knuckles of the two leaves are
separated by an axial gap, so once the pin is out leaf B slides off along +y.
"""

from __future__ import annotations

import numpy as np

from ..primitives import EPS, box, cap_screw, cylinder, difference, place, union, z_to
from .base import MM, PartList, clearance, uniform_mm


def hinge(rng: np.random.Generator):
    c = clearance(rng)
    rp = uniform_mm(rng, 2, 5)  # pin radius
    rk = rp + c + uniform_mm(rng, 1.5, 4)  # knuckle outer radius
    t = min(uniform_mm(rng, 2, 5), 1.6 * rk)  # leaf thickness
    n_k = int(rng.choice([3, 4, 5]))
    length = uniform_mm(rng, 40, 140)
    w = uniform_mm(rng, 20, 60)  # leaf width beyond the knuckle
    gap = c
    seg = (length - (n_k - 1) * gap) / n_k
    z_ranges = [(k * (seg + gap), k * (seg + gap) + seg) for k in range(n_k)]
    pin_bore = cylinder(rp + c, -EPS, length + EPS, 32)
    leaves = []
    for side in (-1, 1):
        # one plate from the axis outward; the other leaf's knuckles (and a clearance c) are cut away
        plate = box((-t / 2, min(0.0, side * (rk + c + w)), 0.0), (t / 2, max(0.0, side * (rk + c + w)), length))
        own = [zr for k, zr in enumerate(z_ranges) if (k % 2 == 0) == (side < 0)]
        other = [zr for k, zr in enumerate(z_ranges) if (k % 2 == 0) != (side < 0)]
        leaf = union([plate] + [cylinder(rk, z0, z1, 32) for z0, z1 in own])
        leaf = difference(leaf, [pin_bore] + [cylinder(rk + c, z0, z1, 32) for z0, z1 in other])
        leaves.append(leaf)
    head_h = uniform_mm(rng, 1.5, 3)
    pin = cylinder(rp, 0.0, length + EPS, 24) + cylinder(rk, length, length + head_h, 24)
    mounted = rng.random() < 0.5
    parts = PartList()
    if mounted:
        ds = float(rng.choice([3.0, 4.0])) * MM
        bt = uniform_mm(rng, 10, 25)
        ys = [rk + c + 0.3 * w, rk + c + 0.75 * w]
        zs = [0.2 * length, 0.8 * length]
        holes = [(sgn * y, z) for sgn in (-1, 1) for y, z in zip(ys, zs)]
        cut = [place(cylinder(ds / 2 + c, -t / 2 - EPS, t / 2 + EPS, 24), z_to("+x"), (0.0, y, z)) for y, z in holes]
        leaves = [difference(leaf, cut) for leaf in leaves]
        depth = min(2.5 * ds, bt - 2 * MM)
        for sgn in (-1, 1):
            blk = box((-t / 2 - bt, min(sgn * (rk + c), sgn * (rk + c + w + 10 * MM)), -10 * MM),
                      (-t / 2, max(sgn * (rk + c), sgn * (rk + c + w + 10 * MM)), length + 10 * MM))
            blk = difference(blk, [place(cylinder(ds / 2 + c, -depth, EPS, 24), z_to("+x"), (-t / 2, y, z))
                                   for y, z in holes if np.sign(y) == sgn])
            parts.add(blk, "block")
    parts.add(leaves[0], "hinge leaf")
    parts.add(leaves[1], "hinge leaf")
    parts.add(pin, "pin")
    if mounted:
        screw = cap_screw(ds, t + depth - 0.5 * MM)
        for y, z in holes:
            parts.add(screw, "screw", R=z_to("+x"), t=(t / 2, y, z))
    return parts
