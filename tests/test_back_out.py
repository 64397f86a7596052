"""Backing intersecting starts out along their approach: a peg started half inside a block is
moved up by the first multiple of the step that clears the margin (computed by hand), a clear
start and the base stay as they are, and the final poses never move."""

import numpy as np
import pandas as pd
import pytest

from assemblybench.experiments.back_out import BackOut, approach_direction, back_out_assembly, shifted
from assemblybench.io import schema
from assemblybench.sim.scenes import block_with_hole, peg

IDENTITY = [1.0, 0, 0, 0]
SCALE = 10.0  # the block's 10 cm side is the assembly's longest: 1 normalised unit


def path(start, end, T=5):
    return np.concatenate([np.tile(IDENTITY, (T, 1)), np.linspace(start, end, T)], axis=1)


def rows(trajectories: dict[str, np.ndarray]) -> pd.DataFrame:
    """Prediction rows of one assembly, one step per part in the dict's order."""
    out = []
    for step, (part_id, trajectory) in enumerate(trajectories.items()):
        for k, pose in enumerate(trajectory):
            out.append({"variant": "m", "setting": "gt_order", "assembly_id": "a", "step": step, "k": k,
                        "part_id": part_id, **dict(zip(schema.POSE_COLUMNS, pose))})
    return pd.DataFrame(out, columns=schema.PREDICTIONS.names)


def poses(frame: pd.DataFrame, part_id: str) -> np.ndarray:
    return frame[frame.part_id == part_id].sort_values("k")[schema.POSE_COLUMNS].to_numpy(float)


def test_a_peg_started_inside_the_block_moves_up_until_it_clears_the_margin():
    # block: 10 x 10 x 5 cm, top face at z = 5 cm; peg: 6 cm long, centred at its origin. Started
    # 3 cm off the hole's axis at z = 5 cm, half inside the solid block, approaching along -z.
    meshes = {"block": block_with_hole(), "inside": peg(), "above": peg()}
    inside = path([0.03, 0, 0.05], [0.03, 0, 0.025])
    above = path([0, 0, 0.10], [0, 0, 0.025])  # over the hole, 2 cm above the top face: clear
    given = {"block": path([0, 0, 0], [0, 0, 0]), "above": above, "inside": inside}
    out, moves = back_out_assembly(rows(given), meshes, SCALE, BackOut(margin=0.01, step=0.02, max_distance=1.0))
    moves = {m["part_id"]: m for m in moves}
    # the peg's bottom must end 1 mm (0.01 x 10 cm) above the top face: its centre at z >= 8.1 cm,
    # a move of >= 3.1 cm = 0.31; the first multiple of 0.02 is 0.32 (3.2 cm), leaving 2 mm = 0.02
    assert moves["inside"]["start_gap"] == 0.0 and moves["inside"]["cleared"]
    assert moves["inside"]["moved_by"] == pytest.approx(0.32)
    moved = poses(out, "inside")
    np.testing.assert_allclose(moved[0, 4:], [0.03, 0, 0.082], atol=1e-12)
    np.testing.assert_allclose(moved[-1], inside[-1], atol=1e-12)  # the final pose stays
    np.testing.assert_allclose(moved[:, :4], inside[:, :4])  # so do the rotations
    np.testing.assert_allclose(moved[2, 4:] - inside[2, 4:], [0, 0, 0.5 * 0.032], atol=1e-12)  # the shift fades
    # the clear start and the base are left alone; the base has nothing to clear
    assert moves["above"]["moved_by"] == 0.0 and moves["above"]["start_gap"] == pytest.approx(0.2, abs=1e-3)
    np.testing.assert_array_equal(poses(out, "above"), above)
    assert "block" not in moves


def test_a_part_that_does_not_move_backs_out_upwards():
    still = path([0.03, 0, 0.025], [0.03, 0, 0.025])
    np.testing.assert_array_equal(approach_direction(still, SCALE), [0, 0, 1.0])
    np.testing.assert_allclose(approach_direction(path([0.1, 0, 0], [0, 0, 0]), SCALE), [1.0, 0, 0])
    np.testing.assert_allclose(shifted(still, 0.04, np.array([0, 0, 1.0]))[[0, -1], 6], [0.065, 0.025])


def test_a_start_that_cannot_be_cleared_is_recorded_as_such():
    meshes = {"block": block_with_hole(), "inside": peg()}
    given = {"block": path([0, 0, 0], [0, 0, 0]), "inside": path([0.03, 0, 0.05], [0.03, 0, 0.025])}
    _, moves = back_out_assembly(rows(given), meshes, SCALE, BackOut(margin=0.01, step=0.02, max_distance=0.1))
    assert moves[0]["moved_by"] == pytest.approx(0.1) and not moves[0]["cleared"]


def test_bad_settings_are_an_error():
    with pytest.raises(ValueError, match="0 < step <= max_distance"):
        BackOut(step=0.0)
    with pytest.raises(ValueError, match="margin >= 0"):
        BackOut(margin=-0.1)
