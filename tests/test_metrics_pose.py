"""Final-pose, trajectory, units and breakdown metrics on hand-made assemblies."""

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from assemblybench.metrics.breakdown import by_category, by_step_count, per_frame_bands, step_bins, text_effect
from assemblybench.metrics.config import MetricsConfig
from assemblybench.metrics.evaluation import GroundTruth, evaluate_assembly
from assemblybench.metrics.final_pose import match_identical_parts, part_accuracy, shape_chamfer, success
from assemblybench.metrics.trajectory import average_chamfer, final_chamfer, trajectory_chamfers, translation_errors
from assemblybench.metrics.units import normalise

IDENTITY = np.array([1.0, 0, 0, 0])


def poses(*translations):
    return np.array([np.r_[IDENTITY, t] for t in translations], float)


ROD = np.array([[0.0, 0, 0], [0.1, 0, 0]])  # a two-point part


def test_shape_chamfer_of_a_known_offset():
    pts = np.zeros((2, 1, 3))  # single-point parts
    gt = poses([0, 0, 0], [1, 0, 0])
    pred = poses([0, 0, 0], [1, 0, 0.1])
    # each direction: mean(0, 0.01) = 0.005
    assert shape_chamfer(pts, pred, gt) == pytest.approx(0.01)
    pred[1] = np.nan  # a missing part leaves the predicted shape
    # pred -> gt: 0; gt -> pred: mean(0, 1) = 0.5
    assert shape_chamfer(pts, pred, gt) == pytest.approx(0.5)
    assert np.isnan(shape_chamfer(pts, np.full_like(gt, np.nan), gt))


def test_swap_of_identical_parts_is_correct():
    pts = np.stack([ROD, ROD])
    gt = poses([0, 0, 0], [1, 0, 0])
    swapped = gt[::-1].copy()
    cd, partner = match_identical_parts(pts, swapped, gt, np.array([0, 0]))
    np.testing.assert_allclose(cd, 0, atol=1e-12)
    np.testing.assert_array_equal(partner, [1, 0])
    assert part_accuracy(cd) == 1.0 and success(cd) == 1.0


def test_swap_of_different_parts_is_wrong():
    pts = np.stack([ROD, ROD])
    gt = poses([0, 0, 0], [1, 0, 0])
    cd, partner = match_identical_parts(pts, gt[::-1].copy(), gt, np.array([0, 1]))
    # rod {0, 0.1} moved by 1 along x to {1, 1.1}: nearest distances 0.9 and 1.0
    # each way -> 2 * (0.81 + 1.0) / 2
    np.testing.assert_allclose(cd, [1.81, 1.81])
    np.testing.assert_array_equal(partner, [0, 1])
    assert part_accuracy(cd) == 0.0 and success(cd) == 0.0


def test_pa_threshold_is_inclusive_and_sr_needs_every_part():
    cd = np.array([0.0, 0.01, 0.0100001, np.inf])
    assert part_accuracy(cd, 0.01) == 0.5
    assert success(cd[:2], 0.01) == 1.0 and success(cd, 0.01) == 0.0


def test_missing_part_in_a_group_fails_only_itself():
    pts = np.stack([ROD, ROD, ROD])
    gt = poses([0, 0, 0], [1, 0, 0], [2, 0, 0])
    pred = gt[[2, 0, 1]].copy()
    pred[0] = np.nan
    cd, _ = match_identical_parts(pts, pred, gt, np.array([0, 0, 0]))
    assert cd[0] == np.inf and cd[1] == pytest.approx(0) and cd[2] == pytest.approx(0)


def test_acd_fcd_of_a_known_trajectory():
    pts = np.zeros((2, 1, 3))
    gt = np.stack([poses([0, 0, 0])] * 3, axis=1).repeat(2, axis=0)  # (2, 3, 7) at rest
    ex = gt.copy()
    ex[0, :, 4] = [0, 0.1, 0.2]  # part 0 drifts along x; single points: CD = 2 d^2
    C = trajectory_chamfers(pts, ex, gt, failed=np.array([False, True]))
    np.testing.assert_allclose(C[0], [0, 0.02, 0.08])
    assert np.isinf(C[1]).all()
    assert average_chamfer(C)[0] == pytest.approx(0.1 / 3) and final_chamfer(C)[0] == pytest.approx(0.08)
    np.testing.assert_allclose(translation_errors(ex, gt)[0], [0, 0.1, 0.2])


def test_trajectory_compares_with_the_matched_partner():
    pts = np.stack([ROD, ROD])
    gt = np.stack([poses([0, 0, 0], [0, 0, 1]), poses([1, 0, 0], [1, 0, 1])], axis=0)  # (2, T=2, 7)
    ex = gt[::-1].copy()
    C = trajectory_chamfers(pts, ex, gt, partner=np.array([1, 0]))
    np.testing.assert_allclose(C, 0, atol=1e-12)
    np.testing.assert_allclose(translation_errors(ex, gt, np.array([1, 0])), 0)


def random_assembly(rng, n=4, T=5, unit=1.0):
    pts = rng.normal(size=(n, 30, 3)) * 0.05
    q = Rotation.random(n * T, random_state=7).as_quat(scalar_first=True).reshape(n, T, 4)
    t = rng.normal(size=(n, T, 3)) * 0.2
    traj = np.concatenate([q, t], axis=-1)
    return pts, traj


def test_metrics_do_not_depend_on_the_unit():
    rng = np.random.default_rng(0)
    pts, gt_traj = random_assembly(rng)
    pred = gt_traj + rng.normal(size=gt_traj.shape) * 0.01
    ex = gt_traj + rng.normal(size=gt_traj.shape) * 0.02
    cfg = MetricsConfig()
    out = []
    for unit in (1.0, 1000.0):  # metres, millimetres
        def mm(a):
            a = a.copy()
            a[..., 4:] *= unit
            return a
        gt = GroundTruth("a", 2.0 / unit, list("abcd"), np.array([0, 1, 1, 2]), ["stationary"] * 4, pts * unit, mm(gt_traj))
        out.append(evaluate_assembly(gt, mm(pred), np.array([0, 2, 1, 3.0]), cfg, mm(ex), np.zeros(4, bool)))
    a, b = out
    assert a.scd == pytest.approx(b.scd, rel=1e-9) and a.kd == b.kd
    np.testing.assert_allclose(a.part_cd, b.part_cd, rtol=1e-9)
    np.testing.assert_allclose(a.acd, b.acd, rtol=1e-9)
    np.testing.assert_allclose(a.trans_err_sim, b.trans_err_sim, rtol=1e-9)


def test_scale_is_applied_squared_to_chamfer_and_centres_the_assembly():
    pts = np.zeros((2, 1, 3))
    gt = np.stack([poses([0, 0, 0], [0, 0, 0])] * 2, axis=1)  # (2 parts, T = 2, 7)
    gt[1, :, 4] = 4.0  # assembled bbox from x = 0 to 4, centre 2
    norm = normalise(pts, gt, 0.25, gt + 0.0)
    np.testing.assert_allclose(norm.trajectories[0][:, -1, 4], [-0.5, 0.5])
    pred = gt.copy()
    pred[1, :, 6] += 0.4  # 0.4 m off -> 0.1 normalised -> CD 2 * 0.01
    g = GroundTruth("a", 0.25, ["p", "q"], np.array([0, 1]), ["stationary", "translational"], pts, gt)
    r = evaluate_assembly(g, pred, None, MetricsConfig())
    np.testing.assert_allclose(r.part_cd, [0, 0.02])
    assert np.isnan(r.kd)


def test_by_category_pools_parts():
    cats = np.array(["stationary", "rotational", "rotational", "rotational"])
    acd = np.array([0.0, 1.0, 2.0, np.inf])
    frame = by_category(cats, acd, acd, np.array([True, True, False, False]), np.array([True, False, False, False])).set_index("category")
    assert frame.loc["rotational", "macd"] == 2.0 and frame.loc["rotational", "pa"] == pytest.approx(1 / 3)
    assert frame.loc["rotational", "sim_pa"] == 0.0 and frame.loc["stationary", "n_parts"] == 1
    with pytest.raises(ValueError):
        by_category(np.array(["wobbly"]), None, None, np.array([True]), None)


def test_step_bins_and_intervals():
    np.testing.assert_array_equal(step_bins([2, 3, 4, 7, 30], [2, 4, 6]), [2, 2, 4, 6, 6])
    frame = by_step_count(np.array([2, 2, 5, 5]), np.array([1.0, 0.5, 0.0, 0.0]), np.array([1, 0, 0, 0]), [2, 4], n_resamples=200)
    two = frame.set_index("bin").loc[2]
    assert two.pa == 0.75 and two.sr == 0.5 and two.n == 2 and 0.5 <= two.pa_lo <= two.pa_hi <= 1.0
    assert two.sr_lo < 0.5 < two.sr_hi


def test_per_frame_bands_ignore_missing_parts():
    errors = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, np.nan]])
    np.testing.assert_allclose(per_frame_bands(errors), [[1.5, 0], [2, 0], [2.5, 0]])


def test_text_effect_median_difference_per_bin():
    idx = pd.MultiIndex.from_tuples([("a", str(i)) for i in range(4)], names=["assembly_id", "part_id"])
    ablation = pd.Series([0.001, 0.001, 0.1, 0.1], index=idx)
    full = pd.Series([0.001, 0.0005, 0.06, 0.1], index=idx)
    frame = text_effect(full, ablation, n_bins=2)
    assert list(frame.n) == [2, 2]
    np.testing.assert_allclose(frame.median_diff, [0.00025, 0.02])
    np.testing.assert_allclose(frame.median_rel_diff, [0.25, 0.2])
