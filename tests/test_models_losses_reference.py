"""The batched losses and matching against a plain reference: per sample, per part, per time,
chamfer from the full distance matrix, scipy's Hungarian inside each group of identical parts."""

import math

import numpy as np
import pytest
import torch
from scipy.optimize import linear_sum_assignment

from assemblybench.models.losses import LOSS_NAMES, LossWeights, match_targets, total_loss, trajectory_losses
from assemblybench.models.matching import MAX_ENUMERATED, match_identical_parts


def ref_rotation_autograd(q):
    q = q / q.norm()
    w, x, y, z = q[0], q[1], q[2], q[3]
    rows = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return torch.stack([torch.stack(r) for r in rows])


def ref_chamfer(x, y):
    d = ((x[:, None, :] - y[None, :, :]) ** 2).sum(-1)
    return d.min(dim=1).values.mean() + d.min(dim=0).values.mean()


def ref_place(pose, pts):
    return pts @ ref_rotation_autograd(pose[:4]).T + pose[4:]


def ref_losses(pred, target, points, groups, n_parts):
    """Loss terms (float64) of a padded batch, written out sample by sample."""
    sums = {name: 0.0 for name in LOSS_NAMES}
    l_p, total_parts = [], 0
    for b in range(pred.shape[0]):
        n = n_parts[b]
        pts, tgt = points[b, :n], target[b, :n].clone()
        for g in np.unique(groups[b, :n]):  # Hungarian inside each group of identical parts
            members = np.flatnonzero(groups[b, :n] == g)
            if len(members) < 2:
                continue
            cost = np.array([[min(float(ref_chamfer(ref_place(pred[b, i, -1].detach(), pts[i]),
                                                    ref_place(target[b, j, -1], pts[j]))), 1.0)
                              for j in members] for i in members])
            rows, cols = linear_sum_assignment(cost)
            tgt[members[rows]] = target[b, members[cols]]
        T = pred.shape[2]
        whole_pred = torch.cat([ref_place(pred[b, i, -1], pts[i]) for i in range(n)])
        whole_true = torch.cat([ref_place(tgt[i, -1], pts[i]) for i in range(n)])
        l_p.append(ref_chamfer(whole_pred, whole_true))
        for i in range(n):
            for k in range(T):
                p, t = pred[b, i, k], tgt[i, k]
                rp, rt = pts[i] @ ref_rotation_autograd(p[:4]).T, pts[i] @ ref_rotation_autograd(t[:4]).T
                sums["L_T"] = sums["L_T"] + torch.sqrt(((p[4:] - t[4:]) ** 2).sum() + 1e-12) / T
                sums["L_R"] = sums["L_R"] + ref_chamfer(rp, rt) / T
                sums["L_RMSE"] = sums["L_RMSE"] + ((rp - rt) ** 2).sum(-1).mean() / T
                if k + 1 < T:
                    q = pred[b, i, k + 1]
                    sums["L_ST"] = sums["L_ST"] + ((q[4:] - p[4:]) ** 2).sum() / (T - 1)
                    sums["L_SR"] = sums["L_SR"] + ((q[:4] - p[:4]) ** 2).sum() / (T - 1)
            total_parts += 1
    terms = {name: sums[name] / total_parts for name in LOSS_NAMES if name != "L_P"}
    terms["L_P"] = sum(l_p) / len(l_p)
    return terms


def fixed_batch():
    """Three assemblies with groups of one, two and three identical parts and padding; the
    prediction gives identical parts each other's trajectories, so matching has to swap them."""
    g = torch.Generator().manual_seed(7)
    n_parts, groups_of = [5, 3, 6], [[0, 1, 1, 2, 2], [0, 0, 1], [0, 0, 0, 1, 2, 2]]
    B, N, T, P = 3, 6, 4, 10
    points = torch.zeros(B, N, P, 3)
    target = torch.zeros(B, N, T, 7)
    target[..., 0] = 1.0
    groups = torch.full((B, N), -1, dtype=torch.long)
    mask = torch.zeros(B, N, dtype=torch.bool)
    for b, (n, grp) in enumerate(zip(n_parts, groups_of)):
        shapes = {gid: torch.randn(P, 3, generator=g) * torch.tensor([0.3, 0.1, 0.05]) for gid in set(grp)}
        for i, gid in enumerate(grp):
            points[b, i] = shapes[gid]
        groups[b, :n], mask[b, :n] = torch.tensor(grp), True
        target[b, :n, :, :4] = torch.nn.functional.normalize(torch.randn(n, T, 4, generator=g), dim=-1)
        target[b, :n, :, 4:] = torch.randn(n, T, 3, generator=g) * 0.4
    swap = torch.arange(N).repeat(B, 1)
    swap[0, [1, 2, 3, 4]] = torch.tensor([2, 1, 4, 3])
    swap[2, [0, 1, 2]] = torch.tensor([2, 0, 1])
    pred = torch.gather(target, 1, swap[:, :, None, None].expand_as(target)) + 0.05 * torch.randn(B, N, T, 7, generator=g)
    pred[..., :4] = torch.nn.functional.normalize(pred[..., :4], dim=-1)
    pred[~mask] = 0.0
    pred[..., 0][~mask] = 1.0
    return pred, target, points, groups, mask, n_parts


def test_batched_losses_equal_the_per_part_reference_values_and_gradients():
    pred, target, points, groups, mask, n_parts = fixed_batch()
    pred = pred.requires_grad_()
    terms = trajectory_losses(pred, match_targets(pred, target, points, groups, mask), points, mask)
    w = LossWeights(lambda_rmse=1.0)
    total_loss(terms, w).backward()

    pred64 = pred.detach().double().requires_grad_()
    ref = ref_losses(pred64, target.double(), points.double(), groups.numpy(), n_parts)
    total_loss(ref, w).backward()
    for name in LOSS_NAMES:
        assert float(terms[name].detach()) == pytest.approx(float(ref[name].detach()), rel=1e-5, abs=1e-6), name
    assert float(ref["L_T"].detach()) < 0.5  # the swaps were undone: unmatched, L_T would be about the spread of 0.4
    real = mask[:, :, None, None].expand_as(pred)
    assert torch.allclose(pred.grad[real].double(), pred64.grad[real], rtol=1e-4, atol=1e-5)


def test_enumerated_matching_gives_hungarian_least_cost_assignments():
    g = torch.Generator().manual_seed(1)
    B, N = 40, 16
    cost = torch.rand(B, N, N, generator=g)
    cost[: B // 4] = cost[: B // 4].clamp(max=0.5)  # clamped costs: ties, where only the total is unique
    sizes = torch.randint(1, MAX_ENUMERATED + 3, (B, N), generator=g)  # groups up to 8 parts: Hungarian above 6
    groups = torch.stack([torch.repeat_interleave(torch.arange(N), sizes[b])[torch.randperm(N, generator=g)]
                          for b in range(B)])
    mask = torch.arange(N)[None] < torch.randint(2, N + 1, (B, 1), generator=g)
    index = match_identical_parts(cost, groups, mask)
    seen = set()
    for b in range(B):
        real = np.flatnonzero(mask[b].numpy())
        assert (index[b, ~mask[b]] == torch.arange(N)[~mask[b]]).all()
        for gid in np.unique(groups[b, real].numpy()):
            members = real[groups[b, real].numpy() == gid]
            got = index[b, members].numpy()
            assert sorted(got) == sorted(members)  # a permutation inside the group
            sub = cost[b].double().numpy()[np.ix_(members, members)]
            rows, cols = linear_sum_assignment(sub)
            best = sub[rows, cols].sum()
            assert sum(cost[b, i, j].item() for i, j in zip(members, got)) == pytest.approx(best, abs=1e-6)
            if b >= B // 4:  # continuous costs: one least-cost assignment, Hungarian's
                assert list(got) == list(members[cols])
            seen.add(len(members))
    assert {1, 2, MAX_ENUMERATED, MAX_ENUMERATED + 1} <= seen


def test_all_equal_costs_keep_the_identity():
    cost = torch.ones(1, 4, 4)
    index = match_identical_parts(cost, torch.zeros(1, 4, dtype=torch.long), torch.ones(1, 4, dtype=torch.bool))
    assert index.tolist() == [[0, 1, 2, 3]]
    assert math.factorial(MAX_ENUMERATED) <= 5040  # enumeration stays small
