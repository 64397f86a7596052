"""sim.max_assemblies: the seeded subset of the sim split that is simulated is deterministic,
nested in the split and in larger subsets, and the same for every stage that picks it (the
simulate stage, simulate-gt, the friction replays, the evaluate stage, the post-processing)."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pandas as pd
import pytest

from assemblybench.config import schema as config_schema
from assemblybench.experiments.friction import arm_predictions
from assemblybench.io import schema
from assemblybench.io.dataset import Dataset
from assemblybench.metrics.evaluate import ground_truth, in_subset, simulated_subset
from assemblybench.sim.config import SimConfig, simulated_ids, subset_ids
from assemblybench.sim.tasks import gt_predictions, subset_predictions

IDS = [f"a{i:02d}" for i in range(30)]
T = 2


def test_subset_is_deterministic_sorted_and_nested():
    first = subset_ids(IDS, 8, seed=0)
    assert first == subset_ids(list(reversed(IDS)), 8, seed=0)  # the order ids come in does not matter
    assert len(first) == 8 and first == sorted(first) and set(first) <= set(IDS)
    # a larger subset keeps the smaller one: one permutation, a longer prefix
    previous = set()
    for n in range(1, 31):
        now = set(subset_ids(IDS, n, seed=0))
        assert len(now) == n and previous <= now
        previous = now
    assert subset_ids(IDS, 0, seed=0) == IDS and subset_ids(IDS, 31, seed=0) == IDS
    assert subset_ids(IDS, 8, seed=1) != first  # the seed chooses it
    with pytest.raises(ValueError, match="max_assemblies"):
        subset_ids(IDS, -1, seed=0)


def test_sim_defaults_agree_with_the_schema():
    sim = config_schema()["properties"]["sim"]["properties"]
    assert {name: spec["default"] for name, spec in sim.items()} == asdict(SimConfig())
    assert SimConfig().max_assemblies == 0


@pytest.fixture
def dataset(tmp_path):
    """12 test and 3 train assemblies of two parts (a base and a plate), in dataset layout."""
    cube = ((np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) - 0.25) * 0.02).tolist()
    tables = {name: [] for name in ("assemblies", "parts", "points", "trajectories", "steps")}
    for i in range(15):
        aid = f"asm{i:02d}"
        tables["assemblies"].append({"assembly_id": aid, "source": "synthetic", "family": "test", "n_parts": 2,
                                     "split": "test" if i < 12 else "train", "seed": 0, "scale": 2.0, "plan_time_s": 0.0})
        for step, (pid, cat) in enumerate([("base", "stationary"), ("plate", "translational")]):
            tables["parts"].append({"assembly_id": aid, "part_id": pid, "name": pid, "kind": None, "group_id": step,
                                    "mesh_path": f"meshes/{aid}/{pid}.obj", "extent_x": 0.02, "extent_y": 0.02,
                                    "extent_z": 0.02, "volume": 1e-6, "n_points": 4})
            tables["points"].append({"assembly_id": aid, "part_id": pid, "points": cube})
            tables["steps"].append({"assembly_id": aid, "step": step, "part_id": pid, "category": cat, "text": None,
                                    "diagram_path": None, "segmentation_path": None, "flag": None})
            tables["trajectories"] += [{"assembly_id": aid, "step": step, "k": k, "part_id": pid,
                                        **dict(zip(schema.POSE_COLUMNS, [1.0, 0, 0, 0, 0, 0, 0.1 * step * (1 - k)]))}
                                       for k in range(T)]
    for name, rows in tables.items():
        schema.write_table(pd.DataFrame(rows), tmp_path / f"{name}.parquet", getattr(schema, name.upper()))
    return Dataset(tmp_path)


def test_every_caller_picks_the_same_subset(dataset):
    config = SimConfig(split="test", max_assemblies=5)
    chosen = simulated_ids(dataset, config, seed=3)
    assert chosen == subset_ids(dataset.ids("test"), 5, seed=3) and set(chosen) <= set(dataset.ids("test"))
    # the simulate stage, for every variant and setting
    preds = gt_predictions(dataset, None).drop(columns=["variant", "setting"])
    preds = pd.concat([preds.assign(variant=v, setting=s) for v in ("a", "b") for s in ("standard", "gt_order")])
    kept = subset_predictions(preds, dataset, config, seed=3)
    for _, rows in kept.groupby(["variant", "setting"]):
        assert sorted(rows.assembly_id.unique()) == chosen
    # simulate-gt and the friction replays (offset starts too)
    assert sorted(gt_predictions(dataset, "test", 5, seed=3).assembly_id.unique()) == chosen
    assert sorted(arm_predictions(dataset, "test", 0.005, 3, 5).assembly_id.unique()) == chosen
    # the evaluate stage, evaluate-gt-sim, the friction table and the post-processing
    assert simulated_subset(dataset, config, seed=3) == set(chosen)
    assert [g.assembly_id for g in in_subset(ground_truth(dataset, "test"), simulated_subset(dataset, config, 3))] == chosen
    # 0: the simulate stage keeps every prediction and the evaluate stage every assembly
    every = SimConfig(split="test")
    assert subset_predictions(preds, dataset, every, seed=3) is preds and simulated_subset(dataset, every, 3) is None
    assert sorted(gt_predictions(dataset, "test").assembly_id.unique()) == dataset.ids("test")


def test_evaluated_subset_is_the_predicted_one(dataset):
    """metrics.max_assemblies (the fit table's share of the training split): the evaluate stage
    scores the same seeded subset that the predict stage predicts (``load_samples`` takes
    ``subset_ids`` too), nested in larger ones; 0 keeps the whole split."""
    chosen = [g.assembly_id for g in ground_truth(dataset, "test", 4, seed=3)]
    assert chosen == subset_ids(dataset.ids("test"), 4, seed=3) and len(chosen) == 4
    assert set(chosen) <= {g.assembly_id for g in ground_truth(dataset, "test", 6, seed=3)}
    assert [g.assembly_id for g in ground_truth(dataset, "test", 0, seed=3)] == dataset.ids("test")
