"""The approach reach and cosine of predicted against true trajectories, worked out by hand."""

import numpy as np
import pytest

from assemblybench.metrics.approach import approach_agreement
from assemblybench.metrics.evaluation import approach_rows


def path(start, end, T=4):
    """(T, 7) straight path, identity rotation."""
    out = np.zeros((T, 7))
    out[:, 0] = 1.0
    out[:, 4:] = np.linspace(start, end, T)
    return out


def test_reach_is_the_share_of_the_true_approach_covered_along_its_direction():
    true = np.stack([path([0, 0, 0], [0, 0, 0]),  # the base: does not move
                     path([0, 0, 0.2], [0, 0, 0]),  # lowered from 0.2 above
                     path([0.5, 0, 0], [0.1, 0, 0])])  # pushed in along -x by 0.4
    pred = np.stack([path([0, 0, 0.1], [0, 0, 0]),
                     path([0.05, 0, 0.1], [0, 0, 0]),  # half as high, a little to the side
                     path([0.1, 0.4, 0], [0.1, 0, 0])])  # from the side, at right angles
    reach, cosine, length = approach_agreement(pred, true)
    assert length == pytest.approx([0.0, 0.2, 0.4])
    assert np.isnan(reach[0]) and np.isnan(cosine[0])
    assert reach[1] == pytest.approx(0.5)
    assert cosine[1] == pytest.approx(0.1 / np.hypot(0.05, 0.1))
    assert reach[2] == pytest.approx(0.0) and cosine[2] == pytest.approx(0.0)


def test_reach_compares_with_the_matched_part_and_a_missing_pose_gives_nan():
    true = np.stack([path([0, 0, 0.2], [0, 0, 0]), path([0, 0.3, 0], [0, 0, 0])])
    pred = np.stack([path([0, 0.3, 0], [0, 0, 0]), path([0, 0, 0.2], [0, 0, 0])])  # each took the other's path
    reach, _, length = approach_agreement(pred, true, partner=np.array([1, 0]))
    assert reach == pytest.approx([1.0, 1.0]) and length == pytest.approx([0.3, 0.2])  # the partner's length
    pred[0, 0, 4] = np.nan
    reach, cosine, _ = approach_agreement(pred, true, partner=np.array([1, 0]))
    assert np.isnan(reach[0]) and np.isnan(cosine[0]) and reach[1] == pytest.approx(1.0)


def test_approach_rows_count_the_moving_parts_and_take_quartiles():
    class Result:  # what approach_rows reads of an AssemblyResult
        def __init__(self, reach, cosine):
            self.approach_reach, self.approach_cos = np.array(reach), np.array(cosine)

    results = [Result([np.nan, 0.2, 0.0], [np.nan, 1.0, np.nan]),  # a prediction that does not move: no cosine
               Result([np.nan, 0.6, 1.0], [np.nan, 0.5, 0.0])]
    rows = {r["metric"]: r["value"] for r in approach_rows(results, [0.25, 0.5, 0.75])}
    assert rows["n_approaches"] == 4
    assert rows["approach_reach_q50"] == pytest.approx(0.4)  # median of 0, 0.2, 0.6, 1
    assert rows["approach_cos_q50"] == pytest.approx(0.5)  # median of 1, 0.5, 0
