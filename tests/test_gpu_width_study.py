"""scripts/gpu_width_study.py: every width it names is a valid configuration of the project, and a
training stopped at the deadline gives the model of its best epoch so far, as a finished one does."""

import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from assemblybench.models.config import ModelConfig, TrainConfig, load_variant
from assemblybench.models.data import Sample, collate
from assemblybench.training.loop import fit

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import gpu_width_study  # noqa: E402


def test_every_width_is_a_valid_configuration_with_its_changes():
    assert set(gpu_width_study.DEFAULT_NAMES) <= set(gpu_width_study.WIDTHS)
    for name, changes in gpu_width_study.WIDTHS.items():
        model, train = gpu_width_study.configs(name, "cpu")
        assert model.dim == changes.get("dim", 64) and model.heads == changes.get("heads", 4)
        assert train.epochs == changes["epochs"] and train.lr == changes.get("lr", 1e-3)
        assert train.batch_size == changes.get("batch_size", 8) and train.seed == 0 and train.device == "cpu"
        assert model.dropout == changes.get("dropout", 0.1) and train.weight_decay == changes.get("weight_decay", 1e-4)


def test_each_config_trains_the_loss_weights_it_names():
    """The first four GPU calls trained the paper's loss weights; a config that names none trains the default's."""
    for name, changes in gpu_width_study.WIDTHS.items():
        weights = load_variant(str(gpu_width_study.variants_file(name)), "assemblydyno").weights
        expected = 20.0 if changes.get("variants") == "config/variants.tsv" else 1.0
        assert weights.lambda_p == expected and weights.lambda_sr == expected, name
    assert gpu_width_study.variants_file("default") == REPO / "config" / "variants_default.tsv"


def _sample(i: int, n: int) -> Sample:
    g = torch.Generator().manual_seed(i)
    traj = torch.zeros(n, 3, 7)
    traj[..., 0] = 1
    traj[..., 4:] = torch.randn(n, 1, 3, generator=g) * 0.3
    return Sample(f"a{i}", [f"p{j}" for j in range(n)], torch.randn(n, 16, 3, generator=g) * 0.1, traj,
                  torch.arange(n), torch.randn(n, 4, 8, generator=g).half(), torch.randn(n, 6, generator=g),
                  torch.ones(n, dtype=torch.bool), np.zeros(3), 1.0)


@pytest.fixture
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny tensors
    yield
    torch.set_num_threads(before)


def test_a_stopped_training_keeps_its_best_epoch_like_a_finished_one(tmp_path, one_thread):
    train, val = [_sample(i, 3 + i % 2) for i in range(6)], [_sample(90 + i, 3) for i in range(2)]
    model_cfg = ModelConfig(dim=16, heads=2, part_layers=1, time_layers=1, pointnet_channels=[16, 32])
    train_cfg = TrainConfig(epochs=4, batch_size=3, lr=3e-3, n_points=16, loss_points=8, device="cpu", seed=0)
    variant = load_variant(str(REPO / "config" / "variants.tsv"), "assemblydyno")
    folder = tmp_path / "run"
    fit("trajectory", variant, model_cfg, train_cfg, train, val, folder)

    finished, kept, done, _ = gpu_width_study.kept_model(folder, "cpu")
    (folder / "trajectory.pt").unlink()  # as if the deadline had come after the last epoch
    stopped, kept_stopped, done_stopped, _ = gpu_width_study.kept_model(folder, "cpu")
    assert done and not done_stopped and kept == kept_stopped
    batch = collate(val)
    with torch.no_grad():
        assert torch.equal(finished(batch), stopped(batch))


def test_the_heuristic_rows_keep_the_predicted_final_poses_and_follow_the_heuristic():
    """simulate's comparison: the heuristic path ends at each part's predicted final pose."""
    import pandas as pd

    from assemblybench.io import schema
    from assemblybench.models.predict import heuristic_path, prediction_rows

    samples = [_sample(i, 3 + i) for i in range(2)]
    rng = np.random.default_rng(0)
    frames = []
    for s in samples:
        poses = np.concatenate([np.tile([1.0, 0, 0, 0], (s.n_parts, 3, 1)), rng.normal(size=(s.n_parts, 3, 3))], -1)
        frames.append(prediction_rows("assemblydyno", "gt_order", s, np.arange(s.n_parts), poses))
    predicted = pd.concat(frames, ignore_index=True)
    heuristic = gpu_width_study.heuristic_rows(predicted.sample(frac=1.0, random_state=1), samples)
    key = ["assembly_id", "step", "k"]
    last_p = predicted[predicted.k == 2].sort_values(key)[schema.POSE_COLUMNS].to_numpy()
    last_h = heuristic[heuristic.k == 2].sort_values(key)[schema.POSE_COLUMNS].to_numpy()
    np.testing.assert_allclose(last_h, last_p, atol=1e-12)
    s = samples[1]
    final = predicted[(predicted.assembly_id == s.assembly_id) & (predicted.k == 2)].sort_values("step")
    expected = heuristic_path(final[schema.POSE_COLUMNS].to_numpy(), s, np.arange(s.n_parts), 3)
    got = heuristic[heuristic.assembly_id == s.assembly_id].sort_values(["step", "k"])[schema.POSE_COLUMNS].to_numpy()
    np.testing.assert_allclose(got, expected.reshape(-1, 7), atol=1e-12)
    assert not np.allclose(got, predicted[predicted.assembly_id == s.assembly_id].sort_values(["step", "k"])[
        schema.POSE_COLUMNS].to_numpy())
