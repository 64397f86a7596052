import numpy as np
import pandas as pd
import pytest
import trimesh

from assemblybench.geometry import primitives
from assemblybench.geometry.frames import canonical_frame, to_canonical
from assemblybench.geometry.groups import group_identical
from assemblybench.geometry.sampling import sample_surface_points
from assemblybench.geometry.transforms import apply_pose, matrix_to_pose, pose_to_matrix, quat_normalize, quat_to_matrix
from assemblybench.io import schema
from assemblybench.io.splits import assign_splits


def test_pose_round_trip_and_quaternion_convention():
    # 90 degrees about z: x axis goes to y axis
    q = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    np.testing.assert_allclose(quat_to_matrix(q) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    pose = np.array([*q, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(matrix_to_pose(pose_to_matrix(pose)), pose, atol=1e-12)
    np.testing.assert_allclose(apply_pose(pose, [[1, 0, 0]]), [[1, 3, 3]], atol=1e-12)


def test_a_half_turns_quaternion_sign_does_not_follow_rounding():
    # a half turn about x: w is zero, and rounding of either sign must give one quaternion
    half_turn = np.diag([1.0, -1.0, -1.0])
    signs = set()
    for noise in (1e-17, -1e-17, 0.0):
        q = matrix_to_pose(np.block([[half_turn, np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]]))[:4]
        q = quat_normalize(q + [noise, 0, 0, 0])
        signs.add(tuple(np.round(q, 9)))
    assert signs == {(0.0, 1.0, 0.0, 0.0)}
    np.testing.assert_allclose(quat_normalize([-0.5, 0.5, 0.5, 0.5]), [0.5, -0.5, -0.5, -0.5])  # w decides


def test_canonical_frame_undoes_a_rigid_motion():
    box = trimesh.creation.box((0.3, 0.2, 0.1))
    moved = box.copy()
    M = trimesh.transformations.rotation_matrix(0.7, [1, 2, 3])
    M[:3, 3] = [0.5, -0.2, 0.1]
    moved.apply_transform(M)
    local, pose = to_canonical(moved)
    np.testing.assert_allclose(local.center_mass, 0, atol=1e-9)
    np.testing.assert_allclose(sorted(local.extents), [0.1, 0.2, 0.3], atol=1e-9)  # axes are principal
    back = local.copy()
    back.apply_transform(pose_to_matrix(pose))
    np.testing.assert_allclose(back.vertices, moved.vertices, atol=1e-9)
    assert np.isclose(np.linalg.det(canonical_frame(moved)[:3, :3]), 1.0)


SYMMETRIC_PARTS = {
    "washer": lambda: primitives.washer(0.004, 0.009, 0.0015),
    "hex nut": lambda: primitives.nut(0.004, 0.012, 0.006),
    "gear": lambda: primitives.spur_gear(0.002, 17, 0.01, 0.003, 0.0002),
    "cube": lambda: primitives.box((0.0, 0.0, 0.0), (0.02, 0.02, 0.02)),
    "pin": lambda: primitives.cylinder(0.003, 0.0, 0.03),
}


@pytest.mark.parametrize("name", sorted(SYMMETRIC_PARTS))
def test_a_symmetric_parts_frame_does_not_follow_rounding(name):
    # equal principal moments leave the eigensolver's axes to rounding, which differs between
    # CPUs: vertices moved by 1e-13 of the part's size stand in for another CPU's arithmetic
    mesh = primitives.to_trimesh(SYMMETRIC_PARTS[name]())
    rng = np.random.default_rng(0)
    frames = []
    for _ in range(4):
        jiggled = mesh.copy()
        jiggled.vertices = mesh.vertices + rng.normal(scale=1e-13 * mesh.scale, size=mesh.vertices.shape)
        frames.append(canonical_frame(jiggled))
    for frame in frames[1:]:
        np.testing.assert_allclose(frame[:3, :3], frames[0][:3, :3], atol=1e-6)
        np.testing.assert_allclose(frame[:3, 3], frames[0][:3, 3], atol=1e-12)
    assert np.isclose(np.linalg.det(frames[0][:3, :3]), 1.0)


def test_a_symmetric_parts_free_axes_come_from_the_world_axes():
    pin = primitives.to_trimesh(primitives.cylinder(0.003, 0.0, 0.03))  # along z: the smallest moment
    axes = canonical_frame(pin)[:3, :3]
    np.testing.assert_allclose(np.abs(axes[:, 0]), [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(axes[:, 1], [1, 0, 0], atol=1e-9)  # x and y tie: the lower one first
    np.testing.assert_allclose(np.abs(axes[:, 2]), [0, 1, 0], atol=1e-9)
    np.testing.assert_allclose(canonical_frame(primitives.to_trimesh(SYMMETRIC_PARTS["cube"]()))[:3, :3],
                               np.eye(3), atol=1e-9)


def test_surface_points_are_on_the_surface_and_deterministic():
    box = trimesh.creation.box((1.0, 1.0, 1.0))
    a = sample_surface_points(box, 500, seed=3)
    assert a.shape == (500, 3)
    np.testing.assert_array_equal(a, sample_surface_points(box, 500, seed=3))
    assert np.allclose(np.abs(a).max(axis=1), 0.5)  # every point lies on a face
    # area weighting: a 1 x 1 x 0.01 slab puts almost every point on its two big faces
    slab = trimesh.creation.box((1.0, 1.0, 0.01))
    p = sample_surface_points(slab, 2000, seed=0)
    assert np.mean(np.isclose(np.abs(p[:, 2]), 0.005)) > 0.97


def test_identical_parts_share_a_group():
    extents = np.array([[0.01, 0.01, 0.05], [0.05, 0.01, 0.01], [0.01, 0.01, 0.06], [0.2, 0.1, 0.01]])
    volumes = np.array([5e-6, 5e-6, 6e-6, 2e-4])
    np.testing.assert_array_equal(group_identical(extents, volumes), [0, 0, 1, 2])


def test_splits_are_deterministic_disjoint_and_cover_every_assembly():
    ids = [f"a{i:03d}" for i in range(50)]
    s = assign_splits(ids, {"train": 0.8, "val": 0.1, "test": 0.1}, seed=1)
    assert s == assign_splits(list(reversed(ids)), {"train": 0.8, "val": 0.1, "test": 0.1}, seed=1)
    assert pd.Series(s).value_counts().to_dict() == {"train": 40, "val": 5, "test": 5}
    small = assign_splits(["x", "y", "z", "w"], {"train": 0.8, "val": 0.1, "test": 0.1}, seed=0)
    assert set(small.values()) == {"train", "val", "test"}
    with pytest.raises(ValueError, match="sum to 1"):
        assign_splits(ids, {"train": 0.5, "test": 0.1}, seed=0)


def test_write_table_refuses_a_frame_that_drifts_from_its_schema(tmp_path):
    good = pd.DataFrame([{"stage": "dataset", "assembly_id": "a", "part_id": None, "path": None, "reason": "r"}])
    schema.write_table(good, tmp_path / "rejects.parquet", schema.REJECTS)
    assert schema.read_table(tmp_path / "rejects.parquet", schema.REJECTS).reason.tolist() == ["r"]
    with pytest.raises(ValueError, match="missing \\['reason'\\]"):
        schema.write_table(good.drop(columns="reason"), tmp_path / "bad.parquet", schema.REJECTS)
    with pytest.raises(FileNotFoundError, match="snakemake"):
        schema.read_table(tmp_path / "absent.parquet")
