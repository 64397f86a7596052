"""Physics post-processing pushes two overlapping boxes apart, symmetrically, along the overlap."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from assemblybench.geometry.frames import to_canonical
from assemblybench.sim.config import SimConfig
from assemblybench.sim.postprocess import resolve_interpenetrations

pytestmark = pytest.mark.slow


def test_overlapping_boxes_are_pushed_apart():
    box, pose = to_canonical(trimesh.creation.box((0.02, 0.02, 0.02)))
    a, b = pose.copy(), pose.copy()
    b[4] = 0.015  # 5 mm overlap along x
    out = resolve_interpenetrations([box, box], np.stack([a, b]), SimConfig(device="cpu"))
    gap = out[1, 4] - out[0, 4]
    assert gap == pytest.approx(0.02, abs=2e-4)  # touching, no longer overlapping
    assert out[0, 4] == pytest.approx(-0.0025, abs=2e-4)  # equal masses: each moves half the overlap
    assert np.abs(out[:, 5:]).max() < 1e-4  # nothing moves across the overlap direction


def test_separate_boxes_stay_put():
    box, pose = to_canonical(trimesh.creation.box((0.02, 0.02, 0.02)))
    b = pose.copy()
    b[4] = 0.03
    poses = np.stack([pose, b])
    out = resolve_interpenetrations([box, box], poses, SimConfig(device="cpu"))
    np.testing.assert_allclose(out[:, 4:], poses[:, 4:], atol=1e-6)
