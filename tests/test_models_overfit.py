"""A tiny trajectory model overfits three tiny assemblies: final-pose PA on them reaches 90 %."""

import numpy as np
import pytest
import torch

from assemblybench.metrics.final_pose import match_identical_parts, part_accuracy
from assemblybench.metrics.units import normalise
from assemblybench.models.checkpoint import load_model
from assemblybench.models.config import ModelConfig, TrainConfig, Variant
from assemblybench.models.data import Sample
from assemblybench.models.predict import predict_poses
from assemblybench.training.loop import fit

T, P, K, C, E = 4, 32, 2, 8, 6


def box_points(extents, n, seed):
    """n points on the surface of an axis-aligned box centred at the origin."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-0.5, 0.5, (n, 3))
    axis = rng.integers(0, 3, n)
    pts[np.arange(n), axis] = np.sign(pts[np.arange(n), axis]) * 0.5
    return pts * np.asarray(extents)


def assembly(i, shapes, finals, groups):
    """Parts of the given box extents placed at `finals`, each coming down 0.4 along z (the base stays)."""
    n = len(shapes)
    points = torch.tensor(np.stack([box_points(e, P, 10 * i + j) for j, e in enumerate(shapes)]), dtype=torch.float32)
    traj = torch.zeros(n, T, 7)
    traj[..., 0] = 1.0
    traj[..., 4:] = torch.tensor(finals, dtype=torch.float32)[:, None]
    traj[1:, :, 6] += torch.linspace(0.4, 0.0, T)
    g = torch.Generator().manual_seed(100 + i)  # fixed instruction features, one per step
    return Sample(f"tiny{i}", [f"p{j}" for j in range(n)], points, traj, torch.tensor(groups),
                  torch.randn(n, K, C, generator=g), torch.randn(n, E, generator=g), torch.ones(n, dtype=torch.bool),
                  np.zeros(3), 1.0)


def tiny_assemblies():
    plate, rod, cube, slab = (0.9, 0.9, 0.1), (0.1, 0.1, 0.6), (0.25, 0.25, 0.25), (0.5, 0.2, 0.1)
    return [
        assembly(0, [plate, cube], [[0, 0, -0.2], [0.2, 0.1, 0.0]], [0, 1]),
        assembly(1, [slab, rod, rod], [[0, 0, -0.3], [-0.2, 0, 0.05], [0.2, 0, 0.05]], [0, 1, 1]),  # identical rods
        assembly(2, [plate, cube, rod, slab], [[0, 0, -0.3], [-0.25, -0.25, -0.1], [0.3, 0.2, 0.05], [0, 0.2, -0.2]],
                 [0, 1, 2, 3]),
    ]


@pytest.mark.slow
def test_a_tiny_model_overfits_three_assemblies(tmp_path):
    torch.set_num_threads(1)
    samples = tiny_assemblies()
    model_cfg = ModelConfig(dim=32, heads=2, part_layers=1, time_layers=1, pointnet_channels=[32, 32, 32, 64, 64])
    train_cfg = TrainConfig(epochs=160, batch_size=3, lr=3e-3, n_points=P, loss_points=P, device="cpu", seed=0)
    # 160 epochs of one batch = 160 optimiser steps; at initialisation PA is 0 on all three
    model, _ = load_model(fit("trajectory", Variant("overfit"), model_cfg, train_cfg, samples, [], tmp_path))
    accuracies = []
    for s in samples:
        pred = predict_poses(model, s, np.arange(s.n_parts), T)  # GT order
        norm = normalise(s.canonical_points_metres(), s.trajectories.double().numpy(), s.scale, pred)
        gt, predicted = norm.trajectories
        cd, _ = match_identical_parts(norm.points, predicted[:, -1], gt[:, -1], s.groups.numpy())
        accuracies.append(part_accuracy(cd))
    assert np.mean(accuracies) >= 0.9, accuracies
