"""Shapes and invariances of PointNet, the instruction encoder, the order and trajectory models."""

import numpy as np
import torch

from assemblybench.models.data import Sample, collate
from assemblybench.models.encoding import InstructionEncoder, sinusoidal_encoding
from assemblybench.models.order import OrderModel
from assemblybench.models.pointnet import PointNet
from assemblybench.models.trajectory import TrajectoryModel

SMALL = (16, 16, 16, 32, 64)


def sample(i, n, P=32, T=5, K=4, C=12, E=8):
    g = torch.Generator().manual_seed(i)
    traj = torch.zeros(n, T, 7)
    traj[..., 0] = 1
    return Sample(f"a{i}", [f"p{j}" for j in range(n)], torch.randn(n, P, 3, generator=g), traj, torch.arange(n),
                  torch.randn(n, K, C, generator=g).half(), torch.randn(n, E, generator=g),
                  torch.ones(n, dtype=torch.bool), np.zeros(3), 1.0)


def test_pointnet_shapes_and_padding_does_not_leak():
    torch.manual_seed(0)
    net = PointNet(24, SMALL).eval()
    pts = torch.randn(2, 5, 40, 3)
    mask = torch.tensor([[True] * 5, [True, True, True, False, False]])
    out = net(pts, mask)
    assert out.shape == (2, 5, 24)
    assert torch.all(out[1, 3:] == 0)
    pts2 = pts.clone()
    pts2[1, 3:] = 1000.0  # garbage in the padding
    assert torch.allclose(net(pts2, mask), out)
    assert net.convs[-3].out_features == 64
    default = PointNet(8)
    assert [m.out_features for m in default.convs if isinstance(m, torch.nn.Linear)] == [64, 64, 64, 128, 1024]


def test_sinusoidal_encoding_values():
    pe = sinusoidal_encoding(3, 4)
    assert torch.allclose(pe[0], torch.tensor([0.0, 1.0, 0.0, 1.0]))
    assert torch.allclose(pe[1], torch.tensor([np.sin(1), np.cos(1), np.sin(0.01), np.cos(0.01)], dtype=torch.float32))


def test_instruction_encoder_repeats_text_and_masks_hidden_diagrams():
    torch.manual_seed(0)
    enc = InstructionEncoder(12, 8, 16, use_image=True, use_text=True)
    img, txt = torch.randn(2, 3, 4, 12), torch.randn(2, 3, 8)
    vis = torch.tensor([[True, False, True], [True, True, True]])
    out = enc(img, txt, vis)
    assert out.shape == (2, 3, 4, 16)
    # a hidden step's output does not depend on its image
    img2 = img.clone()
    img2[0, 1] = 7.0
    assert torch.allclose(enc(img2, txt, vis)[0, 1], out[0, 1])
    text_only = InstructionEncoder(12, 8, 16, use_image=False, use_text=True)
    t = text_only(img, txt, vis)
    assert torch.allclose(t[:, :, 0], t[:, :, 3])  # text repeated along the patch axis


def test_order_model_is_equivariant_to_the_part_order():
    torch.manual_seed(0)
    model = OrderModel(12, 8, 16, 2, 1, True, True, SMALL).eval()
    batch = collate([sample(0, 4)])
    sim = model(batch)
    assert sim.shape == (1, 4, 4)
    perm = torch.tensor([2, 0, 3, 1])
    b2 = dict(batch, points=batch["points"][:, perm])
    assert torch.allclose(model(b2), sim[:, perm], atol=1e-5)


def test_trajectory_model_outputs_unit_quaternions_for_padded_batches_and_masked_diagrams():
    torch.manual_seed(0)
    model = TrajectoryModel(12, 8, 16, 2, 1, 1, 5, True, True, SMALL).eval()
    samples = [sample(0, 3), sample(1, 5)]
    samples[1].visible = torch.tensor([True, False, True, False, True])  # two masked diagrams
    samples[1].image[~samples[1].visible] = 0
    batch = collate(samples)
    out = model(batch, torch.arange(5).repeat(2, 1))
    assert out.shape == (2, 5, 5, 7)
    assert torch.allclose(out[..., :4].norm(dim=-1), torch.ones(2, 5, 5), atol=1e-5)
    alone = model(collate([samples[0]]), torch.arange(3)[None])
    assert torch.allclose(alone, out[:1, :3], atol=1e-5)  # padding of the batch does not change a sample
    # the permutation matters: another order gives other poses
    other = model(batch, torch.tensor([[2, 1, 0, 3, 4], [4, 3, 2, 1, 0]]))
    assert not torch.allclose(other, out)


def test_the_true_order_without_a_permutation_gives_the_same_poses_and_gradients_bit_for_bit():
    torch.manual_seed(0)
    model = TrajectoryModel(12, 8, 16, 2, 1, 1, 5, True, True, SMALL).train()
    batch = collate([sample(0, 3), sample(1, 5)])
    results = []
    for order in (torch.arange(5).repeat(2, 1), None):
        torch.manual_seed(1)  # the same dropout masks
        model.zero_grad()
        out = model(batch, order)
        out.square().sum().backward()
        results.append((out.detach(), [p.grad.clone() for p in model.parameters()]))
    (out_a, grads_a), (out_b, grads_b) = results
    assert torch.equal(out_a, out_b)
    assert all(torch.equal(a, b) for a, b in zip(grads_a, grads_b))
