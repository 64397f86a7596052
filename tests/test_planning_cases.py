"""The planner on hand-made assemblies whose exits are known: a peg in a blind
hole, an L-shaped slot, a bayonet (rotate, then pull), parts that cannot come
apart. Units: metres (parts of a few cm, clearances 0.5 mm)."""

import numpy as np
import pytest
import trimesh
from manifold3d import Manifold
from scipy.spatial.transform import Rotation

from assemblybench.planning import PlannerConfig, plan_assembly

CM = 0.01


def to_trimesh(m: Manifold) -> trimesh.Trimesh:
    mesh = m.to_mesh()
    return trimesh.Trimesh(np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts), process=True)


def box(lo, hi) -> Manifold:
    lo, hi = np.asarray(lo, float) * CM, np.asarray(hi, float) * CM
    return Manifold.cube(tuple(hi - lo)).translate(tuple(lo))


def cylinder(radius, z0, z1, segments=48) -> Manifold:
    return Manifold.cylinder((z1 - z0) * CM, radius * CM, radius * CM, segments).translate((0, 0, z0 * CM))


def peg_in_blind_hole():
    block = box((-3, -3, 0), (3, 3, 4)) - cylinder(1.05, 1, 5)
    peg = cylinder(1.0, 1, 6)
    return [to_trimesh(block), to_trimesh(peg)]


def l_slot():
    block = box((-5, -3, 0), (5, 3, 6))
    block = block - box((-3.05, -1.05, 0.95), (3.05, 1.05, 3.05)) - box((0.95, -1.05, 0.95), (3.05, 1.05, 7))
    slider = box((-3, -1, 1), (-1, 0.95, 2.9))
    return [to_trimesh(block), to_trimesh(slider)]


def bayonet():
    """A pin with two opposite lugs in a tube with two L slots: turn -90 deg about z, then pull +z."""
    tube = cylinder(2.0, 0, 5) - cylinder(1.05, 1, 6)
    ring = cylinder(2.1, 1.5, 2.5) - cylinder(0.9, 1.4, 2.6)
    arm_a = ring ^ box((-0.4, -0.4, 1.4), (3, 3, 2.6))  # lug at +y turns to +x
    arm_b = ring ^ box((-3, -3, 1.4), (0.4, 0.4, 2.6))  # lug at -y turns to -x
    shaft_a = box((0.9, -0.4, 1.5), (2.1, 0.4, 6))
    shaft_b = box((-2.1, -0.4, 1.5), (-0.9, 0.4, 6))
    tube = tube - arm_a - arm_b - shaft_a - shaft_b
    pin = cylinder(1.0, 1, 6) + box((-0.3, 0.95, 1.6), (0.3, 1.9, 2.4)) + box((-0.3, -1.9, 1.6), (0.3, -0.95, 2.4))
    return [to_trimesh(tube), to_trimesh(pin)]


def captive_box():
    shell = box((-3, -3, -3), (3, 3, 3)) - box((-2, -2, -2), (2, 2, 2))
    inner = box((-1.95, -1.95, -1.95), (1.9, 1.8, 1.7))
    return [to_trimesh(shell), to_trimesh(inner)]


def removed_part(result):
    return result.order[-1]


def test_peg_in_blind_hole_exits_only_along_its_axis():
    meshes = peg_in_blind_hole()
    res = plan_assembly(meshes, PlannerConfig())
    assert res.success, res.reason
    assert res.order == [0, 1]  # the peg (smaller) is removed first, the block is the base
    assert res.segments[1] == ["translate"]
    start = res.paths[1][0]
    np.testing.assert_allclose(start[:3, :3], np.eye(3), atol=1e-9)
    # free once its bottom (z = 1 cm) clears the block's top (z = 4 cm), then the exit
    # margin max(0.1 x 5 cm, 0.02 x 6 cm) = 0.5 cm: 3.5 cm up, within one coarse step
    assert start[0, 3] == pytest.approx(0, abs=1e-9) and start[1, 3] == pytest.approx(0, abs=1e-9)
    assert start[2, 3] == pytest.approx(0.035, abs=0.0008)
    assert res.engaged_length[1] == pytest.approx(0.03, abs=0.0008)
    # the assembled end and monotone approach
    np.testing.assert_allclose(res.paths[1][-1], np.eye(4), atol=1e-12)
    assert np.all(np.diff(res.paths[1][:, 2, 3]) < 0)
    np.testing.assert_allclose(res.paths[0], np.tile(np.eye(4), (12, 1, 1)))
    assert res.categories() == {0: "stationary", 1: "insertion"}


def test_l_slot_needs_two_segments():
    res = plan_assembly(l_slot(), PlannerConfig())
    assert res.success, res.reason
    assert res.order == [0, 1]
    assert res.segments[1] == ["translate", "translate"]
    raw = res.raw_paths[1]
    # first along +x to the shaft (4 cm, up to the 0.5 mm clearance), then up
    corner = raw[np.argmax(raw[:, 2, 3] > 1e-6) - 1]
    assert corner[0, 3] == pytest.approx(0.04, abs=0.0006)
    assert raw[-1][2, 3] > 0.05  # slider bottom (z = 1 cm) above the block top (6 cm)
    assert [a for a in res.attempts if a[0] == 1][-1] == (1, 2, True)


def test_bayonet_needs_rotate_then_pull():
    res = plan_assembly(bayonet(), PlannerConfig())
    assert res.success, res.reason
    moved = removed_part(res)
    assert len(res.segments[moved]) == 2 and res.segments[moved][0] in ("rotate", "screw")
    assert res.segments[moved][1] == "translate"
    raw = res.raw_paths[moved]
    turn = Rotation.from_matrix(raw[-1][:3, :3]).as_rotvec()
    # about a quarter turn about z (lugs from the horizontal arms to the shafts)
    sign = -1 if moved == 1 else 1  # removing the tube instead turns it the other way
    assert sign * np.rad2deg(turn[2]) == pytest.approx(90, abs=8)
    assert res.categories()[moved] in ("rotational", "insert+rotate")


def test_captive_part_is_a_failure_with_reason():
    cfg = PlannerConfig(max_depth=2)
    res = plan_assembly(captive_box(), cfg)
    assert not res.success
    assert "no removable part" in res.reason
    assert res.order == [] and res.paths == {}
    assert res.total_time_s < cfg.assembly_time_limit_s


@pytest.mark.slow
def test_interlocked_rings_cannot_come_apart():
    a = trimesh.creation.torus(0.03, 0.005, major_sections=48, minor_sections=16)
    b = trimesh.creation.torus(0.03, 0.005, major_sections=48, minor_sections=16)
    b.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    b.apply_translation([0.03, 0, 0])
    cfg = PlannerConfig(max_depth=2, assembly_time_limit_s=60)
    res = plan_assembly([a, b], cfg)
    assert not res.success
    assert res.reason
    assert not res.hit_time_limit


def test_config_rejects_unknown_keys():
    with pytest.raises(ValueError, match="unknown keys"):
        PlannerConfig.from_dict({"max_dept": 3})
    assert PlannerConfig.from_dict({"max_depth": 4}).max_depth == 4


def test_plan_follows_the_assembly_when_it_is_moved_and_turned():
    meshes = peg_in_blind_hole()
    M = np.eye(4)
    M[:3, :3] = Rotation.from_euler("xyz", [90, 0, 90], degrees=True).as_matrix()
    M[:3, 3] = [1.0, -2.0, 0.5]
    moved = [m.copy() for m in meshes]
    for m in moved:
        m.apply_transform(M)
    a, b = plan_assembly(meshes, PlannerConfig()), plan_assembly(moved, PlannerConfig())
    assert a.success and b.success and a.order == b.order
    # D' = M D M^-1 maps the moved assembly the same way
    np.testing.assert_allclose(b.paths[1][0], M @ a.paths[1][0] @ np.linalg.inv(M), atol=2e-4)
    peg_tip = moved[1].vertices @ b.paths[1][0][:3, :3].T + b.paths[1][0][:3, 3]
    manager = trimesh.collision.CollisionManager()
    manager.add_object("block", moved[0])
    assert not manager.in_collision_single(trimesh.Trimesh(peg_tip, moved[1].faces))
