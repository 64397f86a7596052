"""Data-parallel training: the batch is dealt as planned, the weighted micro-batch losses add up to the
batch's, synced batch norm is batch norm, and two gloo processes train the weights one process trains."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from assemblybench.models.config import ModelConfig, TrainConfig, Variant
from assemblybench.models.losses import total_loss, trajectory_losses
from assemblybench.training.distributed import (
    Context,
    DistributedConfig,
    SyncedBatchNorm1d,
    convert_batch_norm,
    micro_batches,
    set_batch_norm_sync,
)
from assemblybench.training.loop import fit, weighted_terms

MODEL = ModelConfig(dim=16, heads=2, order_layers=1, part_layers=1, time_layers=1, pointnet_channels=[8, 8, 8, 16, 32])


def plan(n, accumulation, world, rank):
    return [(m.positions, m.synced) for m in micro_batches(n, accumulation, world, rank)]


def test_micro_batches_deal_each_group_like_a_distributed_sampler():
    assert plan(5, 1, 2, 0) == [([0, 2, 4], True)]
    assert plan(5, 1, 2, 1) == [([1, 3], True)]
    # two groups [0, 1, 2] and [3, 4], each dealt over the two ranks
    assert plan(5, 2, 2, 1) == [([1], True), ([4], True)]
    # one process: the groups themselves (gradient accumulation)
    assert plan(5, 2, 1, 0) == [([0, 1, 2], False), ([3, 4], False)]
    # a group smaller than the world is computed whole on every rank
    assert plan(3, 2, 2, 0) == [([0], True), ([2], False)]
    assert plan(3, 2, 2, 1) == [([1], True), ([2], False)]
    assert plan(1, 4, 2, 1) == [([0], False)]


def test_config_refuses_unknown_keys_and_backends():
    assert DistributedConfig.from_dict(None).processes == 1
    assert DistributedConfig.from_dict({"enabled": True, "nproc": 4}).processes == 4
    with pytest.raises(ValueError, match="unknown keys"):
        DistributedConfig.from_dict({"gpus": 2})
    with pytest.raises(ValueError, match="backend"):
        DistributedConfig.from_dict({"backend": "mpi"})


def test_weighted_micro_batch_terms_add_up_to_the_batch_terms():
    g = torch.Generator().manual_seed(0)
    B, N, T, P = 5, 4, 3, 6
    mask = torch.zeros(B, N, dtype=torch.bool)
    for b, n in enumerate([4, 2, 3, 1, 4]):
        mask[b, :n] = True

    def poses():
        q = torch.nn.functional.normalize(torch.randn(B, N, T, 4, generator=g), dim=-1)
        return torch.cat([q, torch.randn(B, N, T, 3, generator=g)], -1)

    pred, target, pts = poses(), poses(), torch.randn(B, N, P, 3, generator=g)
    weights = Variant("v", lambda_rmse=0.5).weights
    full = trajectory_losses(pred, target, pts, mask)
    full["total"] = total_loss(full, weights)
    summed: dict[str, torch.Tensor] = {}
    for rows in ([0, 2, 4], [1, 3]):
        terms = trajectory_losses(pred[rows], target[rows], pts[rows], mask[rows])
        terms["total"] = total_loss(terms, weights)
        part = weighted_terms(terms, weights, float(mask[rows].sum() / mask.sum()), len(rows) / B)
        summed = {k: summed.get(k, 0) + v for k, v in part.items()}
    for k in full:
        assert torch.allclose(summed[k], full[k], rtol=1e-6), k


@pytest.fixture
def world_of_one(tmp_path):
    dist.init_process_group("gloo", init_method=f"file://{tmp_path / 'store'}", rank=0, world_size=1)
    yield
    dist.destroy_process_group()


def test_synced_batch_norm_equals_batch_norm_values_gradients_and_running_stats(world_of_one):
    torch.manual_seed(0)
    x = torch.randn(50, 6) * 3 + 1
    plain = torch.nn.BatchNorm1d(6)
    synced = convert_batch_norm(torch.nn.Sequential(torch.nn.BatchNorm1d(6)))[0]
    assert type(synced) is SyncedBatchNorm1d
    synced.load_state_dict(plain.state_dict())
    set_batch_norm_sync(synced, True)
    grads = []
    for bn in (plain, synced):
        xi = x.clone().requires_grad_()
        y = bn(xi)
        (y * torch.arange(6.0)).square().sum().backward()
        grads.append((y.detach(), xi.grad, bn.weight.grad, bn.running_mean.clone(), bn.running_var.clone()))
    for a, b in zip(*grads):
        assert torch.allclose(a, b, rtol=1e-5, atol=1e-5)


# ---------------------------------------------------------------- two processes against one

def sample(i, n, T=4, P=16, K=3, C=8, E=5):
    from assemblybench.models.data import Sample

    g = torch.Generator().manual_seed(i)
    pts = torch.randn(n, P, 3, generator=g) * 0.1
    traj = torch.zeros(n, T, 7)
    traj[..., 0] = 1
    traj[..., 4:] = torch.randn(n, 1, 3, generator=g) * torch.linspace(1, 0, T)[None, :, None]
    image = torch.randn(n, K, C, generator=g).half()
    return Sample(f"a{i}", [f"p{j}" for j in range(n)], pts, traj, torch.arange(n) // 2, image,
                  torch.randn(n, E, generator=g), torch.ones(n, dtype=torch.bool), np.zeros(3), 1.0)


DATA = dict(train=[sample(i, 2 + i % 3) for i in range(7)], val=[sample(20 + i, 3) for i in range(3)])
CFG = TrainConfig(epochs=2, order_epochs=2, batch_size=4, lr=1e-3, n_points=16, loss_points=8, device="cpu")


def train_all(out, ctx=Context(), accumulation=1):
    v = Variant("dp")
    fit("order", v, MODEL, CFG, DATA["train"], DATA["val"], out, ctx=ctx, accumulation=accumulation)
    # one epoch, then a second run resumes it to two
    one = TrainConfig(**{**CFG.__dict__, "epochs": 1})
    fit("trajectory", v, MODEL, one, DATA["train"], DATA["val"], out, ctx=ctx, accumulation=accumulation)
    fit("trajectory", v, MODEL, CFG, DATA["train"], DATA["val"], out, ctx=ctx, accumulation=accumulation)


def _rank(rank, world, store, out, accumulation):
    torch.set_num_threads(1)
    dist.init_process_group("gloo", init_method=f"file://{store}", rank=rank, world_size=world)
    try:
        train_all(out, Context(rank, world, rank), accumulation)
    finally:
        dist.destroy_process_group()


def states(out, kind):
    return torch.load(out / f"{kind}.pt", weights_only=True)["model_state"]


def gauge_free(state: dict) -> dict[str, torch.Tensor]:
    """The parameters that training determines. Two kinds have zero gradient in exact
    arithmetic, so AdamW's normalised update follows rounding noise, which differs
    between one and two processes: the bias of a Linear right before a BatchNorm
    (compared as running_mean - bias, which the outputs depend on) and the key part
    of an attention's in_proj_bias (softmax ignores it; dropped)."""
    out = {}
    for k, v in state.items():
        v = v.double()
        if k.startswith("points.convs.") and k.endswith(".bias") and int(k.split(".")[2]) % 3 == 0:
            continue  # folded into the next BatchNorm's running_mean below
        if k.startswith("points.convs.") and k.endswith(".running_mean"):
            i = int(k.split(".")[2])
            v = v - state[f"points.convs.{i - 1}.bias"].double()
        if k.endswith("in_proj_bias"):
            D = v.numel() // 3
            v = torch.cat([v[:D], v[2 * D :]])
        out[k] = v
    return out


@pytest.mark.slow
@pytest.mark.parametrize("accumulation", [1, 2])
def test_two_gloo_processes_train_the_weights_of_one(tmp_path, accumulation):
    from assemblybench.models.checkpoint import load_model
    from assemblybench.training.loop import collate

    torch.set_num_threads(1)
    train_all(tmp_path / "one", accumulation=accumulation)
    mp.spawn(_rank, args=(2, str(tmp_path / "store"), tmp_path / "two", accumulation), nprocs=2, join=True)
    for kind in ("order", "trajectory"):
        one, two = gauge_free(states(tmp_path / "one", kind)), gauge_free(states(tmp_path / "two", kind))
        assert one.keys() == two.keys()
        a = torch.cat([v.flatten() for v in one.values()])
        b = torch.cat([two[k].flatten() for k in one])
        assert float((a - b).norm() / a.norm()) < 1e-5, kind
        for k in one:  # and no tensor far off (small ones carry more relative noise)
            assert torch.allclose(one[k], two[k], rtol=1e-3, atol=1e-6), (kind, k)
        # the checkpoints predict the same
        batch = collate(DATA["val"])
        m1, m2 = load_model(tmp_path / "one" / f"{kind}.pt")[0], load_model(tmp_path / "two" / f"{kind}.pt")[0]
        with torch.no_grad():
            args = () if kind == "order" else (torch.arange(3).repeat(3, 1),)
            y1, y2 = m1(batch, *args), m2(batch, *args)
        assert float((y1 - y2).norm() / y1.norm()) < 1e-5, kind
    # rank 0 wrote the same curve
    from assemblybench.io import schema

    c1 = schema.read_table(tmp_path / "one" / "trajectory_curve.parquet", schema.TRAINING_CURVE)
    c2 = schema.read_table(tmp_path / "two" / "trajectory_curve.parquet", schema.TRAINING_CURVE)
    assert len(c1) == len(c2) > 0
    assert list(c1.component) == list(c2.component)
    # losses are sums whose order differs between one process and two: rounding, not a different training
    assert np.allclose(c1.value, c2.value, rtol=1e-4)
