"""Camera choice (appendix): hand-computed scores on a tiny example."""

import numpy as np

from assemblybench.manuals.camera_choice import pixel_counts, rank_cameras, visibility_scores
from assemblybench.manuals.cameras import isometric_cameras


def test_scores_match_hand_computation():
    # 2 cameras x 3 parts; part 2 is never visible at its own step
    n_A = np.array([[10, 0, 0], [20, 5, 0]])
    n_F = np.array([[10, 0, 7], [0, 5, 0]])
    s = visibility_scores(n_A, n_F, lam=0.05)
    np.testing.assert_allclose(s[0], [2 * np.log(1.5), 0.0, 0.0])  # part 2: n_A = 0 -> 0 despite n_F = 7
    np.testing.assert_allclose(s[1], [np.log(2.0), 2 * np.log(1.25), 0.0])
    ranking = rank_cameras(n_A, n_F, lam=0.05)
    # normalised: part 0 -> [1, log 2 / (2 log 1.5)], part 1 -> [0, 1], part 2 skipped
    expected = [1.0, np.log(2.0) / (2 * np.log(1.5)) + 1.0]
    np.testing.assert_allclose(ranking.scores, expected)
    assert ranking.ranks.tolist() == [1, 0] and ranking.best == 1
    assert ranking.invisible_parts.tolist() == [False, False, True]


def test_ties_keep_camera_order():
    ranking = rank_cameras(np.ones((3, 2)), np.ones((3, 2)))
    assert ranking.ranks.tolist() == [0, 1, 2]


def test_pixel_counts_from_step_maps():
    maps = np.full((2, 4, 4), -1)
    maps[0, :2, :2] = 0  # step 0: part 0 covers 4 pixels
    maps[1, :2, :2] = 0
    maps[1, 0, 0] = 1  # step 1: part 1 covers 3 pixels, hiding one of part 0
    maps[1, 3, 1:3] = 1
    n_A, n_F = pixel_counts(maps, 2)
    assert n_A.tolist() == [4, 3] and n_F.tolist() == [3, 3]


def test_eight_isometric_cameras_distinct_and_orthonormal():
    cams = isometric_cameras()
    assert len(cams) == 8 and len({c.name for c in cams}) == 8
    for c in cams:
        r, u, f = c.basis()
        np.testing.assert_allclose(np.stack([r, u, f]) @ np.stack([r, u, f]).T, np.eye(3), atol=1e-12)
        assert abs(r[2]) < 1e-12  # right stays horizontal (z up)
        assert np.isclose(np.degrees(np.arcsin(-f[2])), c.elevation_deg)
