"""The training's speed settings (training/speed.py): bfloat16 autocast keeps the losses close to
float32's, the fused optimiser takes the same step, and both run inside a real training step."""

import pytest
import torch

from assemblybench.bench.training import Item, make_batch
from assemblybench.models.config import TrainConfig, Variant
from assemblybench.models.order import OrderModel
from assemblybench.models.trajectory import TrajectoryModel
from assemblybench.training import speed
from assemblybench.training.loop import order_step, trajectory_step

SHAPE = dict(P=24, T=4, K=9, C=32, E=16)


def small_model(seed=0):
    torch.manual_seed(seed)
    return TrajectoryModel(SHAPE["C"], SHAPE["E"], 32, 2, 1, 1, SHAPE["T"], True, True, (16, 16, 32, 64), 0.0)


def batch():
    return make_batch([Item(n, 3 + i) for i, n in enumerate([2, 5, 4])], SHAPE, "cpu")


def test_bf16_autocast_losses_match_float32_within_a_percent():
    model, data = small_model().eval(), batch()
    variant = Variant("speed")
    fp32 = trajectory_step(model, data, variant, 16)
    bf16_cfg = TrainConfig(precision="bf16")
    bf16 = trajectory_step(model, data, variant, 16, lambda: speed.autocast(bf16_cfg, torch.device("cpu")))
    for name in ("L_P", "L_T", "L_R", "L_ST", "L_SR", "total"):
        assert bf16[name].dtype == torch.float32  # the losses stay float32
        assert bf16[name].item() == pytest.approx(fp32[name].item(), rel=0.01, abs=1e-4), name
    assert fp32["total"].item() != bf16["total"].item()  # autocast did change the arithmetic


def test_bf16_autocast_order_loss_matches_float32():
    torch.manual_seed(1)
    model = OrderModel(SHAPE["C"], SHAPE["E"], 32, 2, 1, True, True, (16, 16, 32, 64)).eval()
    data = batch()
    fp32 = order_step(model, data)["total"].item()
    bf16 = order_step(model, data, lambda: speed.autocast(TrainConfig(precision="bf16"), torch.device("cpu")))
    assert bf16["total"].item() == pytest.approx(fp32, rel=0.02)


def test_fused_adamw_takes_the_plain_step():
    models = [small_model(), small_model()]
    data = batch()
    optimisers = [speed.make_optimizer(m, TrainConfig(fused_optimizer=fused)) for m, fused in zip(models, (False, True))]
    assert optimisers[1].defaults.get("fused") is True
    for model, optimiser in zip(models, optimisers):
        for _ in range(2):
            optimiser.zero_grad()
            trajectory_step(model, data, Variant("speed"), 16)["total"].backward()
            optimiser.step()
    # the outputs, not every parameter: a linear bias right before batch norm gets rounding noise
    # for a gradient, which Adam scales up to full steps that differ between the kernels and
    # cancel in the batch norm. Hence in training mode (no dropout here): with the batch's own
    # statistics those biases cancel, while eval mode's running means keep a share of them
    with torch.no_grad():
        losses = [trajectory_step(m, data, Variant("speed"), 16)["total"].item() for m in models]
    assert losses[1] == pytest.approx(losses[0], rel=1e-6)


def test_unknown_precision_is_refused():
    with pytest.raises(ValueError, match="fp32 or bf16"):
        speed.autocast(TrainConfig(precision="fp8"), torch.device("cpu"))
