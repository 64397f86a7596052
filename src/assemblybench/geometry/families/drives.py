"""Families of rotating machine elements: a shaft in bearings held by retaining
rings, spur-gear trains on shafts, and wheels or pulleys on axles in a fork.

Round parts run along local z. Retaining rings are open clips whose opening is
wider than the groove's core, so they come off sideways by a plain translation.
"""

from __future__ import annotations

import math

import numpy as np
from manifold3d import CrossSection, Manifold

from ..primitives import EPS, box, cylinder, difference, rotation, spur_gear, tube, union
from .base import MM, PartList, clearance, uniform_mm


def retaining_clip(r_groove: float, r_out: float, thickness: float, c: float) -> Manifold:
    """Open clip for a shaft groove of core radius r_groove, opening toward +x, z in [0, thickness]."""
    ring = tube(r_groove + c, r_out, 0.0, thickness, 32)
    return ring - box((0.0, -(r_groove + c), -EPS), (r_out + EPS, r_groove + c, thickness + EPS))


def shaft_bearings(rng: np.random.Generator):
    """Housing with a stepped bore, two bearings, a grooved shaft held by one or two clips."""
    c = clearance(rng)
    rs = uniform_mm(rng, 5, 15)
    bw = max(uniform_mm(rng, 6, 16), 0.8 * rs)  # bearing width
    r_bo = rs + c + uniform_mm(rng, 4, 10)  # bearing outer radius
    r_bore = r_bo + c
    length = max(uniform_mm(rng, 40, 120), 2 * bw + 10 * MM)
    wall = uniform_mm(rng, 6, 15)
    half = r_bore + wall
    base_h = uniform_mm(rng, 0, 10)
    housing = box((-half, -half - base_h, 0.0), (half, half, length))
    # through bore, larger at both ends where the bearings sit against shoulders
    housing = difference(housing, [cylinder(r_bore - 2.5 * MM, -EPS, length + EPS, 48),
                                   cylinder(r_bore, -EPS, bw, 48), cylinder(r_bore, length - bw, length + EPS, 48)])
    if base_h > 5 * MM:  # a pillow block: mounting foot below
        housing = housing + box((-half - 2 * wall, -half - base_h, 0.0), (half + 2 * wall, -half - base_h + wall, length))
    bearing = tube(rs + c, r_bo, 0.0, bw, 32) - tube(rs + c + 0.35 * (r_bo - rs), rs + c + 0.65 * (r_bo - rs), bw - 0.5 * MM, bw + EPS, 32)
    ring_t = uniform_mm(rng, 1.0, 2.0)
    depth = min(uniform_mm(rng, 0.5, 1.2), 0.2 * rs)
    r_g = rs - depth
    r_ring = rs + min(uniform_mm(rng, 2, 4), r_bo - rs - c - 0.5 * MM)
    clip = retaining_clip(r_g, r_ring, ring_t, c)
    collar = rng.random() < 0.4  # one end a shoulder instead of a clip: the shaft leaves one way only
    ext_lo, ext_hi = uniform_mm(rng, 5, 40), uniform_mm(rng, 5, 40)
    shaft = cylinder(rs, -ext_lo, length + ext_hi, 32)
    grooves = [tube(r_g, rs + 1 * MM, length - c, length + ring_t + c, 32)]
    if collar:
        shaft = shaft + tube(rs - EPS, r_ring, -ring_t, 0.0, 32)
    else:
        grooves.append(tube(r_g, rs + 1 * MM, -ring_t - c, c, 32))
    shaft = difference(shaft, grooves)
    parts = PartList()
    parts.add(housing, "housing")
    flip = np.diag([1.0, -1.0, -1.0])
    parts.add(bearing, "bearing")
    parts.add(bearing, "bearing", R=flip, t=(0.0, 0.0, length))
    parts.add(shaft, "shaft")
    yaw = 90.0 * int(rng.integers(4))  # opening toward a box axis: the clip leaves along it
    parts.add(clip, "retaining ring", R=rotation("z", yaw), t=(0.0, 0.0, length))
    if not collar:
        parts.add(clip, "retaining ring", R=rotation("z", yaw + 180) @ flip)
    return parts


def _mesh_phase(phi_i: float, z_i: int, r_i: float, z_j: int, r_j: float, psi: float) -> float:
    """Rotation of gear j (teeth at phi_j + k 2 pi / z_j) that meshes with gear i along direction psi.

    Gear i's nearest tooth sits Delta = wrap(phi_i - psi) from the line of
    centres (arc r_i Delta at the pitch point); gear j, whose surface runs the
    other way there, needs a gap at that arc, i.e. a tooth half a circular pitch p
    further: phi_j = psi + pi - (r_i Delta + p / 2) / r_j.
    """
    step = 2 * math.pi / z_i
    delta = (phi_i - psi + step / 2) % step - step / 2
    p = 2 * math.pi * r_i / z_i
    return psi + math.pi - (r_i * delta + p / 2) / r_j


def gear_train(rng: np.random.Generator):
    """Base plate, 2-4 shafts in blind holes, meshing spur gears resting on the plate."""
    c = clearance(rng)
    m = float(rng.choice([1.0, 1.25, 1.5, 2.0, 2.5])) * MM
    n = int(rng.choice([2, 2, 3, 3, 4]))
    width = max(uniform_mm(rng, 6, 20), 4 * m)
    backlash = 0.06 * m
    extra_centre = 0.03 * m  # a little more than the theoretical centre distance
    for _attempt in range(20):
        teeth = [int(rng.integers(14, 40)) for _ in range(n)]
        centres = [np.zeros(2)]
        angles = [0.0]
        psi = float(rng.uniform(0, 2 * math.pi))
        ok = True
        for i in range(1, n):
            psi = psi + float(rng.uniform(-1.0, 1.0))
            a = m * (teeth[i - 1] + teeth[i]) / 2 + extra_centre
            centres.append(centres[-1] + a * np.array([math.cos(psi), math.sin(psi)]))
            angles.append(psi)
            for j in range(i - 1):  # non-neighbours must clear tip circles
                if np.linalg.norm(centres[i] - centres[j]) < m * (teeth[i] + teeth[j]) / 2 + 2 * m + 2 * MM:
                    ok = False
        if ok:
            break
    else:
        raise RuntimeError("gear_train: no collision-free layout found in 20 tries")
    radii = [m * z / 2 for z in teeth]
    phases = [0.0]
    for i in range(1, n):
        phases.append(_mesh_phase(phases[i - 1], teeth[i - 1], radii[i - 1], teeth[i], radii[i], angles[i]))
    rs = min(uniform_mm(rng, 3, 6), 0.5 * (radii[int(np.argmin(radii))] - 1.25 * m) - 1 * MM)
    pts = np.array(centres)
    lo = pts.min(0) - max(radii) - 2 * m - 5 * MM
    hi = pts.max(0) + max(radii) + 2 * m + 5 * MM
    tp = uniform_mm(rng, 8, 16)
    hole_d = 0.7 * tp
    plate = box((lo[0], lo[1], -tp), (hi[0], hi[1], 0.0))
    plate = difference(plate, [cylinder(rs + c, -hole_d, EPS, 32).translate((x, y, 0.0)) for x, y in centres])
    parts = PartList()
    parts.add(plate, "base plate")
    hub_h = uniform_mm(rng, 0, 8)
    shaft_len = hole_d + width + hub_h + uniform_mm(rng, 3, 20)
    shaft = cylinder(rs, -hole_d, shaft_len - hole_d, 32)
    for x, y in centres:
        parts.add(shaft, "shaft", t=(x, y, 0.0))
    cache = {}
    for (x, y), z, phase in zip(centres, teeth, phases):
        if z not in cache:  # equal tooth counts give identical gears
            hub_r = rs + c + max(3 * MM, 2 * m)
            cache[z] = spur_gear(m, z, width, rs + c, backlash, hub_r if hub_h > 0 else None, hub_h)
        parts.add(cache[z], "gear", R=rotation("z", math.degrees(phase)), t=(x, y, 0.0))
    return parts


def _wheel(rng, r_w: float, w: float, bore_r: float, hub_r: float, pulley: bool) -> tuple[Manifold, str]:
    """Revolved wheel (rim, web, hub) or V-groove pulley, z in [0, w], axis z."""
    if pulley:
        g = min(0.35 * w, 0.25 * (r_w - hub_r))
        prof = [(bore_r, 0.0), (r_w, 0.0), (r_w, 0.15 * w), (r_w - g, 0.5 * w), (r_w, 0.85 * w), (r_w, w), (bore_r, w)]
        kind = "pulley"
    else:
        web = 0.3 * w
        rim_in = hub_r + 0.6 * (r_w - hub_r)
        prof = [(bore_r, 0.0), (hub_r, 0.0), (hub_r, 0.5 * w - web / 2), (rim_in, 0.5 * w - web / 2), (rim_in, 0.0),
                (r_w, 0.0), (r_w, w), (rim_in, w), (rim_in, 0.5 * w + web / 2), (hub_r, 0.5 * w + web / 2),
                (hub_r, w), (bore_r, w)]
        kind = "wheel"
    solid = Manifold.revolve(CrossSection([np.array(prof)]), 48)
    return solid, kind


def wheel_axle(rng: np.random.Generator):
    """Fork bracket, an axle (headed or capped at both ends), spacer washers, a wheel or pulley, end caps."""
    c = clearance(rng)
    ra = uniform_mm(rng, 3, 8)
    r_w = uniform_mm(rng, 25, 100)
    w = uniform_mm(rng, 10, 40)
    hub_r = ra + c + max(4 * MM, ra)
    wheel, kind = _wheel(rng, r_w, w, ra + c, hub_r, pulley=rng.random() < 0.5)
    ws = uniform_mm(rng, 1, 3)  # spacer washer thickness
    ta = uniform_mm(rng, 4, 10)  # arm thickness
    gap = w + 2 * ws  # inner width between arms
    arm_w = 2 * (ra + c) + 2 * max(5 * MM, 1.5 * ra)
    drop = r_w + uniform_mm(rng, 5, 20)  # axle height above the base
    tb = uniform_mm(rng, 5, 12)
    # axle along z; the base lies on the -y side
    arms = [box((-arm_w / 2, -drop, z0), (arm_w / 2, arm_w / 2, z1)) for z0, z1 in ((-gap / 2 - ta, -gap / 2), (gap / 2, gap / 2 + ta))]
    base = box((-max(arm_w, 2 * r_w) / 2 - 10 * MM, -drop - tb, -gap / 2 - ta), (max(arm_w, 2 * r_w) / 2 + 10 * MM, -drop + EPS, gap / 2 + ta))
    fork = union(arms + [base])
    fork = fork - cylinder(ra + c, -gap / 2 - ta - EPS, gap / 2 + ta + EPS, 32)
    cap_t = uniform_mm(rng, 2, 4)
    cap_len = uniform_mm(rng, 5, 10)
    headed = rng.random() < 0.6
    stick = cap_len - 1 * MM  # axle length beyond the arm inside a cap
    z_lo = -gap / 2 - ta - (0.0 if headed else stick)
    z_hi = gap / 2 + ta + stick
    axle = cylinder(ra, z_lo, z_hi, 32)
    if headed:  # the head's face is flush with the arm; the shank reaches into the head
        axle = cylinder(ra, z_lo - EPS, z_hi, 32) + cylinder(ra + max(2 * MM, 0.8 * ra), z_lo - max(2 * MM, 0.6 * ra), z_lo, 32)
    cap = cylinder(ra + cap_t, 0.0, cap_len + cap_t, 32) - cylinder(ra + c, -EPS, cap_len, 32)
    spacer = tube(ra + c, hub_r, 0.0, ws, 32)
    parts = PartList()
    parts.add(fork, "fork")
    parts.add(axle, "axle")
    parts.add(wheel, kind, t=(0.0, 0.0, -w / 2))
    parts.add(spacer, "spacer", t=(0.0, 0.0, -gap / 2))
    parts.add(spacer, "spacer", t=(0.0, 0.0, w / 2))
    parts.add(cap, "cap", t=(0.0, 0.0, gap / 2 + ta))
    if not headed:
        parts.add(cap, "cap", R=np.diag([1.0, -1.0, -1.0]), t=(0.0, 0.0, -gap / 2 - ta))
    return parts
