"""Bad input of the learned stages: too many parts, and a loss that turns NaN mid-training."""

import logging

import numpy as np
import pytest
import torch

import assemblybench.training.loop as train_mod
from assemblybench.io.dataset import Dataset
from assemblybench.models import data as data_mod
from assemblybench.models.config import Variant
from assemblybench.training.loop import fit
from test_features_cache import make_fixture
from test_models_training import MODEL, config, synthetic


def fake_features(features_dir, assembly_id, n_parts=3, K=4, C=10, E=6):
    return {"part_ids": [f"p{i}" for i in range(n_parts)], "image": torch.zeros(n_parts, K, C),
            "image_masked": torch.zeros(n_parts, K, C), "text": torch.zeros(n_parts, E),
            "visible": torch.ones(n_parts, dtype=torch.bool), "visible_masked": torch.ones(n_parts, dtype=torch.bool),
            "manual_frame": np.array([1.0, 0.0, 0.0, 0.0])}


def test_an_assembly_beyond_max_parts_is_skipped_by_name(tmp_path, monkeypatch, caplog):
    monkeypatch.setattr(data_mod, "load_cached", fake_features)
    root, _ = make_fixture(tmp_path, n_assemblies=3, n_parts=3)  # splits train, val, test; 3 parts each
    dataset = Dataset(root)
    kept = data_mod.load_samples(dataset, tmp_path, "train", 16, 0, False, max_parts=3)
    assert [s.assembly_id for s in kept] == ["asm00"] and kept[0].n_parts == 3  # at the limit: kept whole
    with caplog.at_level(logging.WARNING, logger=data_mod.__name__):
        skipped = data_mod.load_samples(dataset, tmp_path, "train", 16, 0, False, max_parts=2)
    assert skipped == []
    assert "asm00: 3 parts exceed model.max_parts = 2" in caplog.text
    # the test split the same way: no sample, so the predict stage writes no rows for it
    assert data_mod.load_samples(dataset, tmp_path, "test", 16, 0, False, max_parts=2) == []


def test_a_nan_loss_stops_training_naming_the_epoch_and_keeps_the_last_good_checkpoint(tmp_path, monkeypatch):
    torch.set_num_threads(1)
    train = [synthetic(i, 3) for i in range(4)]
    real_losses = train_mod.trajectory_losses
    calls = {"n": 0}

    def nan_from_epoch_2(*args, **kw):  # batch_size 4: one training step per epoch (and no val set)
        calls["n"] += 1
        terms = real_losses(*args, **kw)
        if calls["n"] > 2:
            terms["L_T"] = terms["L_T"] * float("nan")
        return terms

    monkeypatch.setattr(train_mod, "trajectory_losses", nan_from_epoch_2)
    with pytest.raises(FloatingPointError, match=r"tiny/trajectory epoch 2: non-finite loss \(L_T\).*keeps epoch 1"):
        fit("trajectory", Variant("tiny"), MODEL, config(epochs=5), train, [], tmp_path)
    last = torch.load(tmp_path / "trajectory_last.pt", weights_only=True)
    assert last["epoch"] == 1
    assert all(torch.isfinite(v.float()).all() for v in last["model_state"].values())
    assert not (tmp_path / "trajectory.pt").exists()  # no final model from a failed run


def test_a_non_finite_gradient_stops_before_the_update(monkeypatch):
    torch.set_num_threads(1)
    net = torch.nn.Linear(2, 1)
    before = {k: v.clone() for k, v in net.state_dict().items()}
    optimiser = torch.optim.AdamW(net.parameters(), lr=0.1)

    net.weight.register_hook(lambda grad: grad * float("inf"))  # a finite loss whose gradient overflows
    step = lambda model, batch: {"total": model(batch).sum()}  # noqa: E731

    with pytest.raises(FloatingPointError, match="epoch 7: non-finite gradient norm"):
        train_mod.optimiser_step(net, optimiser, step, [0], [2], lambda items: torch.ones(1, 2), None, 1.0,
                                 label="x/trajectory epoch 7")
    assert all(torch.equal(before[k], v) for k, v in net.state_dict().items())
