"""Families built on straight profiles along local x: angle brackets bolted to a
T-slot rail through T-nuts, and dovetail rails with sliders behind end plates.

A profile open at its ends lets a captured part (T-nut, slider) leave only by a
long slide along x; the dovetail and the T-slot's lips block every lift.
"""

from __future__ import annotations

import numpy as np

from ..primitives import EPS, box, cap_screw, cylinder, difference, dovetail_yz, place, prism_x, rotation, z_to
from .base import MM, PartList, clearance, uniform_mm


def brackets_on_rail(rng: np.random.Generator):
    """T-slot rail with 1-3 angle brackets, each held by a cap screw in a T-nut."""
    c = clearance(rng)
    s = uniform_mm(rng, 20, 45)  # rail section side
    d = float(rng.choice([4.0, 5.0, 6.0])) * MM
    wo = d + 2 * c + uniform_mm(rng, 0.5, 2.0)  # slot opening
    lip = max(uniform_mm(rng, 2, 4), 0.1 * s)
    wc = min(wo + uniform_mm(rng, 4, 8), s - 6 * MM)  # cavity width
    hc = min(uniform_mm(rng, 4, 8), s - lip - 5 * MM)  # cavity height
    top = s
    profile = np.array([(-s / 2, 0.0), (s / 2, 0.0), (s / 2, top), (wo / 2, top), (wo / 2, top - lip),
                        (wc / 2, top - lip), (wc / 2, top - lip - hc), (-wc / 2, top - lip - hc),
                        (-wc / 2, top - lip), (-wo / 2, top - lip), (-wo / 2, top), (-s / 2, top)])
    n = int(rng.choice([1, 2, 2, 3]))
    lb = uniform_mm(rng, 25, 50)  # bracket length along the rail
    length = n * (lb + uniform_mm(rng, 10, 40)) + uniform_mm(rng, 20, 80)
    rail = prism_x(profile, -length / 2, length / 2)
    # T-nut: pulled up against the lips, clear of the cavity's floor and sides
    nut_h = hc - c
    nut_l = min(uniform_mm(rng, 10, 20), lb)
    tnut = box((-nut_l / 2, -wc / 2 + c, top - lip - nut_h), (nut_l / 2, wc / 2 - c, top - lip))
    tnut = tnut - cylinder(d / 2 + c, top - lip - nut_h - EPS, top - lip + EPS, 24)
    tb = uniform_mm(rng, 3, 6)
    wb = max(s * float(rng.uniform(0.8, 1.5)), 2.5 * d)
    hb = uniform_mm(rng, 20, 60)
    # angle bracket: a foot on the rail's top face and an upright at the foot's +x end
    foot_len = lb
    bracket = box((-foot_len / 2, -wb / 2, top), (foot_len / 2, wb / 2, top + tb))
    bracket = bracket + box((foot_len / 2 - tb, -wb / 2, top + tb - EPS), (foot_len / 2, wb / 2, top + hb))
    hole_x = -tb / 2  # the screw's axis, in the middle of the foot's free length
    bracket = bracket - cylinder(d / 2 + c, top - EPS, top + tb + EPS, 24).translate((hole_x, 0.0, 0.0))
    screw = cap_screw(d, tb + lip + 0.8 * nut_h)
    pitch = length / n
    parts = PartList()
    parts.add(rail, "rail")
    xs = [-length / 2 + pitch * (k + 0.5) for k in range(n)]
    flips = [bool(rng.random() < 0.5) for _ in range(n)]
    for x, flip in zip(xs, flips):
        R = rotation("z", 180.0) if flip else None
        # the turned bracket's hole lands at -hole_x: shift either way so the hole sits over the T-nut
        parts.add(bracket, "bracket", R=R, t=(x + hole_x if flip else x - hole_x, 0.0, 0.0))
    for x in xs:
        parts.add(screw, "screw", t=(x, 0.0, top + tb))
    for x in xs:
        parts.add(tnut, "t-nut", t=(x, 0.0, 0.0))
    return parts


def rail_slider(rng: np.random.Generator):
    """Dovetail rail with 1-2 sliders; end plates screwed to the rail's ends close it (0-2 of them)."""
    c = clearance(rng)
    wbar = uniform_mm(rng, 25, 60)
    hbar = uniform_mm(rng, 8, 20)
    w_bot = wbar * float(rng.uniform(0.35, 0.55))
    slope = float(rng.uniform(0.4, 0.8))  # flank run per rise: 22-39 degrees from vertical
    ch = c * float(np.sqrt(1 + slope**2))  # horizontal offset of the slider's flanks: a normal gap of c
    # the overhang must exceed the flank gap by a margin, or the slider could lift off
    hd = max(uniform_mm(rng, 5, 12), (ch + 1.5 * MM) / slope)
    w_top = w_bot + 2 * hd * slope
    n = int(rng.choice([1, 1, 2]))
    ls = uniform_mm(rng, 30, 70)
    length = max(uniform_mm(rng, 120, 300), (n + 1.5) * ls)
    profile = np.array([(-wbar / 2, 0.0), (wbar / 2, 0.0), (wbar / 2, hbar), (w_bot / 2, hbar),
                        (w_top / 2, hbar + hd), (-w_top / 2, hbar + hd), (-w_bot / 2, hbar), (-wbar / 2, hbar)])
    rail = prism_x(profile, -length / 2, length / 2)
    # slider: its channel ceiling rests on the dovetail's top; flanks and bottom keep a gap >= c
    ws = max(wbar * float(rng.uniform(0.8, 1.1)), w_top + 2 * c + uniform_mm(rng, 8, 16))
    ts = uniform_mm(rng, 6, 15)
    channel = dovetail_yz(w_top + 2 * ch, w_bot + 2 * ch, hbar, hbar + hd)
    slider = box((0.0, -ws / 2, hbar + c), (ls, ws / 2, hbar + hd + ts)) - prism_x(channel, -EPS, ls + EPS)
    gap = uniform_mm(rng, 0, 30)
    span = n * ls + (n - 1) * gap
    x0 = -span / 2 + float(rng.uniform(-0.2, 0.2)) * (length - span)
    n_ends = int(rng.choice([0, 1, 1, 2]))
    ends = (1, -1)[:n_ends]
    te = uniform_mm(rng, 4, 8)
    d = float(rng.choice([3.0, 4.0, 5.0])) * MM
    zs = hbar / 2
    ys = [-wbar / 2 + 1.5 * d + 1 * MM, wbar / 2 - 1.5 * d - 1 * MM]
    depth = min(2.5 * d, 0.3 * length)
    plate = box((0.0, -wbar / 2, 0.0), (te, wbar / 2, hbar + hd + ts))
    plate = difference(plate, [place(cylinder(d / 2 + c, -EPS, te + EPS, 24), z_to("+x"), (0.0, y, zs)) for y in ys])
    # tapped holes in the rail's end faces, pointing into the rail
    rail = difference(rail, [place(cylinder(d / 2 + c, -depth, EPS, 24), z_to("+x" if sgn > 0 else "-x"),
                                   (sgn * length / 2, y, zs)) for sgn in ends for y in ys])
    screw = cap_screw(d, te + depth - 0.5 * MM)
    parts = PartList()
    parts.add(rail, "rail")
    for k in range(n):
        parts.add(slider, "slider", t=(x0 + k * (ls + gap), 0.0, 0.0))
    for sgn in ends:
        parts.add(plate, "end plate", R=rotation("z", 180.0) if sgn < 0 else None, t=(sgn * length / 2, 0.0, 0.0))
        for y in ys:
            parts.add(screw, "screw", R=z_to("+x" if sgn > 0 else "-x"), t=(sgn * (length / 2 + te), y, zs))
    return parts
