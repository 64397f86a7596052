"""Guaranteed fault behaviours: bad input that must fail cleanly, never hang, crash or score.

Each test names one fault and what is guaranteed for it, so this module is the list
of what holds. Add new fault guarantees here.

- A predicted step whose motion is beyond a plausible range (an interval moving the
  part more than ``rollout.MAX_INTERVAL_MOTION`` assembly lengths, or poses that
  overflow once scaled) is a failed step with a reason, like a NaN prediction; the
  substep count is capped whatever the trajectory.
- A zero (or non-finite) quaternion is a missing pose in every metric: predicted or
  executed, for a part with or without an identical copy.
"""

import numpy as np
import pytest
import trimesh

from assemblybench.metrics.chamfer import missing_poses, relative_pose_chamfer
from assemblybench.metrics.config import MetricsConfig
from assemblybench.metrics.evaluation import GroundTruth, evaluate_assembly
from assemblybench.metrics.final_pose import match_identical_parts, shape_chamfer
from assemblybench.metrics.trajectory import trajectory_chamfers, translation_errors
from assemblybench.sim.config import SimConfig
from assemblybench.sim.rollout import RolloutTask, max_substep_factor, rollout_batch, substeps_for

# ---------------------------------------------------------------- implausible predicted motion

BOX = trimesh.creation.box((0.1, 0.1, 0.1))  # a 0.1 m assembly: scale 10 normalises it


def _moving_to(distance_m: float, T: int = 12) -> np.ndarray:
    traj = np.tile([1.0, 0, 0, 0, 0.2, 0, 0], (T, 1))
    traj[:, 4] += np.linspace(distance_m, 0.0, T)
    return traj


def test_substeps_are_capped_for_any_trajectory():
    cfg = SimConfig(device="cpu")
    verts = BOX.vertices * cfg.unit_length * 10.0
    cap = cfg.substeps * max_substep_factor(cfg)
    assert cap < 100 * cfg.substeps
    for d in (1e3, 1e200):  # 1e3 m asked for 5 million substeps per interval
        with np.errstate(over="ignore", invalid="ignore"):
            traj_sim = _moving_to(d) * np.r_[np.ones(4), np.full(3, cfg.unit_length * 10.0)]
            assert substeps_for(verts, traj_sim, cfg) == cap
    assert substeps_for(verts, _moving_to(0.05) * np.r_[np.ones(4), np.full(3, 100.0)], cfg) == cfg.substeps


def test_implausible_predicted_motion_is_a_failed_step():
    cfg = SimConfig(device="cpu")
    fixed = np.array([[1.0, 0, 0, 0, 0, 0, 0]])
    # 1e3 m and 1e308 m (overflows in simulation units) away on a 0.1 m assembly
    tasks = [RolloutTask([BOX], fixed, BOX, _moving_to(d), 10.0, key=(i,)) for i, d in enumerate([1e3, 1e308])]
    results = rollout_batch(tasks, cfg)  # fails before any Newton model is built: no hang, no crash
    for i, r in enumerate(results):
        assert r.blown_up and "beyond a plausible range" in r.reason
        assert r.executed.shape == (12, 7) and r.key == (i,) and r.substeps == 0
    assert "interval 0 moves the part" in results[0].reason


# ---------------------------------------------------------------- zero quaternions in the metrics

T = 4
RNG = np.random.default_rng(0)
POINTS = RNG.normal(size=(3, 50, 3)) * 0.1  # base, and two identical bolts (one group)
POINTS[2] = POINTS[1]
GROUPS = np.array([0, 1, 1])


def _still(x: float) -> np.ndarray:
    return np.tile([1.0, 0, 0, 0, x, 0, 0], (T, 1))


def _truth() -> GroundTruth:
    trajs = np.stack([_still(0.0), _still(0.3), _still(-0.3)])
    return GroundTruth("a", 1.0, ["base", "bolt1", "bolt2"], GROUPS, ["stationary"] * 3, POINTS, trajs)


def _zero_quat(traj: np.ndarray, part: int) -> np.ndarray:
    out = traj.copy()
    out[part, :, :4] = 0.0
    return out


def test_zero_and_non_finite_quaternions_are_missing_poses():
    poses = np.array([[1.0, 0, 0, 0, 0, 0, 0], [0.0, 0, 0, 0, 0, 0, 0], [np.inf, 0, 0, 0, 0, 0, 0], [1.0, 0, 0, 0, np.nan, 0, 0]])
    assert missing_poses(poses).tolist() == [False, True, True, True]
    np.testing.assert_array_equal(relative_pose_chamfer(POINTS[0], poses, poses[:1].repeat(4, 0))[1:], np.inf)


@pytest.mark.parametrize("part", [0, 1])  # the base has no identical copy, bolt1 has one
def test_a_zero_quaternion_is_scored_like_a_nan_pose(part):
    gt = _truth()
    zero = _zero_quat(gt.trajectories, part)
    nan = gt.trajectories.copy()
    nan[part] = np.nan
    cfg = MetricsConfig()
    with np.errstate(divide="ignore", invalid="ignore"):
        r_zero = evaluate_assembly(gt, zero, None, cfg, executed=zero, executed_failed=np.zeros(3, bool))
    r_nan = evaluate_assembly(gt, nan, None, cfg, executed=nan, executed_failed=np.zeros(3, bool))
    assert np.isfinite(r_zero.scd) and r_zero.scd == pytest.approx(r_nan.scd)
    assert np.isinf(r_zero.part_cd[part]) and np.isinf(r_zero.acd[part]) and np.isinf(r_zero.fcd[part])
    others = [i for i in range(3) if i != part]
    np.testing.assert_allclose(r_zero.part_cd[others], r_nan.part_cd[others])
    assert np.isnan(r_zero.trans_err_pred[part]).all() and np.isnan(r_zero.trans_err_sim[part]).all()


def test_metric_functions_take_zero_quaternions_directly():
    gt = _truth()
    zero = _zero_quat(gt.trajectories, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        assert np.isfinite(shape_chamfer(POINTS, zero[:, -1], gt.trajectories[:, -1]))
        cd, _ = match_identical_parts(POINTS, zero[:, -1], gt.trajectories[:, -1], GROUPS)
        assert np.isinf(cd[2])
        C = trajectory_chamfers(POINTS, zero, gt.trajectories)
    assert np.isinf(C[2]).all() and np.isfinite(C[:2]).all()
    assert np.isnan(translation_errors(zero, gt.trajectories)[2]).all()
