"""Order and trajectory losses, hand-computed on tiny inputs."""

import math

import numpy as np
import pytest
import torch

from assemblybench.models.chamfer import chamfer
from assemblybench.models.losses import LOSS_NAMES, LossWeights, match_targets, total_loss, trajectory_losses
from assemblybench.models.matching import hungarian_order, match_identical_parts
from assemblybench.models.order import info_nce, max_patch_similarity, sinkhorn, symmetric_cross_entropy


def identity_traj(n, T):
    traj = torch.zeros(1, n, T, 7)
    traj[..., 0] = 1.0
    return traj


def test_chamfer_of_known_sets():
    x = torch.tensor([[0.0, 0, 0], [1, 0, 0]])
    y = torch.tensor([[0.0, 0, 0]])
    # x -> y: mean(0, 1) = 0.5; y -> x: 0
    assert float(chamfer(x, y)) == pytest.approx(0.5)
    assert float(chamfer(y, x)) == pytest.approx(0.5)
    y2 = torch.tensor([[0.0, 0, 0], [2, 0, 0]])  # squared distances: x->y (0+1)/2, y->x (0+1)/2
    assert float(chamfer(x, y2)) == pytest.approx(1.0)


def test_chamfer_ignores_masked_points():
    x = torch.tensor([[[0.0, 0, 0], [1, 0, 0]]])
    y = torch.tensor([[[0.0, 0, 0], [100, 0, 0]]])
    assert float(chamfer(x, y, torch.tensor([[True, True]]), torch.tensor([[True, False]]))) == pytest.approx(0.5)


def test_info_nce_hand_computed_2x2():
    sim = torch.tensor([[[0.9, 0.1], [0.2, 0.8]]])
    mask = torch.ones(1, 2, dtype=torch.bool)
    loss = info_nce(sim, torch.tensor([[0, 1]]), mask, tau=0.5)
    expected = 0.5 * (math.log(1 + math.exp(-1.6)) + math.log(1 + math.exp(-1.2)))
    assert float(loss) == pytest.approx(expected, rel=1e-6)


def test_info_nce_identical_parts_are_interchangeable():
    mask = torch.ones(1, 3, dtype=torch.bool)
    groups = torch.tensor([[0, 1, 1]])  # parts 1 and 2 identical
    sim = torch.tensor([[[0.9, 0.1, 0.0], [0.2, 0.3, 0.7], [0.1, 0.6, 0.2]]])
    swapped = sim[:, [0, 2, 1]]  # the two identical parts exchanged
    assert float(info_nce(sim, groups, mask, 0.1)) == pytest.approx(float(info_nce(swapped, groups, mask, 0.1)))
    # all parts identical: every step is a positive, the loss is exactly 0
    assert float(info_nce(sim, torch.zeros(1, 3, dtype=torch.long), mask, 0.1)) == pytest.approx(0.0, abs=1e-6)


def test_info_nce_ignores_padding():
    sim = torch.tensor([[[0.9, 0.1, 5.0], [0.2, 0.8, 5.0], [5.0, 5.0, 5.0]]])
    mask = torch.tensor([[True, True, False]])
    ref = info_nce(sim[:, :2, :2], torch.tensor([[0, 1]]), torch.ones(1, 2, dtype=torch.bool), 0.5)
    assert float(info_nce(sim, torch.tensor([[0, 1, 2]]), mask, 0.5)) == pytest.approx(float(ref))


def test_max_patch_similarity_takes_the_best_patch():
    parts = torch.tensor([[[1.0, 0.0], [0.0, 1.0]]])
    instr = torch.tensor([[[[0.0, 1.0], [1.0, 0.0]], [[0.0, 2.0], [-1.0, 0.0]]]])  # (1, 2 steps, K=2, 2)
    sim = max_patch_similarity(parts, instr)
    assert torch.allclose(sim, torch.tensor([[[1.0, 0.0], [1.0, 1.0]]]))


def test_sinkhorn_gives_a_doubly_stochastic_matrix_and_cross_entropy():
    logits = torch.tensor([[[2.0, 0.5, 0.0], [0.1, 1.5, 0.3], [0.0, 0.2, 1.0]]])
    mask = torch.ones(1, 3, dtype=torch.bool)
    p = sinkhorn(logits, mask, rounds=50).exp()[0]
    assert torch.allclose(p.sum(0), torch.ones(3), atol=1e-5) and torch.allclose(p.sum(1), torch.ones(3), atol=1e-5)
    # one round: rows then columns normalised; columns sum to 1 exactly
    p1 = sinkhorn(logits, mask, rounds=1).exp()[0]
    rows = logits[0].softmax(-1)
    assert torch.allclose(p1, rows / rows.sum(0, keepdim=True), atol=1e-6)
    # symmetric CE of a hard permutation (large logits) is ~0, of a uniform one log 3
    eye = torch.eye(3)[None] * 50
    assert float(symmetric_cross_entropy(sinkhorn(eye, mask), torch.tensor([[0, 1, 2]]), mask)) < 1e-6
    flat = sinkhorn(torch.zeros(1, 3, 3), mask)
    assert float(symmetric_cross_entropy(flat, torch.tensor([[0, 1, 2]]), mask)) == pytest.approx(math.log(3))


def test_hungarian_order_maximises_similarity():
    sim = np.array([[0.1, 0.9, 0.0], [0.8, 0.7, 0.0], [0.0, 0.1, 0.2]])
    assert list(hungarian_order(sim)) == [1, 0, 2]


def test_translation_and_smoothness_losses_hand_computed():
    T = 3
    pred = identity_traj(1, T)
    target = identity_traj(1, T)
    target[..., 4:] = torch.tensor([3.0, 4.0, 0.0])
    pred[0, 0, :, 4] = torch.arange(T, dtype=torch.float32)  # t_k = (k, 0, 0)
    pts = torch.tensor([[[[1.0, 0, 0], [0, 1, 0]]]])
    mask = torch.ones(1, 1, dtype=torch.bool)
    terms = trajectory_losses(pred, target, pts, mask)
    expected_lt = np.mean([np.hypot(3 - k, 4) for k in range(T)])
    assert float(terms["L_T"]) == pytest.approx(expected_lt, rel=1e-5)
    assert float(terms["L_ST"]) == pytest.approx(1.0)  # |Δt|^2 = 1 each step
    assert float(terms["L_SR"]) == pytest.approx(0.0)
    assert float(terms["L_R"]) == pytest.approx(0.0, abs=1e-7)
    pred[0, 0, 1, :4] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # (1,0,0,0) -> (0,1,0,0) -> (1,0,0,0)
    assert float(trajectory_losses(pred, target, pts, mask)["L_SR"]) == pytest.approx((2 + 2) / 2)


def test_rotation_loss_is_chamfer_so_symmetric_parts_are_not_punished():
    pred, target = identity_traj(1, 1), identity_traj(1, 1)
    pred[0, 0, 0, :4] = torch.tensor([0.0, 0.0, 0.0, 1.0])  # 180 degrees about z
    pts = torch.tensor([[[[1.0, 0, 0], [-1.0, 0, 0]]]])  # symmetric under that rotation
    terms = trajectory_losses(pred, target, pts, torch.ones(1, 1, dtype=torch.bool))
    assert float(terms["L_R"]) == pytest.approx(0.0, abs=1e-6)
    assert float(terms["L_RMSE"]) == pytest.approx(4.0, rel=1e-5)  # |(-1,0,0) - (1,0,0)|^2
    s = math.sqrt(0.5)
    pred[0, 0, 0, :4] = torch.tensor([s, 0.0, 0.0, s])  # 90 degrees about z: (1,0,0) -> (0,1,0)
    one = torch.tensor([[[[1.0, 0, 0]]]])
    assert float(trajectory_losses(pred, target, one, torch.ones(1, 1, dtype=torch.bool))["L_R"]) == pytest.approx(4.0, rel=1e-5)


def test_shape_loss_on_the_whole_assembly_at_the_final_time():
    pts = torch.tensor([[[[0.0, 0, 0]], [[0.0, 0, 0]]]])  # two one-point parts
    target = identity_traj(2, 2)
    target[0, 0, -1, 4:] = torch.tensor([0.0, 0, 0])
    target[0, 1, -1, 4:] = torch.tensor([1.0, 0, 0])
    pred = target.clone()
    pred[0, 1, -1, 4:] = torch.tensor([2.0, 0, 0])
    pred[0, :, 0, 4:] = 9.0  # earlier times do not enter L_P
    mask = torch.ones(1, 2, dtype=torch.bool)
    # pred {0, 2} vs true {0, 1}: pred->true (0 + 1)/2, true->pred (0 + 1)/2
    assert float(trajectory_losses(pred, target, pts, mask)["L_P"]) == pytest.approx(1.0)


def test_swapping_identical_parts_gives_the_same_loss():
    g = torch.Generator().manual_seed(0)
    shape = torch.randn(1, 1, 16, 3, generator=g)
    pts = torch.cat([shape, shape, torch.randn(1, 1, 16, 3, generator=g)], dim=1)  # parts 0, 1 identical
    groups, mask = torch.tensor([[0, 0, 1]]), torch.ones(1, 3, dtype=torch.bool)
    target = identity_traj(3, 4)
    target[..., 4:] = torch.randn(1, 3, 1, 3, generator=g)
    pred = target + 0.05 * torch.randn(target.shape, generator=g)
    pred[..., :4] = torch.nn.functional.normalize(pred[..., :4], dim=-1)
    swapped = target[:, [1, 0, 2]]
    w = LossWeights()
    a = total_loss(trajectory_losses(pred, match_targets(pred, target, pts, groups, mask), pts, mask), w)
    b = total_loss(trajectory_losses(pred, match_targets(pred, swapped, pts, groups, mask), pts, mask), w)
    unmatched = total_loss(trajectory_losses(pred, swapped, pts, mask), w)
    assert float(a) == pytest.approx(float(b), rel=1e-6)
    assert float(unmatched) > float(a) + 1e-3  # without matching the swap would be punished


def test_matching_stays_inside_groups():
    cost = torch.tensor([[[5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 9.0]]])
    index = match_identical_parts(cost, torch.tensor([[0, 0, 1]]), torch.ones(1, 3, dtype=torch.bool))
    assert index.tolist() == [[1, 0, 2]]


def test_every_loss_term_is_zero_on_ground_truth_and_positive_off_it():
    """L_P, L_T, L_R, L_RMSE compare with the target: 0 at pred = target, > 0 off it.
    L_ST, L_SR are smoothness terms of the prediction alone: 0 for a still path, > 0 for a moving one."""
    g = torch.Generator().manual_seed(3)
    B, N, T, P = 2, 3, 5, 8
    pts = torch.randn(B, N, P, 3, generator=g)
    mask = torch.tensor([[True, True, True], [True, True, False]])
    still = identity_traj(N, T).repeat(B, 1, 1, 1)
    still[..., :4] = torch.nn.functional.normalize(torch.randn(B, N, 1, 4, generator=g), dim=-1)
    still[..., 4:] = torch.randn(B, N, 1, 3, generator=g)
    moving = still.clone()
    moving[..., 6] += torch.linspace(0.5, 0.0, T)  # comes down along z to the same final pose

    compared = ("L_P", "L_T", "L_R", "L_RMSE")
    at_truth = trajectory_losses(still, still.clone(), pts, mask)
    assert set(at_truth) == set(LOSS_NAMES)
    for name in LOSS_NAMES:
        assert float(at_truth[name]) == pytest.approx(0.0, abs=1e-5), name
    assert float(total_loss(at_truth, LossWeights())) == pytest.approx(0.0, abs=1e-4)

    for target in (still, moving):  # compared terms vanish at pred = target, whatever the path
        terms = trajectory_losses(target, target.clone(), pts, mask)
        assert all(float(terms[n]) == pytest.approx(0.0, abs=1e-5) for n in compared)

    shifted = still.clone()
    shifted[..., 4] += 0.3  # every pose moved along x: L_P, L_T > 0
    turned = still.clone()
    turned[..., :4] = torch.nn.functional.normalize(turned[..., :4] + 0.5 * torch.randn(B, N, T, 4, generator=g), dim=-1)
    off = {**trajectory_losses(shifted, still, pts, mask), **{k: v for k, v in trajectory_losses(turned, still, pts, mask).items()
                                                              if k in ("L_R", "L_RMSE", "L_SR")}}
    off["L_ST"] = trajectory_losses(moving, still, pts, mask)["L_ST"]
    for name in LOSS_NAMES:
        assert float(off[name]) > 1e-3, name
    assert float(trajectory_losses(shifted, still, pts, mask)["L_T"]) == pytest.approx(0.3, rel=1e-4)
