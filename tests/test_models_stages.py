"""features -> train -> predict through the stage entry points, on a tiny fixture dataset."""

import argparse

import numpy as np
import pytest
import torch
import yaml

from assemblybench.features import cache as cache_mod
from assemblybench.geometry.transforms import apply_pose
from assemblybench.io import schema
from assemblybench.io.dataset import Dataset
from assemblybench.models.data import assembled_centre, to_normalised, to_world
from assemblybench.stages import features as features_stage
from assemblybench.stages import predict as predict_stage
from assemblybench.stages import train as train_stage
from test_features_cache import StubText, make_fixture

CONFIG = {
    "name": "fixture",
    "seed": 0,
    "features": {"mask_steps": 2},
    "model": {"dim": 16, "heads": 2, "order_layers": 1, "part_layers": 1, "time_layers": 1, "pointnet_channels": [16, 16, 16, 32, 64]},
    "train": {"epochs": 2, "order_epochs": 2, "batch_size": 4, "lr": 1e-3, "n_points": 32, "loss_points": 16, "device": "cpu"},
}


def parse(register, argv):
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    return parser.parse_args(argv)


def test_normalisation_round_trip_and_centre(tmp_path):
    data, _ = make_fixture(tmp_path, n_assemblies=1)
    rec = Dataset(data).load("asm00")
    c = assembled_centre(rec)
    world = np.concatenate([apply_pose(p, x) for p, x in zip(rec.final_poses(), rec.points)])
    assert np.allclose(c, 0.5 * (world.min(0) + world.max(0)))
    norm = to_normalised(rec.trajectories, c, rec.scale)
    assert np.allclose(to_world(norm, c, rec.scale), rec.trajectories)
    # normalised final assembly: centred, longest side 1 (scale = 1 / 0.4 for a 0.4 m plate)
    placed = np.concatenate([apply_pose(p, x * rec.scale) for p, x in zip(norm[:, -1], rec.points)])
    assert np.allclose(0.5 * (placed.min(0) + placed.max(0)), 0, atol=1e-6)
    assert np.ptp(placed, axis=0).max() == pytest.approx(1.0, abs=0.02)


@pytest.mark.slow
def test_stages_end_to_end(tmp_path, monkeypatch):
    torch.set_num_threads(1)
    monkeypatch.setattr(cache_mod, "build_text_encoder", lambda cfg, device: StubText())
    data, manuals = make_fixture(tmp_path, n_assemblies=5)
    cfg_file = tmp_path / "config.yaml"
    cfg_file.write_text(yaml.safe_dump(CONFIG))
    variants = tmp_path / "variants.tsv"
    variants.write_text("name\tmodel\tuse_text\tpredict_trajectory\tmask_steps\n"
                        "full\tassemblydyno\ttrue\ttrue\t0\nmpa_masked\tmanualpa\tfalse\tfalse\t2\n")
    feats = tmp_path / "features"
    args = parse(features_stage.register, ["features", "--dataset", str(data), "--manuals", str(manuals), "--out", str(feats),
                                           "--config", str(cfg_file), "--log", str(tmp_path / "f.log")])
    args.func(args)
    assert len(schema.read_table(feats / "index.parquet", schema.FEATURES_INDEX)) == 5

    for name in ("full", "mpa_masked"):
        out = tmp_path / name
        args = parse(train_stage.register, ["train", "--variant", name, "--features", str(feats), "--dataset", str(data),
                                            "--out", str(out), "--config", str(cfg_file), "--variants", str(variants),
                                            "--log", str(tmp_path / "t.log")])
        args.func(args)
        assert (out / "order.pt").exists() and (out / "trajectory.pt").exists()
        pred_file = out / "predictions.parquet"
        args = parse(predict_stage.register, ["predict", "--variant", name, "--order-model", str(out / "order.pt"),
                                              "--trajectory-model", str(out / "trajectory.pt"), "--features", str(feats),
                                              "--dataset", str(data), "--variants", str(variants), "--config", str(cfg_file),
                                              "--out", str(pred_file)])
        args.func(args)
        pred = schema.read_table(pred_file, schema.PREDICTIONS)
        assert set(pred.setting) == {"standard", "gt_order"} and set(pred.variant) == {name}
        assert set(pred.assembly_id) == set(Dataset(data).ids("test"))
        assert len(pred) == 2 * 3 * 4  # settings x parts x T
        assert np.isfinite(pred[schema.POSE_COLUMNS].to_numpy()).all()
        # world frame, metres: near the fixture's (off-centre) assembly, not near the origin of the normalised frame
        rec = Dataset(data).load("asm04")
        centre = assembled_centre(rec)
        final = pred[(pred.setting == "gt_order") & (pred.k == 3)][["tx", "ty", "tz"]].to_numpy()
        assert np.linalg.norm(final.mean(0) - centre) < 0.5  # normalised units would sit near 0, not at centre

    # a sanity baseline predicts from the cached features and the training split alone, and refuses model files
    variants.write_text("name\tmodel\tuse_text\tuse_image\tpredict_trajectory\nmean\tmean_pose\tfalse\tfalse\tfalse\n")
    base_file = tmp_path / "mean" / "predictions.parquet"
    argv = ["predict", "--variant", "mean", "--features", str(feats), "--dataset", str(data), "--variants", str(variants),
            "--config", str(cfg_file), "--out", str(base_file)]
    args = parse(predict_stage.register, argv)
    args.func(args)
    base = schema.read_table(base_file, schema.PREDICTIONS)
    assert len(base) == 2 * 3 * 4 and np.isfinite(base[schema.POSE_COLUMNS].to_numpy()).all()
    args = parse(predict_stage.register, argv + ["--order-model", str(tmp_path / "full" / "order.pt")])
    with pytest.raises(ValueError, match="takes no model files"):
        args.func(args)
    args = parse(train_stage.register, ["train", "--variant", "mean", "--features", str(feats), "--dataset", str(data),
                                        "--out", str(tmp_path / "m"), "--config", str(cfg_file), "--variants", str(variants)])
    with pytest.raises(ValueError, match="no model"):
        args.func(args)

    # a variant asking for another masking than the cache holds is refused by name
    variants.write_text("name\tmask_steps\nbad\t3\n")
    args = parse(train_stage.register, ["train", "--variant", "bad", "--features", str(feats), "--dataset", str(data),
                                        "--out", str(tmp_path / "bad"), "--config", str(cfg_file), "--variants", str(variants)])
    with pytest.raises(ValueError, match="mask_steps"):
        args.func(args)
