"""The simulate / simulate-gt stage on a one-assembly dataset (a block with a hole and a peg):
ROLLOUTS rows, the step with nothing to hit, a blocked prediction, a bad prediction recorded as
failed, and a rerun that reuses the cached chunk; on three such assemblies, the same rollouts
however they are grouped into chunks."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pandas as pd
import pytest

from assemblybench.io import schema
from assemblybench.stages import simulate

pytestmark = pytest.mark.slow
CONFIG = json.dumps({"sim": {"device": "cpu", "split": None, "chunk_assemblies": 1}})


def _pose_cols(pose):
    return dict(zip(schema.POSE_COLUMNS, map(float, pose)))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, peg_dataset_factory):
    root = tmp_path_factory.mktemp("dataset")
    return root, peg_dataset_factory(root, n_points=4)


def _args(config=CONFIG, **kw):
    return argparse.Namespace(config=config, log=None, setting=None, **kw)


def test_simulate_gt_inserts_the_peg(dataset, tmp_path):
    root, traj = dataset
    out = tmp_path / "gt.parquet"
    simulate.run_simulate_gt(_args(dataset=str(root), out=str(out)))
    rows = schema.read_table(out, schema.ROLLOUTS)
    assert set(rows.variant) == {"ground_truth"} and set(rows.setting) == {"gt_order"}
    assert len(rows) == 2 * 12 and not rows.blown_up.any()
    peg = rows[rows.part_id == "peg"].sort_values("k")[schema.POSE_COLUMNS].to_numpy()
    np.testing.assert_allclose(peg[:, 4:], traj["peg"][:, 4:], atol=1e-4)


def test_simulate_predictions_blocked_bad_and_resumed(dataset, tmp_path):
    root, traj = dataset
    shifted = traj["peg"].copy()
    shifted[:, 4] += 0.005  # 5 mm sideways: lands on the block
    rows = []
    for variant, peg_id in (("shifted", "peg"), ("unknown_part", "bolt")):
        for s, (pid, t) in enumerate([("block", traj["block"]), (peg_id, shifted)]):
            rows += [{"variant": variant, "setting": "standard", "assembly_id": "pegs_0", "step": s, "k": k,
                      "part_id": pid, **_pose_cols(p)} for k, p in enumerate(t)]
    preds = tmp_path / "predictions.parquet"
    schema.write_table(pd.DataFrame(rows), preds, schema.PREDICTIONS)
    out = tmp_path / "rollouts.parquet"
    simulate.run_simulate(_args(dataset=str(root), predictions=str(preds), out=str(out)))
    roll = schema.read_table(out, schema.ROLLOUTS)
    assert len(roll) == 4 * 12
    base = roll[(roll.variant == "shifted") & (roll.step == 0)]
    np.testing.assert_allclose(base[schema.POSE_COLUMNS].to_numpy(), traj["block"])  # nothing to hit: as commanded
    peg = roll[(roll.variant == "shifted") & (roll.step == 1)].sort_values("k")
    assert not peg.blown_up.any() and peg.contact.iloc[-1]
    assert peg.tz.iloc[-1] - shifted[-1, 6] == pytest.approx(0.045, abs=0.003)  # resting on the top face
    bad = roll[(roll.variant == "unknown_part") & (roll.step == 1)]
    assert bad.blown_up.all()
    rejects = schema.read_table(tmp_path / "rollouts_rejects.parquet", schema.REJECTS)
    assert list(rejects.part_id) == ["bolt"] and "not in assembly" in rejects.reason.iloc[0]
    # a rerun reuses the cached chunk and writes the same table
    chunk = next((tmp_path / "rollouts.chunks").glob("00000_*[0-9a-f].parquet"))
    stamp = chunk.stat().st_mtime_ns
    simulate.run_simulate(_args(dataset=str(root), predictions=str(preds), out=str(out)))
    assert chunk.stat().st_mtime_ns == stamp
    pd.testing.assert_frame_equal(schema.read_table(out, schema.ROLLOUTS), roll)


def test_chunking_does_not_change_the_rollouts(tmp_path, peg_dataset_factory):
    """sim.chunk_assemblies only groups assemblies into cached chunks (one Newton model per wave of
    a chunk's steps): every grouping gives the same table, bit for bit."""
    root = tmp_path / "dataset"
    traj = peg_dataset_factory(root, n_points=4, ids=("pegs_0", "pegs_1", "pegs_2"))
    rows = []
    for a, offset in enumerate((0.0, 0.005, 0.0005)):  # in, stopped on the top face, in within the clearance
        peg = traj["peg"].copy()
        peg[:, 4] += offset
        rows += [{"variant": "v", "setting": "gt_order", "assembly_id": f"pegs_{a}", "step": s, "k": k,
                  "part_id": pid, **_pose_cols(p)}
                 for s, (pid, t) in enumerate([("block", traj["block"]), ("peg", peg)]) for k, p in enumerate(t)]
    preds = tmp_path / "predictions.parquet"
    schema.write_table(pd.DataFrame(rows), preds, schema.PREDICTIONS)
    tables = []
    for chunk in (1, 2, 3):
        out = tmp_path / f"rollouts_{chunk}.parquet"
        config = json.dumps({"sim": {"device": "cpu", "split": None, "chunk_assemblies": chunk, "batch_size": 64}})
        simulate.run_simulate(_args(config=config, dataset=str(root), predictions=str(preds), out=str(out)))
        assert len(list(out.with_name(out.stem + ".chunks").glob("*[0-9a-f].parquet"))) == -(-3 // chunk)
        tables.append(schema.read_table(out, schema.ROLLOUTS))
    assert len(tables[0]) == 3 * 2 * 12
    peg_ends = tables[0][(tables[0].part_id == "peg") & (tables[0].k == 11)].sort_values("assembly_id")
    assert (peg_ends.tz.to_numpy() - traj["peg"][-1, 6] > 0.04).tolist() == [False, True, False]  # not all alike
    for other in tables[1:]:
        pd.testing.assert_frame_equal(other, tables[0], check_exact=True)
