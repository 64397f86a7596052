"""The heuristic outward trajectory on a hand-made two-cube case."""

import math

import numpy as np
import pytest

from assemblybench.baselines.heuristic import heuristic_trajectories

CUBE = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])


def two_cubes():
    poses = np.array([[1.0, 0, 0, 0, 0, 0, 0], [1.0, 0, 0, 0, 2, 0, 0]])
    return poses, [CUBE, CUBE]


def test_part_moves_outward_by_half_its_bbox_diagonal_and_ends_assembled():
    poses, pts = two_cubes()
    traj = heuristic_trajectories(poses, pts, n_times=3)
    assert traj.shape == (2, 3, 7)
    half = math.sqrt(3) / 2  # unit cube: diagonal sqrt(3)
    # centre of mass (1, 0, 0); part 1 at x = 2 moves along +x
    assert traj[1, :, 4] == pytest.approx([2 + half, 2 + half / 2, 2])
    assert np.allclose(traj[1, :, 5:], 0)
    assert np.allclose(traj[1, :, :4], [1, 0, 0, 0])  # no rotation
    assert np.allclose(traj[0], poses[0])  # the base part is stationary


def test_every_part_moves_when_none_is_stationary_and_rotation_is_kept():
    poses, pts = two_cubes()
    s = math.sqrt(0.5)
    poses[0, :4] = [s, 0, 0, s]  # a rotated cube is still a cube: same bbox
    traj = heuristic_trajectories(poses, pts, n_times=2, stationary=np.zeros(2, bool))
    assert traj[0, 0, 4] == pytest.approx(-math.sqrt(3) / 2)  # base moves along -x
    assert np.allclose(traj[0, :, :4], poses[0, :4])
    assert np.allclose(traj[:, -1], poses)


def test_a_part_at_the_centre_moves_up():
    poses = np.array([[1.0, 0, 0, 0, 0, 0, 0], [1.0, 0, 0, 0, 0, 0, 0]])
    traj = heuristic_trajectories(poses, [CUBE, CUBE], n_times=2)
    assert traj[1, 0, 4:] == pytest.approx([0, 0, math.sqrt(3) / 2])


def test_heuristic_on_a_real_assembly(real_assemblies):
    """The IKEA desk (already assembled): every part but the base starts farther from the centre and ends in place."""
    import trimesh

    root = real_assemblies / "ikea_desk_alex"
    meshes = [trimesh.load(p, force="mesh") for p in sorted(root.glob("*.obj"))]
    points = [np.asarray(trimesh.sample.sample_surface(m, 200, seed=i)[0]) for i, m in enumerate(meshes)]
    poses = np.tile([1.0, 0, 0, 0, 0, 0, 0], (len(meshes), 1))  # points already in the assembled world frame
    traj = heuristic_trajectories(poses, points, n_times=12)
    centre = np.concatenate(points).mean(0)
    assert np.allclose(traj[:, -1], poses) and np.allclose(traj[0], poses[0])
    for i in range(1, len(meshes)):
        start = points[i] + traj[i, 0, 4:]
        assert np.linalg.norm(start.mean(0) - centre) > np.linalg.norm(points[i].mean(0) - centre)
        step = np.linalg.norm(np.diff(traj[i, :, 4:], axis=0), axis=1)
        assert np.allclose(step, step[0])  # linear spacing
        assert np.linalg.norm(traj[i, 0, 4:]) == pytest.approx(0.5 * np.linalg.norm(np.ptp(points[i], axis=0)))
