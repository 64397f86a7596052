"""True final poses with a variant's own approach: a predicted motion keeps its shape relative to
its final pose (checked by hand for a translation and a quarter turn), a pose-only variant gets
the heuristic path from the true poses, displaced poses move by the asked share of the size in
a seeded direction with the base left in place, and a standard-order table is refused."""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from assemblybench.baselines.heuristic import heuristic_trajectories
from assemblybench.experiments.oracle_poses import carried_onto, onto_true_final
from assemblybench.io import schema

IDENTITY = [1.0, 0, 0, 0]
QUARTER_Z = [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]  # 90 degrees about z


def test_the_motion_relative_to_the_final_pose_is_carried_onto_the_true_one():
    # predicted: starts 0.2 above and a quarter turn away from its final pose at (1, 0, 0)
    predicted = np.array([[*QUARTER_Z, 1.0, 0, 0.2], [*IDENTITY, 1.0, 0, 0.0]])
    true_final = np.array([*IDENTITY, 0.0, 2.0, 0.5])
    carried = carried_onto(predicted, true_final)
    np.testing.assert_allclose(carried[-1], true_final, atol=1e-12)
    np.testing.assert_allclose(carried[0, 4:], [0.0, 2.0, 0.7], atol=1e-12)  # the same 0.2 up
    np.testing.assert_allclose(carried[0, :4], QUARTER_Z, atol=1e-12)  # the same turn


class FakeDataset:
    """Two parts: the base and a box, with their true poses and points (what ``load`` gives)."""

    def __init__(self):
        points = np.array([[[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]] * 2)
        finals = np.array([[*IDENTITY, 0, 0, 0], [*IDENTITY, 0, 0, 1.0]])
        self.record = SimpleNamespace(part_ids=["base", "box"], points=points, scale=2.0,  # longest side 0.5
                                      trajectories=np.repeat(finals[:, None], 3, axis=1))

    def load(self, assembly_id, meshes=True):
        return self.record


def predictions(setting="gt_order") -> pd.DataFrame:
    rows = []
    paths = {"base": [[*IDENTITY, 0.1, 0, 0]] * 3, "box": [[*IDENTITY, 0.3, 0, 2.0], [*IDENTITY, 0.3, 0, 1.6], [*IDENTITY, 0.3, 0, 1.2]]}
    for step, part_id in enumerate(["base", "box"]):
        for k, pose in enumerate(paths[part_id]):
            rows.append({"variant": "m", "setting": setting, "assembly_id": "a", "step": step, "k": k, "part_id": part_id,
                         **dict(zip(schema.POSE_COLUMNS, pose))})
    return pd.DataFrame(rows, columns=schema.PREDICTIONS.names)


def test_every_final_pose_becomes_the_true_one_with_the_predicted_approach():
    out = onto_true_final(predictions(), FakeDataset(), "predicted")
    box = out[out.part_id == "box"].sort_values("k")[schema.POSE_COLUMNS].to_numpy()
    np.testing.assert_allclose(box[:, 4:], [[0, 0, 1.8], [0, 0, 1.4], [0, 0, 1.0]], atol=1e-12)  # 0.8 and 0.4 above it
    base = out[out.part_id == "base"][schema.POSE_COLUMNS].to_numpy()
    np.testing.assert_allclose(base[:, 4:], 0.0, atol=1e-12)


def test_a_pose_only_variant_gets_the_heuristic_from_the_true_poses():
    dataset = FakeDataset()
    out = onto_true_final(predictions(), dataset, "heuristic")
    box = out[out.part_id == "box"].sort_values("k")[schema.POSE_COLUMNS].to_numpy()
    expected = heuristic_trajectories(dataset.record.trajectories[:, -1], list(dataset.record.points), 3,
                                      stationary=np.array([True, False]))[1]
    np.testing.assert_allclose(box, expected)
    # by hand: out along +z (from the two parts' centre at z = 0.5) by half the unit cube's diagonal
    np.testing.assert_allclose(box[0, 4:], [0, 0, 1.0 + np.sqrt(3) / 2], atol=1e-12)


def test_displaced_final_poses_move_by_the_share_of_the_size_in_a_seeded_direction():
    true = onto_true_final(predictions(), FakeDataset(), "predicted")
    out = onto_true_final(predictions(), FakeDataset(), "predicted", offset=0.1, seed=3)
    shift = (out[schema.POSE_COLUMNS].to_numpy() - true[schema.POSE_COLUMNS].to_numpy())
    box = (out.part_id == "box").to_numpy()
    np.testing.assert_allclose(shift[~box], 0.0, atol=1e-12)  # the base stays on its true pose
    np.testing.assert_allclose(shift[box, :4], 0.0, atol=1e-12)  # rotations are the true ones
    np.testing.assert_allclose(shift[box, 4:], shift[box, 4:][:1].repeat(3, axis=0), atol=1e-12)  # the whole path moves
    np.testing.assert_allclose(np.linalg.norm(shift[box, 4:][0]), 0.1 / 2.0, atol=1e-12)  # 0.1 of the side 0.5
    again = onto_true_final(predictions(), FakeDataset(), "predicted", offset=0.1, seed=3)
    other = onto_true_final(predictions(), FakeDataset(), "predicted", offset=0.1, seed=4)
    pd.testing.assert_frame_equal(out, again)
    assert not np.allclose(other[schema.POSE_COLUMNS].to_numpy(), out[schema.POSE_COLUMNS].to_numpy())
    with pytest.raises(ValueError, match="0 or more"):
        onto_true_final(predictions(), FakeDataset(), "predicted", offset=-0.01)


def test_the_standard_setting_and_unknown_choices_are_refused():
    with pytest.raises(ValueError, match="gt_order"):
        onto_true_final(predictions("standard"), FakeDataset(), "predicted")
    with pytest.raises(ValueError, match="choose one of"):
        onto_true_final(predictions(), FakeDataset(), "straight")
