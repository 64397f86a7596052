"""The sanity baselines: hand-computed mean poses, their fall-backs, and predictions in the world frame."""

import numpy as np
import pytest
import torch

from assemblybench.baselines.sanity import MeanPoseTable, baseline_final_poses, mean_rotation
from assemblybench.manuals.cameras import manual_frame
from assemblybench.models.data import Sample
from assemblybench.models.predict import predict_baseline

T = 3


def sample(aid, family, kinds, finals, split_centre=(0.0, 0.0, 0.0), frame=(1.0, 0.0, 0.0, 0.0)):
    """A sample whose normalised final poses are `finals` (N, 7); earlier poses equal the final."""
    n = len(kinds)
    traj = torch.tensor(np.repeat(np.asarray(finals, float)[:, None], T, axis=1), dtype=torch.float32)
    return Sample(aid, [f"p{i}" for i in range(n)], torch.randn(n, 8, 3, generator=torch.Generator().manual_seed(0)) * 0.1,
                  traj, torch.arange(n), torch.zeros(n, 2, 4), torch.zeros(n, 5), torch.ones(n, dtype=torch.bool),
                  np.asarray(split_centre, float), 2.0, np.asarray(frame, float), family, list(kinds))


def test_mean_rotation_is_sign_blind_and_averages_opposite_turns():
    a = np.radians(20.0)
    plus, minus = [np.cos(a / 2), 0, 0, np.sin(a / 2)], [np.cos(a / 2), 0, 0, -np.sin(a / 2)]
    assert np.allclose(mean_rotation(np.array([plus, minus])), [1, 0, 0, 0])
    assert np.allclose(mean_rotation(np.array([plus, -np.array(plus)])), plus)


def test_mean_pose_falls_back_from_kind_to_family_step_to_step():
    ident = [1.0, 0, 0, 0]
    train = [
        sample("a", "hinge", ["leaf", "pin"], [ident + [0.1, 0, 0], ident + [0, 0.2, 0]]),
        sample("b", "hinge", ["leaf", None], [ident + [0.3, 0, 0], ident + [0, 0.4, 0]]),
        sample("c", "gears", [None, None], [ident + [0, 0, 0.5], ident + [0, 0, 0.7]]),
    ]
    table = MeanPoseTable(train)
    assert np.allclose(table.pose("hinge", "leaf", 1)[4:], [0.2, 0, 0])  # kind: mean of a0 and b0
    assert np.allclose(table.pose("hinge", "bolt", 1)[4:], [0, 0.3, 0])  # unknown kind: hinge parts at step 1
    assert np.allclose(table.pose("wheel", None, 0)[4:], [0.4 / 3, 0, 0.5 / 3])  # unknown family: every part at step 0
    assert np.allclose(table.pose("wheel", None, 9), [1, 0, 0, 0, 0, 0, 0])  # nothing matches: the origin
    test = sample("t", "hinge", ["leaf", "pin"], [ident + [9, 9, 9]] * 2)
    assert np.allclose(baseline_final_poses("origin_identity", test, np.arange(2)), [[1, 0, 0, 0, 0, 0, 0]] * 2)
    assert np.allclose(baseline_final_poses("mean_pose", test, np.arange(2), table)[:, 4:], [[0.2, 0, 0], [0, 0.2, 0]])
    with pytest.raises(ValueError, match="unknown baseline"):
        baseline_final_poses("median", test, np.arange(2))


def test_baseline_predictions_are_world_poses_with_the_heuristic_path():
    ident = [1.0, 0, 0, 0]
    train = [sample("a", "hinge", ["leaf", "pin"], [ident + [0.0, 0, 0], ident + [0.2, 0, 0]])]
    centre, frame = np.array([1.0, 2.0, 3.0]), manual_frame(90.0)
    test = sample("t", "hinge", ["leaf", "pin"], [ident + [0, 0, 0]] * 2, centre, frame)
    table = predict_baseline("mean_pose", "mean_pose", [test], train, seed=0)
    assert set(table.setting) == {"standard", "gt_order"} and len(table) == 2 * 2 * T
    gt = table[table.setting == "gt_order"].sort_values(["step", "k"])
    pin_final = gt[(gt.step == 1) & (gt.k == T - 1)][["tx", "ty", "tz"]].to_numpy()[0]
    # 0.2 normalised units along the manual frame's x (the camera at azimuth 90: world +y), / scale 2, + centre
    assert np.allclose(pin_final, centre + [0.0, 0.1, 0.0])
    base = gt[gt.step == 0][["tx", "ty", "tz"]].to_numpy()
    assert np.allclose(base, base[0])  # the first part does not move
    pin = gt[gt.step == 1][["tx", "ty", "tz"]].to_numpy()
    assert not np.allclose(pin[0], pin[-1])  # the heuristic path comes in from outside
