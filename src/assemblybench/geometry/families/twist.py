"""Families whose parts must turn to come apart: bayonet caps in L-slots,
threaded plugs and jar lids (a helical thread forces a screw motion), and
quarter-turn fasteners whose cross lug hides under a frame.

Axes are local z. A lug or thread is locked by real geometry: the solid above a
lug blocks a straight pull, and only the turn that lines it up with its slot
(or follows the helix) frees the part.
"""

from __future__ import annotations

import math

import numpy as np
from manifold3d import JoinType

from ..primitives import (
    EPS,
    box,
    cylinder,
    difference,
    helical,
    hex_prism,
    lobed_section,
    place,
    rotation,
    sector,
    union,
    washer,
)
from .base import MM, PartList, clearance, uniform_mm


def bayonet_geometry(rng: np.random.Generator, c: float) -> dict:
    """Dimensions of one bayonet port (shared by the builder and the tests)."""
    ri = uniform_mm(rng, 10, 30)  # bore radius
    lug_w = uniform_mm(rng, 4, 8)
    beta = math.degrees(lug_w / 2 / ri)  # lug half-angle
    delta = math.degrees(c / ri) + 0.5  # angular clearance of the slots
    lo = 2 * beta + delta + 8.0  # the turned lug must leave its own entry slot completely ...
    n_lugs = int(rng.choice([2, 3]))
    if 360.0 / n_lugs - 2 * beta - 2 * delta - 10.0 <= lo:
        n_lugs = 2
    hi = 360.0 / n_lugs - 2 * beta - 2 * delta - 10.0  # ... and must not reach the next entry slot
    alpha = float(rng.uniform(lo, min(hi, 90.0)))
    return dict(
        ri=ri, n_lugs=n_lugs, beta=beta, delta=delta, alpha=alpha,
        lug_h=uniform_mm(rng, 2.5, 5), lug_depth=uniform_mm(rng, 1.5, 3), lug_z=uniform_mm(rng, 3, 8),
        plug_extra=0.3 * ri, flange_r=ri + uniform_mm(rng, 4, 10), flange_t=uniform_mm(rng, 3, 6),
    )


def bayonet_cap(g: dict, c: float):
    """Cap (flange on z = 0 up, plug and lugs below) in its locked pose, and the socket cutter."""
    ri, beta, delta, alpha = g["ri"], g["beta"], g["delta"], g["alpha"]
    z_top = -g["lug_z"]  # lug top
    z_bot = z_top - g["lug_h"]
    plug_depth = g["lug_z"] + g["lug_h"] + g["plug_extra"]
    r_lug = ri + g["lug_depth"]
    cap = cylinder(g["flange_r"], 0.0, g["flange_t"], 48) + cylinder(ri - c, -plug_depth, EPS, 48)
    grip = box((-0.6 * ri, -0.12 * ri, g["flange_t"] - EPS), (0.6 * ri, 0.12 * ri, g["flange_t"] + 0.5 * ri))
    cap = cap + grip
    lugs, cutters = [], []
    for k in range(g["n_lugs"]):
        a = k * 360.0 / g["n_lugs"]  # entry angle; the locked lug sits alpha further on
        lugs.append(sector(ri - c - 1 * MM, r_lug, a + alpha - beta, a + alpha + beta, z_bot, z_top))
        # entry slot from the top face down to the lug channel, then the channel turning by alpha
        cutters.append(sector(ri - EPS, r_lug + c, a - beta - delta, a + beta + delta, z_bot - c, EPS))
        cutters.append(sector(ri - EPS, r_lug + c, a - beta - delta, a + alpha + beta + delta, z_bot - c, z_top + c))
    cap = union([cap] + lugs)
    bore = cylinder(ri, -plug_depth - c, EPS, 48)
    return cap, [bore] + cutters, plug_depth


def bayonet(rng: np.random.Generator):
    """A block with 1-3 bayonet ports, each closed by a cap turned into its L-slots."""
    c = clearance(rng)
    g = bayonet_geometry(rng, c)
    n_ports = int(rng.choice([1, 2, 2, 3, 4]))
    cap, cutters, plug_depth = bayonet_cap(g, c)
    pitch = 2 * g["flange_r"] + uniform_mm(rng, 5, 20)
    n_ports = max(1, min(n_ports, int(0.3 // pitch)))  # the block stays under 30 cm
    xs = [(k - (n_ports - 1) / 2) * pitch for k in range(n_ports)]
    hb = plug_depth + c + uniform_mm(rng, 5, 20)
    half_y = g["flange_r"] + uniform_mm(rng, 3, 15)
    block = box((xs[0] - pitch / 2, -half_y, -hb), (xs[-1] + pitch / 2, half_y, 0.0))
    block = difference(block, [m.translate((x, 0.0, 0.0)) for x in xs for m in cutters])
    parts = PartList()
    parts.add(block, "block")
    for x in xs:
        parts.add(cap, "cap", R=rotation("z", float(rng.choice([0.0, 360.0 / g["n_lugs"]]))), t=(x, 0.0, 0.0))
    return parts


def twist_tube(rng: np.random.Generator):
    """A tube closed at both ends by bayonet caps (a lamp body, a filter housing)."""
    c = clearance(rng)
    g = bayonet_geometry(rng, c)
    cap, cutters, plug_depth = bayonet_cap(g, c)
    r_out = g["flange_r"] - float(rng.uniform(0.0, 0.5)) * (g["flange_r"] - g["ri"] - g["lug_depth"] - c - 2 * MM)
    length = 2 * (plug_depth + c) + uniform_mm(rng, 5, 120)
    body = cylinder(r_out, -length, 0.0, 48)
    flip = np.diag([1.0, -1.0, -1.0])  # the lower port: the same socket turned upside down
    lower = [place(m, flip, (0.0, 0.0, -length)) for m in cutters]
    body = difference(body, cutters + lower + [cylinder(g["ri"] - 2 * MM, -length - EPS, EPS, 48)])
    parts = PartList()
    parts.add(body, "housing")
    turn = 360.0 / g["n_lugs"]  # caps may sit in any of the equivalent lug positions
    parts.add(cap, "cap", R=rotation("z", turn * int(rng.integers(g["n_lugs"]))))
    parts.add(cap, "cap", R=flip @ rotation("z", turn * int(rng.integers(g["n_lugs"]))), t=(0.0, 0.0, -length))
    return parts


def thread_geometry(rng: np.random.Generator, c: float) -> dict:
    """Thread of r(phi) = r_mean + lobe cos(lobes phi) advancing `lead` per turn (a `lobes`-start thread)."""
    r_mean = uniform_mm(rng, 6, 18)
    length = uniform_mm(rng, 8, 20)  # engaged length
    # a coarse lead keeps the twist of the engaged length under ~180 degrees (mesh size)
    lead = max(float(rng.uniform(2.0, 4.0)) * r_mean, 2.0 * length)
    return dict(r_mean=r_mean, lobe=min(uniform_mm(rng, 0.8, 1.6), 0.15 * r_mean), lobes=int(rng.choice([2, 3, 4])),
                lead=lead, length=length)


def threaded(rng: np.random.Generator):
    """A helical multi-start thread: a jar with a screw lid, or a block with 1-2 threaded plugs."""
    c = clearance(rng)
    g = thread_geometry(rng, c)
    r, a, lobes, lead = g["r_mean"], g["lobe"], g["lobes"], g["lead"]
    male = lobed_section(r, a, lobes, segments=10 * lobes)
    female = male.offset(c, JoinType.Miter, 2.0)  # a smooth curve: miter keeps its vertex count
    parts = PartList()
    if rng.random() < 0.5:
        # jar: body, threaded neck (hollow), lid with an internal thread resting on the neck's rim
        neck = g["length"]
        body_h = uniform_mm(rng, 30, 100)
        r_body = r + a + uniform_mm(rng, 6, 20)
        wall = uniform_mm(rng, 2, 4)
        top = body_h + neck
        jar = cylinder(r_body, 0.0, body_h, 48) + helical(male, body_h - EPS, top, lead)
        jar = jar - cylinder(r - a - wall, wall, top + EPS, 48)
        lid_t = uniform_mm(rng, 2, 5)
        skirt = uniform_mm(rng, 2, 4)
        r_lid = r + a + c + skirt
        lid = cylinder(r_lid, body_h + 1 * MM, top + lid_t, 48) - helical(female, body_h + 1 * MM - EPS, top, lead)
        parts.add(jar, "jar")
        parts.add(lid, "lid")
        return parts
    n = int(rng.choice([1, 2, 2]))  # each tapped hole costs ~1,600 triangles of the block
    length = g["length"]
    af = 2 * (r + a) + uniform_mm(rng, 4, 10)
    head_h = uniform_mm(rng, 4, 10)
    with_washer = rng.random() < 0.5
    wt = uniform_mm(rng, 1.5, 3) if with_washer else 0.0
    plug = hex_prism(af, wt, wt + head_h) + helical(male, wt - length, wt + EPS, lead)
    pitch = af * 1.2 + uniform_mm(rng, 5, 20)
    xs = [(k - (n - 1) / 2) * pitch for k in range(n)]
    hb = length + uniform_mm(rng, 5, 20)
    half_y = af / 2 + uniform_mm(rng, 4, 15)
    block = box((xs[0] - pitch / 2, -half_y, -hb), (xs[-1] + pitch / 2, half_y, 0.0))
    # the tapped hole runs a little deeper than the plug and is the same helix, offset by c
    hole = helical(female, wt - length - 2 * MM, EPS, lead)
    block = difference(block, [hole.translate((x, 0.0, 0.0)) for x in xs])
    parts.add(block, "block")
    for x in xs:
        parts.add(plug, "plug", t=(x, 0.0, 0.0))
    if with_washer:
        ring = washer(r + a + c, af / 2 + uniform_mm(rng, 0, 3), wt)
        for x in xs:
            parts.add(ring, "washer", t=(x, 0.0, 0.0))
    return parts


def quarter_turn_geometry(rng: np.random.Generator, c: float) -> dict:
    rs = uniform_mm(rng, 2.5, 5)
    return dict(
        rs=rs, lug_half=rs + c + uniform_mm(rng, 2, 5), lug_w=min(uniform_mm(rng, 2.5, 4), 1.6 * rs),
        lug_h=uniform_mm(rng, 2, 4), t_frame=uniform_mm(rng, 3, 8), t_panel=uniform_mm(rng, 2, 6),
        head_r=rs + uniform_mm(rng, 5, 8), head_h=uniform_mm(rng, 3, 6),
    )


def quarter_turn_parts(g: dict, c: float):
    """(fastener in its locked pose, hole cutter) for frame z in [-t_frame, 0], panel z in [0, t_panel]."""
    rs, lh, lw, h = g["rs"], g["lug_half"], g["lug_w"], g["lug_h"]
    z_lug_top = -g["t_frame"] - c
    shank = cylinder(rs, z_lug_top - h, g["t_panel"] + EPS, 24)
    head = cylinder(g["head_r"], g["t_panel"], g["t_panel"] + g["head_h"], 32)
    head = head - box((-0.7 * g["head_r"], -0.6 * MM, g["t_panel"] + 0.5 * g["head_h"]),
                      (0.7 * g["head_r"], 0.6 * MM, g["t_panel"] + g["head_h"] + EPS))  # screwdriver slot
    lug = box((-lw / 2, -lh, z_lug_top - h), (lw / 2, lh, z_lug_top))  # locked: across the slot (along y)
    fastener = union([shank, head, lug])
    # the hole: round for the shank, slotted along x so the unlocked lug passes
    cutter = cylinder(rs + c, -10.0, 10.0, 24) + box((-lh - c, -lw / 2 - c, -10.0), (lh + c, lw / 2 + c, 10.0))
    return fastener, cutter


def quarter_turn(rng: np.random.Generator):
    """A panel on a raised frame held by 2 or 4 quarter-turn fasteners."""
    c = clearance(rng)
    g = quarter_turn_geometry(rng, c)
    fastener, cutter = quarter_turn_parts(g, c)
    n = int(rng.choice([2, 2, 4]))
    sx, sy = uniform_mm(rng, 60, 200), uniform_mm(rng, 40, 150)
    foot_w = uniform_mm(rng, 6, 12)
    sweep = math.hypot(g["lug_half"], g["lug_w"] / 2) + c  # the lug's reach while it turns under the frame
    margin = max(g["head_r"] + uniform_mm(rng, 3, 10), foot_w + sweep + 2 * MM)
    apart = 2 * g["head_r"] + 4 * MM  # neighbouring heads stay apart
    sx, sy = max(sx, 2 * margin + apart), max(sy, 2 * margin + (apart if n == 4 else 0.0))
    if n == 2:
        xy = [(-sx / 2 + margin, 0.0), (sx / 2 - margin, 0.0)]
    else:
        xy = [(sgx * (sx / 2 - margin), sgy * (sy / 2 - margin)) for sgx in (-1, 1) for sgy in (-1, 1)]
    tf, tp = g["t_frame"], g["t_panel"]
    foot_h = g["lug_h"] + c + uniform_mm(rng, 5, 20)
    frame = box((-sx / 2, -sy / 2, -tf), (sx / 2, sy / 2, 0.0))
    feet = [box((-sx / 2, -sy / 2, -tf - foot_h), (-sx / 2 + foot_w, sy / 2, -tf + EPS)),
            box((sx / 2 - foot_w, -sy / 2, -tf - foot_h), (sx / 2, sy / 2, -tf + EPS))]
    frame = union([frame] + feet)
    cut = [cutter.translate((x, y, 0.0)) for x, y in xy]
    frame = difference(frame, cut)
    inset = float(rng.uniform(0.0, 0.5)) * (margin - g["head_r"])  # the heads still bear on the panel
    panel = difference(box((-sx / 2 + inset, -sy / 2 + inset, 0.0), (sx / 2 - inset, sy / 2 - inset, tp)), cut)
    parts = PartList()
    parts.add(frame, "frame")
    parts.add(panel, "panel")
    for x, y in xy:
        parts.add(fastener, "fastener", t=(x, y, 0.0))
    return parts
