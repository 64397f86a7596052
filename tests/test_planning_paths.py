"""Resampling and motion categories on hand-made paths."""

import numpy as np
import pytest

from assemblybench.planning import CategoryConfig, TrajectoryConfig, categorize, resample_path
from assemblybench.planning.motions import rotation_matrix


def T(x, y, z):
    M = np.eye(4)
    M[:3, 3] = [x, y, z]
    return M


def Rz(deg, centre=(0, 0, 0)):
    M = np.eye(4)
    M[:3, :3] = rotation_matrix(np.array([0, 0, 1.0]), np.array([np.deg2rad(deg)]))[0]
    c = np.asarray(centre, float)
    M[:3, 3] = c - M[:3, :3] @ c
    return M


def test_straight_path_is_evenly_spaced():
    out = resample_path(np.array([T(0, 0, 11), T(0, 0, 3), T(0, 0, 0)]), 12)
    assert out.shape == (12, 4, 4)
    np.testing.assert_allclose(out[:, 2, 3], 11 - np.arange(12), atol=1e-12)
    np.testing.assert_allclose(out[-1], np.eye(4))
    np.testing.assert_allclose(out[:, :3, :3], np.tile(np.eye(3), (12, 1, 1)), atol=1e-12)


def test_l_path_follows_the_corner():
    # free at (4, 0, 3), down 3 to (4, 0, 0), then 4 along -x to the assembled pose: length 7
    out = resample_path(np.array([T(4, 0, 3), T(4, 0, 0), T(0, 0, 0)]), 8)
    # arc length s_k = k: k = 0..3 on the vertical leg, k = 3..7 on the horizontal one
    expected = [(4, 0, 3), (4, 0, 2), (4, 0, 1), (4, 0, 0), (3, 0, 0), (2, 0, 0), (1, 0, 0), (0, 0, 0)]
    np.testing.assert_allclose(out[:, :3, 3], expected, atol=1e-12)


def test_rotation_is_weighted_by_radius():
    # turn 90 deg about z through c = (1, 0, 0) with radius 2 (arc pi), then pull 2*pi along z:
    # assembly order: start lifted and turned, come down, then turn back
    c = np.array([1.0, 0, 0])
    lifted = T(0, 0, 2 * np.pi) @ Rz(90, c)
    out = resample_path(np.array([lifted, Rz(90, c), np.eye(4)]), 5, centre=c, radius=2.0)
    # arc lengths: the lift 2 pi, then the turn 2 x pi/2 = pi; total 3 pi, s_k = 3 pi k / 4
    z = out[:, 2, 3] + 0  # centre height (the centre c lies in z = 0)
    angles = np.rad2deg(np.arctan2(out[:, 1, 0], out[:, 0, 0]))
    np.testing.assert_allclose(z[:3], [2 * np.pi, 1.25 * np.pi, 0.5 * np.pi], atol=1e-12)
    np.testing.assert_allclose(angles[:3], 90.0)
    # k = 3: 0.25 pi into the turn of pi, so a quarter of it done: 67.5 deg left, down already
    assert angles[3] == pytest.approx(67.5)
    centre_k3 = out[3][:3, :3] @ c + out[3][:3, 3]
    np.testing.assert_allclose(centre_k3, c, atol=1e-12)  # turning about its own centre
    np.testing.assert_allclose(out[4], np.eye(4), atol=1e-12)


def test_resample_rejects_bad_shapes_and_static_paths_repeat():
    with pytest.raises(ValueError, match="expected"):
        resample_path(np.eye(4), 12)
    out = resample_path(np.tile(np.eye(4), (3, 1, 1)), 12)
    np.testing.assert_allclose(out, np.tile(np.eye(4), (12, 1, 1)))


def _path(poses):
    return resample_path(np.array(poses), 12)


def test_categories():
    cfg = CategoryConfig()
    length = 0.05
    assert categorize(np.tile(np.eye(4), (12, 1, 1)), length, cfg) == "stationary"
    # a short lift: 0.2 part lengths
    assert categorize(_path([T(0, 0, 0.01), np.eye(4)]), length, cfg) == "translational"
    # a long push: 0.6 part lengths engaged
    assert categorize(_path([T(0, 0, 0.035), np.eye(4)]), length, cfg, engaged_length=0.03) == "insertion"
    # the same path engaged only 0.01: the rest was the approach
    assert categorize(_path([T(0, 0, 0.035), np.eye(4)]), length, cfg, engaged_length=0.01) == "translational"
    # a quarter turn with a short lift
    turned = resample_path(np.array([T(0, 0, 0.01) @ Rz(90), Rz(90), np.eye(4)]), 12)
    assert categorize(turned, length, cfg) == "rotational"
    # a 20 deg wiggle is not a turn
    assert categorize(resample_path(np.array([T(0, 0, 0.01) @ Rz(20), np.eye(4)]), 12), length, cfg) == "translational"
    # a quarter turn and a long push
    both = resample_path(np.array([T(0, 0, 0.04) @ Rz(90), Rz(90), np.eye(4)]), 12)
    assert categorize(both, [0.01, 0.02, length], cfg) == "insert+rotate"
    # thresholds come from the config
    assert categorize(turned, length, CategoryConfig(rotation_deg=120)) == "translational"


def test_insertion_is_judged_against_the_engaged_depth():
    cfg = CategoryConfig()
    pin = [0.007, 0.007, 0.075]  # automate_00004's plug: 75 mm long, 16 mm deep in the socket
    pulled = _path([T(0, 0, 0.024), np.eye(4)])
    assert categorize(pulled, pin, cfg, engaged_length=0.0163, engaged_depth=0.0161) == "insertion"
    assert categorize(pulled, pin, cfg, engaged_length=0.0163) == "translational"  # the old rule: e < 0.5 x 75 mm
    # lifted off a stack (no depth) or away from a neighbour it only touches (no engaged travel)
    assert categorize(pulled, pin, cfg, engaged_length=0.001, engaged_depth=0.0) == "translational"
    assert categorize(pulled, pin, cfg, engaged_length=0.0005, engaged_depth=0.075) == "translational"
    # a face contact 2 % of its length deep is not an insertion ...
    assert categorize(pulled, pin, cfg, engaged_length=0.0015, engaged_depth=0.0015) == "translational"
    # ... but a thin part slid a long way while engaged is (a 1.4 mm washer onto a bolt)
    washer = [0.0014, 0.016, 0.016]
    assert categorize(_path([T(0, 0, 0.02), np.eye(4)]), washer, cfg, engaged_length=0.0194, engaged_depth=0.0014) == "insertion"


def test_trajectory_config_from_dict():
    cfg = TrajectoryConfig.from_dict({"n_poses": 12, "categories": {"rotation_deg": 45}})
    assert cfg.n_poses == 12 and cfg.categories.rotation_deg == 45
    with pytest.raises(ValueError, match="unknown keys"):
        TrajectoryConfig.from_dict({"categories": {"rotation": 45}})


def test_config_files_mirror_the_dataclasses():
    from pathlib import Path

    import yaml

    from assemblybench.planning import PlannerConfig

    root = Path(__file__).resolve().parents[1]
    default = yaml.safe_load((root / "config" / "config.yaml").read_text())
    assert PlannerConfig.from_dict(default["planner"]) == PlannerConfig()
    assert TrajectoryConfig.from_dict(default["trajectory"]) == TrajectoryConfig()
    paper = yaml.safe_load((root / "config" / "paper.yaml").read_text())
    assert PlannerConfig.from_dict(paper["planner"]).max_depth >= PlannerConfig().max_depth
