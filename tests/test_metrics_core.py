"""Chamfer, ordering, quantiles and intervals on hand-made inputs."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from assemblybench.metrics.chamfer import chamfer_distance, relative_pose_chamfer
from assemblybench.metrics.ordering import kendall_tau, match_identical_steps
from assemblybench.metrics.stats import bootstrap_interval, quantiles, wilson_interval
from assemblybench.metrics.units import place


def test_chamfer_of_a_known_offset():
    x = np.array([[0.0, 0, 0], [1, 0, 0]])
    # every nearest neighbour is 0.5 away: 0.25 each way, summed
    assert chamfer_distance(x, x + [0, 0, 0.5]) == pytest.approx(0.5)


def test_chamfer_means_each_direction_separately():
    x = np.array([[0.0, 0, 0]])
    y = np.array([[0.0, 0, 0], [2, 0, 0]])
    # x -> y: 0; y -> x: mean(0, 4) = 2
    assert chamfer_distance(x, y) == pytest.approx(2.0)
    assert chamfer_distance(y, x) == pytest.approx(2.0)


def test_chamfer_of_nan_is_inf():
    assert chamfer_distance(np.full((2, 3), np.nan), np.zeros((2, 3))) == np.inf


def test_relative_pose_chamfer_matches_direct_chamfer():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(50, 3)) * [1, 0.5, 0.2]
    qa = Rotation.random(4, random_state=1).as_quat(scalar_first=True)
    qb = Rotation.random(4, random_state=2).as_quat(scalar_first=True)
    a = np.concatenate([qa, rng.normal(size=(4, 3))], axis=1)
    b = np.concatenate([qb, rng.normal(size=(4, 3))], axis=1)
    fast = relative_pose_chamfer(pts, a, b)
    direct = [chamfer_distance(place(pts[None], a[k][None])[0], place(pts[None], b[k][None])[0]) for k in range(4)]
    np.testing.assert_allclose(fast, direct, rtol=1e-9)
    b[2, 5] = np.nan
    assert relative_pose_chamfer(pts, a, b)[2] == np.inf


def test_kendall_tau_hand_values():
    assert kendall_tau([0, 1, 2, 3], [3, 2, 1, 0]) == pytest.approx(-1.0)
    assert kendall_tau([0, 1, 2, 3], [0, 1, 2, 3]) == pytest.approx(1.0)
    # one discordant pair of six: (5 - 1) / 6
    assert kendall_tau([0, 1, 2, 3], [0, 2, 1, 3]) == pytest.approx(2 / 3)
    assert kendall_tau([0, 1], [1, 0]) == pytest.approx(-1.0)


def test_kendall_tau_ties_and_constant_predictions():
    # tau-b with one tie in the prediction: n_c = 2, n_d = 0, n_0 = 3, n_2 = 1 -> 2 / sqrt(3 * 2)
    assert kendall_tau([0, 1, 2], [0, 1, 1]) == pytest.approx(2 / np.sqrt(6))
    assert kendall_tau([0, 1, 2], [1, 1, 1]) == 0.0
    with pytest.raises(ValueError):
        kendall_tau([0], [0])


def test_kendall_tau_missing_parts_rank_last():
    # the missing part goes after 0 and 1: same as a perfect order
    assert kendall_tau([0, 1, 2], [0, 1, np.nan]) == pytest.approx(1.0)
    # missing the first part: order (1, 2, 0) -> n_c = 1, n_d = 2 -> -1/3
    assert kendall_tau([0, 1, 2], [np.nan, 0, 1]) == pytest.approx(-1 / 3)
    assert kendall_tau([0, 1, 2], [np.nan] * 3) == 0.0


def test_identical_parts_are_interchangeable_in_the_order():
    groups = np.array([0, 1, 1, 2])
    # the two identical parts (steps 1 and 2) swapped: not a discordance
    assert kendall_tau([0, 1, 2, 3], [0, 2, 1, 3], groups) == pytest.approx(1.0)
    np.testing.assert_array_equal(match_identical_steps([0, 1, 2, 3], [0, 2, 1, 3], groups), [0, 2, 1, 3])
    # different parts swapped: counted
    assert kendall_tau([0, 1, 2, 3], [1, 0, 2, 3], groups) == pytest.approx(2 / 3)


def test_group_aware_and_plain_tau_on_a_swap_of_identical_parts():
    # parts 1 and 2 identical; predicted steps (1, 2, 0, 3): part 0 comes after part 2
    # and the identical pair is swapped. Pairs (i < j) in true order:
    #   plain: (0,1) C, (0,2) D, (0,3) C, (1,2) D, (1,3) C, (2,3) C -> (4 - 2) / 6 = 1/3
    #   grouped: the pair's true steps go to part 2 then part 1, true = (0, 2, 1, 3):
    #            only (0,2) stays discordant -> (5 - 1) / 6 = 2/3
    groups = np.array([0, 1, 1, 2])
    pred = [1, 2, 0, 3]
    assert kendall_tau([0, 1, 2, 3], pred) == pytest.approx(1 / 3)
    assert kendall_tau([0, 1, 2, 3], pred, groups) == pytest.approx(2 / 3)


def test_quantiles_of_a_known_list():
    np.testing.assert_allclose(quantiles([5, 1, 3, 2, 4]), [2, 3, 4])
    np.testing.assert_allclose(quantiles([1, 2, 3, 4]), [1.75, 2.5, 3.25])
    q = quantiles([1, 2, 3, np.inf])
    assert q[0] == pytest.approx(1.75) and q[1] == pytest.approx(2.5) and q[2] == np.inf
    with pytest.raises(ValueError):
        quantiles([1, np.nan])


def test_wilson_interval_known_value():
    lo, hi = wilson_interval(5, 10, 0.95)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson_interval(0, 10, 0.95)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)


def test_bootstrap_interval_brackets_the_mean_and_is_seeded():
    assert bootstrap_interval([0.5, 0.5, 0.5]) == (0.5, 0.5)
    values = np.r_[np.zeros(20), np.ones(20)]
    lo, hi = bootstrap_interval(values, 0.95, 500, seed=3)
    assert lo < 0.5 < hi and (lo, hi) == bootstrap_interval(values, 0.95, 500, seed=3)
