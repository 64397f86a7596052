"""Which weights a training run keeps, how long it trains, and on what: validation
selection, a step budget, nested training subsets, no resuming past a run's epochs."""

import pandas as pd
import torch

from assemblybench.io import schema
from assemblybench.models.config import Variant
from assemblybench.models.data import nested_subset
from assemblybench.training.loop import epochs_of, fit
from test_models_training import MODEL, config, synthetic


def val_curve(path):
    curve = schema.read_table(path, schema.TRAINING_CURVE)
    return curve[curve.component == "val_total"].set_index("epoch").value


def test_epochs_follow_the_step_budget():
    cfg = config(epochs=15, order_epochs=30, batch_size=16, steps=100)
    assert epochs_of("trajectory", cfg, 48) == 34  # 3 batches an epoch
    assert epochs_of("trajectory", cfg, 160) == 10
    assert epochs_of("trajectory", config(epochs=15, steps=0), 160) == 15
    assert epochs_of("order", cfg, 48) == 30


def test_nested_subsets_grow_without_swapping():
    samples = [synthetic(i, 3) for i in range(10)]
    ids = {n: [s.assembly_id for s in nested_subset(samples, n, seed=0)] for n in (2, 5, 10)}
    assert len(ids[2]) == 2 and len(ids[5]) == 5 and len(ids[10]) == 10
    assert set(ids[2]) < set(ids[5]) < set(ids[10])
    assert nested_subset(samples, 0, seed=0) is samples


def test_the_kept_model_is_the_epoch_of_lowest_validation_loss(tmp_path):
    torch.set_num_threads(1)
    train, val = [synthetic(i, 3) for i in range(4)], [synthetic(60 + i, 3) for i in range(2)]
    # a learning rate high enough that the validation loss does not fall every epoch
    path = fit("trajectory", Variant("v"), MODEL, config(epochs=6, lr=3e-2), train, val, tmp_path)
    kept = torch.load(path, weights_only=True)
    best = int(val_curve(tmp_path / "trajectory_curve.parquet").idxmin())
    assert kept["selected_epoch"] == best
    last = torch.load(tmp_path / "trajectory_last.pt", weights_only=True)
    assert last["best"]["epoch"] == best
    same = all(torch.equal(kept["model_state"][k], last["best"]["model_state"][k]) for k in kept["model_state"])
    assert same
    # a shorter run does not pick up the longer run's weights: it starts afresh
    fit("trajectory", Variant("v"), MODEL, config(epochs=3, lr=3e-2), train, val, tmp_path)
    curve = schema.read_table(tmp_path / "trajectory_curve.parquet", schema.TRAINING_CURVE)
    assert sorted(pd.unique(curve.epoch)) == [0, 1, 2]
