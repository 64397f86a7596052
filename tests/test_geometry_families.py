"""Procedural families: valid solids, no overlaps, counts, identical parts, determinism,
and the locks that make twist-lock, thread, quarter-turn and dovetail parts move as designed."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from assemblybench.geometry.families import FAMILIES, generate_assembly, sample_assemblies
from assemblybench.geometry.families.base import KINDS, MM, clearance
from assemblybench.geometry.families.checks import intersection_volumes, overlapping_pairs, part_problems
from assemblybench.geometry.families.twist import bayonet_geometry, quarter_turn_geometry, thread_geometry
from assemblybench.geometry.primitives import rotation, to_manifold

BLOCKED = 1e-9  # m^3: a real collision (1 mm^3)
FREE = 1e-11  # m^3: numerically nothing


def local_parts(family: str, seed: int):
    """Parts in the family's own frame (before the random orientation)."""
    return FAMILIES[family].build(np.random.default_rng(seed)).parts()


def moved(part, R=None, t=(0.0, 0.0, 0.0), pivot=(0.0, 0.0, 0.0)):
    """Manifold of a part turned by R about `pivot`, then shifted by t."""
    M = np.eye(4)
    R = np.eye(3) if R is None else R
    pivot = np.asarray(pivot, float)
    M[:3, :3] = R
    M[:3, 3] = pivot - R @ pivot + np.asarray(t, float)
    return to_manifold(part.mesh.copy().apply_transform(M))


def overlap(a, b) -> float:
    return (a ^ b).volume()


# --------------------------------------------------------------------------- every family


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_family_builds_valid_non_overlapping_parts(family):
    for seed in (0, 1):
        asm = generate_assembly(family, seed, f"{family}_{seed}")
        assert asm.source == "synthetic" and asm.family == family and asm.seed == seed
        assert 2 <= len(asm.parts) <= 20
        assert asm.part_ids == [f"{i:02d}" for i in range(len(asm.parts))]
        for p in asm.parts:
            assert p.kind in KINDS
            assert part_problems(p.mesh) == [], (family, seed, p.part_id, p.kind)
            ext = np.ptp(p.mesh.bounds, axis=0)
            assert 1 * MM < ext.max() < 0.35, (family, p.kind, ext)  # parts of a few mm to 30 cm
        assert overlapping_pairs(asm.parts) == [], (family, seed)


def test_generation_is_deterministic():
    for family in ("gear_train", "panel_cabinet", "threaded"):
        a = generate_assembly(family, 7, "a")
        b = generate_assembly(family, 7, "b")
        assert [p.kind for p in a.parts] == [p.kind for p in b.parts]
        for pa, pb in zip(a.parts, b.parts):
            np.testing.assert_array_equal(pa.mesh.vertices, pb.mesh.vertices)
            np.testing.assert_array_equal(pa.mesh.faces, pb.mesh.faces)
        c = generate_assembly(family, 8, "c")
        assert any(len(pa.mesh.vertices) != len(pc.mesh.vertices) or not np.allclose(pa.mesh.vertices, pc.mesh.vertices)
                   for pa, pc in zip(a.parts, c.parts)) or len(a.parts) != len(c.parts)


def _shape_key(mesh):
    """Rigid-motion invariants: vertex and face counts, volume, principal moments."""
    moments = np.sort(np.linalg.eigvalsh(mesh.moment_inertia))
    return len(mesh.vertices), len(mesh.faces), round(mesh.volume * 1e9, 3), tuple(np.round(moments * 1e12, 3))


@pytest.mark.parametrize("family,kind", [("bolted_plates", "hex bolt"), ("bolted_plates", "nut"),
                                         ("panel_cabinet", "dowel"), ("housing_lid", "screw"),
                                         ("quarter_turn", "fastener")])
def test_repeated_fasteners_are_identical(family, kind):
    asm = generate_assembly(family, 3, "x")
    keys = {_shape_key(p.mesh) for p in asm.parts if p.kind == kind}
    n = sum(p.kind == kind for p in asm.parts)
    assert n >= 2 and len(keys) == 1


def test_orientation_varies_with_seed():
    extents = set()
    for seed in range(12):
        asm = generate_assembly("rail_slider", seed, "x")
        rail = next(p for p in asm.parts if p.kind == "rail")
        extents.add(int(np.argmax(np.ptp(rail.mesh.bounds, axis=0))))  # the world axis the rail runs along
    assert len(extents) >= 2


def test_sample_assemblies_is_deterministic_and_balanced():
    n = 4 * len(FAMILIES)
    a = sample_assemblies(n, seed=3)
    assert a == sample_assemblies(n, seed=3)
    assert a != sample_assemblies(n, seed=4)
    counts = Counter(f for f, _ in a)
    assert set(counts) == set(FAMILIES) and set(counts.values()) == {4}
    assert len({s for _, s in a}) == n
    sub = sample_assemblies(10, seed=0, families=["hinge", "bayonet"])
    assert {f for f, _ in sub} == {"hinge", "bayonet"}
    with pytest.raises(KeyError, match="unknown assembly families"):
        sample_assemblies(3, 0, families=["teapot"])
    # weights give proportional shares: 2:1:1 of 40 is exactly 20, 10, 10
    weighted = Counter(f for f, _ in sample_assemblies(40, 0, ["hinge", "bayonet", "threaded"], {"hinge": 2.0}))
    assert weighted == {"hinge": 20, "bayonet": 10, "threaded": 10}


def test_gear_teeth_mesh_without_interpenetration():
    for seed in range(4):
        parts = local_parts("gear_train", seed)
        gears = [p for p in parts if p.kind == "gear"]
        for (a, b), v in intersection_volumes(gears).items():
            assert v < FREE
        # the teeth really interleave: a gear pushed 1 module toward its neighbour collides
        g0, g1 = gears[0], gears[1]
        c0, c1 = g0.mesh.bounds.mean(0), g1.mesh.bounds.mean(0)
        d = (c1 - c0) / np.linalg.norm(c1 - c0)
        assert overlap(moved(g0, t=d * 1.0 * MM), to_manifold(g1.mesh)) > BLOCKED


# --------------------------------------------------------------------------- locks


def _axis_xy(part):
    return part.mesh.bounds.mean(0)[:2]


@pytest.mark.parametrize("family,seed", [("bayonet", 0), ("bayonet", 1), ("bayonet", 2), ("bayonet", 5),
                                         ("twist_tube", 0), ("twist_tube", 3)])
def test_bayonet_cap_needs_turn_then_lift(family, seed):
    rng = np.random.default_rng(seed)
    g = bayonet_geometry(rng, clearance(rng))  # the builder's first draws, replayed
    parts = local_parts(family, seed)
    block = to_manifold(next(p for p in parts if p.kind in ("block", "housing")).mesh)
    cap = next(p for p in parts if p.kind == "cap")  # the upper cap: its axis is +z
    cx, cy = _axis_xy(cap)
    pivot = (cx, cy, 0.0)
    assert overlap(to_manifold(cap.mesh), block) < FREE
    # a straight pull by the lug height is blocked by the wall above the lugs
    assert overlap(moved(cap, t=(0, 0, g["lug_h"])), block) > BLOCKED
    # so is turning the wrong way
    assert overlap(moved(cap, rotation("z", 8.0), pivot=pivot), block) > BLOCKED
    # turning back by the unlock angle is free all the way, and then the lift is free all the way
    for a in np.linspace(0, g["alpha"], 7):
        assert overlap(moved(cap, rotation("z", -a), pivot=pivot), block) < FREE
    depth = g["lug_z"] + g["lug_h"] + g["plug_extra"]
    for dz in np.linspace(0, depth + 2 * MM, 8):
        assert overlap(moved(cap, rotation("z", -g["alpha"]), t=(0, 0, dz), pivot=pivot), block) < FREE


@pytest.mark.parametrize("seed", [0, 1, 2, 4])
def test_thread_forces_a_screw_motion(seed):
    rng = np.random.default_rng(seed)
    g = thread_geometry(rng, clearance(rng))
    parts = local_parts("threaded", seed)
    female = to_manifold(next(p for p in parts if p.kind in ("block", "jar")).mesh)
    male = next(p for p in parts if p.kind in ("plug", "lid"))
    pivot = (*_axis_xy(male), 0.0)
    lead = g["lead"]
    # straight pull by a quarter of one start's pitch: the thread flanks collide
    assert overlap(moved(male, t=(0, 0, lead / g["lobes"] / 4)), female) > BLOCKED
    # turning in place collides too
    assert overlap(moved(male, rotation("z", 90.0 / g["lobes"]), pivot=pivot), female) > BLOCKED
    # following the helix (dz = lead * turns) stays free until the thread is out
    turns = (g["length"] + 3 * MM) / lead
    for s in np.linspace(0, turns, 9):
        assert overlap(moved(male, rotation("z", 360.0 * s), t=(0, 0, lead * s), pivot=pivot), female) < FREE


@pytest.mark.parametrize("seed", [0, 3])
def test_quarter_turn_fastener_turns_then_lifts(seed):
    rng = np.random.default_rng(seed)
    g = quarter_turn_geometry(rng, clearance(rng))
    parts = local_parts("quarter_turn", seed)
    fixed = [to_manifold(p.mesh) for p in parts if p.kind in ("frame", "panel")]
    f = next(p for p in parts if p.kind == "fastener")
    pivot = (*_axis_xy(f), 0.0)
    lift = g["t_frame"] + g["t_panel"] + g["lug_h"] + 2 * MM
    assert sum(overlap(moved(f, t=(0, 0, g["lug_h"])), m) for m in fixed) > BLOCKED
    for a in np.linspace(0, 90, 5):
        assert sum(overlap(moved(f, rotation("z", a), pivot=pivot), m) for m in fixed) < FREE
    for dz in np.linspace(0, lift, 6):
        assert sum(overlap(moved(f, rotation("z", 90.0), t=(0, 0, dz), pivot=pivot), m) for m in fixed) < FREE


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dovetail_slider_slides_but_cannot_lift(seed):
    parts = local_parts("rail_slider", seed)
    rail = next(p for p in parts if p.kind == "rail")
    sliders = [p for p in parts if p.kind == "slider"]
    last = max(sliders, key=lambda p: p.mesh.bounds[1][0])  # nearest the +x end: nothing else in its way
    r = to_manifold(rail.mesh)
    length = np.ptp(rail.mesh.bounds[:, 0])
    for dx in np.linspace(0, length, 9):
        assert overlap(moved(last, t=(dx, 0, 0)), r) < FREE
    # the dovetail (at least 5 mm high, gap / slope < 3.2 mm) catches a lift of 3.5 mm
    assert overlap(moved(last, t=(0, 0, 3.5 * MM)), r) > BLOCKED
    assert overlap(moved(last, t=(0, 3 * MM, 0)), r) > BLOCKED


def test_rail_end_plate_blocks_the_slider():
    for seed in range(20):
        parts = local_parts("rail_slider", seed)
        plates = [p for p in parts if p.kind == "end plate"]
        if plates:
            break
    plate = to_manifold(plates[0].mesh)
    sgn = np.sign(plates[0].mesh.bounds.mean(0)[0])
    rail_len = np.ptp(next(p for p in parts if p.kind == "rail").mesh.bounds[:, 0])
    slider = next(p for p in parts if p.kind == "slider")
    hits = [overlap(moved(slider, t=(sgn * dx, 0, 0)), plate) for dx in np.linspace(0, rail_len, 25)]
    assert max(hits) > BLOCKED


# --------------------------------------------------------------------------- dataset-wide


@pytest.mark.slow
def test_part_count_distribution_and_speed():
    import time

    pairs = sample_assemblies(140, seed=0)
    counts, t0 = [], time.perf_counter()
    for i, (family, seed) in enumerate(pairs):
        asm = generate_assembly(family, seed, f"a{i}")
        counts.append(len(asm.parts))
    per_assembly = (time.perf_counter() - t0) / len(pairs)
    assert 2 <= min(counts) and max(counts) <= 20
    assert 6.0 <= np.mean(counts) <= 8.0
    assert per_assembly < 0.5


@pytest.mark.slow
@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_family_valid_over_many_seeds(family):
    for seed in range(2, 14):
        asm = generate_assembly(family, seed, "x")
        assert all(part_problems(p.mesh) == [] for p in asm.parts), (family, seed)
        assert overlapping_pairs(asm.parts) == [], (family, seed)
        assert 2 <= len(asm.parts) <= 20


# --------------------------------------------------------------------------- disassembly by sampled motions


def _collides(moving, fixed) -> bool:
    return (moving ^ fixed).volume() > FREE


def _free_path(solid, fixed, poses) -> bool:
    """True when the solid, moved through `poses` (4x4 matrices), never overlaps `fixed`."""
    for M in poses:
        if _collides(solid.transform(M[:3]), fixed):
            return False
    return True


def _translations(direction, distance, step=1e-3, start=None):
    start = np.eye(4) if start is None else start
    out = []
    for s in np.arange(step, distance + step, step):
        M = start.copy()
        M[:3, 3] += np.asarray(direction) * s
        out.append(M)
    return out


def _turns(pivot, degrees, step=3.0):
    out = []
    for a in np.arange(step, abs(degrees) + step, step) * np.sign(degrees):
        M = np.eye(4)
        R = rotation("z", a)
        M[:3, :3] = R
        M[:3, 3] = pivot - R @ pivot
        out.append(M)
    return out


def _removal(solid, mesh, others, fixed_bounds):
    """A sampled rigid motion that frees the part: a straight pull along +-x, +-y, +-z, or a turn about
    its own z axis (up to 120 degrees either way) followed by a pull along +z. None when blocked."""
    lo, hi = mesh.bounds
    reach = float(np.max(fixed_bounds[1] - fixed_bounds[0]) + np.max(hi - lo)) + 2e-3
    for axis in range(3):
        for sign in (1.0, -1.0):
            d = np.zeros(3)
            d[axis] = sign
            if _free_path(solid, others, _translations(d, reach)):
                return ("pull", axis, sign)
    pivot = np.array([*(lo + hi)[:2] / 2, 0.0])
    for sign in (1.0, -1.0):
        turns = _turns(pivot, sign * 120.0)
        for k, M in enumerate(turns):
            if _collides(solid.transform(M[:3]), others):
                break
            if _free_path(solid, others, _translations((0, 0, 1.0), reach, start=M)):
                return ("turn+pull", float(sign * 3.0 * (k + 1)))
    return None


@pytest.mark.slow
@pytest.mark.parametrize("family", sorted(set(FAMILIES) - {"threaded"}))  # the screw motion: see the thread test
def test_family_comes_apart_one_part_at_a_time(family):
    from manifold3d import Manifold, OpType

    for seed in (0, 1):
        parts = local_parts(family, seed)
        solids = {p.part_id: to_manifold(p.mesh) for p in parts}
        meshes = {p.part_id: p.mesh for p in parts}
        left = list(solids)
        while len(left) > 1:
            for pid in left:
                rest = [q for q in left if q != pid]
                others = Manifold.batch_boolean([solids[q] for q in rest], OpType.Add)
                bounds = np.array([np.min([meshes[q].bounds[0] for q in rest], 0),
                                   np.max([meshes[q].bounds[1] for q in rest], 0)])
                if _removal(solids[pid], meshes[pid], others, bounds) is not None:
                    left.remove(pid)
                    break
            else:
                pytest.fail(f"{family} seed {seed}: parts {left} are interlocked")
