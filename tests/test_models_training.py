"""Training on a tiny synthetic set: the loss falls, runs are deterministic, a crash resumes."""

import numpy as np
import pytest
import torch

import assemblybench.training.loop as train_mod
from assemblybench.io import schema
from assemblybench.models.checkpoint import load_model
from assemblybench.models.config import ModelConfig, TrainConfig, Variant
from assemblybench.models.data import Sample
from assemblybench.models.predict import predict_variant
from assemblybench.training.loop import fit

MODEL = ModelConfig(dim=16, heads=2, order_layers=1, part_layers=1, time_layers=1, pointnet_channels=[16, 16, 16, 32, 64])


def synthetic(i, n, T=4, P=24, K=4, C=10, E=6):
    """Parts are random blobs; each step's 'diagram' and text carry its part's signature."""
    g = torch.Generator().manual_seed(i)
    pts = torch.randn(n, P, 3, generator=g) * 0.1 + torch.randn(n, 1, 3, generator=g) * 0.05
    final = torch.randn(n, 3, generator=g) * 0.3
    s = torch.linspace(0, 1, T)[None, :, None]
    traj = torch.zeros(n, T, 7)
    traj[..., 0] = 1
    traj[..., 4:] = (final + torch.tensor([0.0, 0.0, 0.5]))[:, None] * (1 - s) + final[:, None] * s
    traj[0, :, 4:] = final[0]
    sig = pts.mean(1)  # (n, 3)
    image = torch.cat([sig[:, None].expand(n, K, 3), torch.randn(n, K, C - 3, generator=g) * 0.1], -1).half()
    text = torch.cat([final, torch.zeros(n, E - 3)], -1)
    return Sample(f"a{i:02d}", [f"p{j}" for j in range(n)], pts, traj, torch.arange(n), image, text,
                  torch.ones(n, dtype=torch.bool), np.zeros(3), 1.0)


def config(**kw):
    base = dict(epochs=12, order_epochs=12, batch_size=4, lr=3e-3, n_points=24, loss_points=12, device="cpu", seed=0)
    base.update(kw)
    return TrainConfig(**base)


def curve_total(path):
    curve = schema.read_table(path, schema.TRAINING_CURVE)
    return curve[curve.component == "total"].sort_values("epoch").value.to_numpy()


@pytest.fixture(autouse=True)
def one_thread():
    # tiny tensors: one thread avoids thread contention on a busy machine
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def data():
    return [synthetic(i, 3 + i % 3) for i in range(8)], [synthetic(50 + i, 4) for i in range(2)]


@pytest.mark.slow
def test_training_reduces_both_losses_and_is_deterministic(tmp_path, data):
    train, val = data
    v = Variant("tiny")
    for kind in ("order", "trajectory"):
        a = fit(kind, v, MODEL, config(), train, val, tmp_path / "a")
        b = fit(kind, v, MODEL, config(), train, val, tmp_path / "b")
        ca, cb = curve_total(tmp_path / "a" / f"{kind}_curve.parquet"), curve_total(tmp_path / "b" / f"{kind}_curve.parquet")
        assert ca[-3:].mean() < 0.8 * ca[:2].mean(), f"{kind}: loss did not fall: {ca}"
        assert np.array_equal(ca, cb)
        sa, sb = torch.load(a, weights_only=True)["model_state"], torch.load(b, weights_only=True)["model_state"]
        assert all(torch.equal(sa[k], sb[k]) for k in sa)
        curve = schema.read_table(tmp_path / "a" / f"{kind}_curve.parquet", schema.TRAINING_CURVE)
        assert "val_total" in set(curve.component)
        if kind == "trajectory":
            assert {"L_P", "L_T", "L_R", "L_ST", "L_SR"} <= set(curve.component)


def test_learning_rate_schedules_by_hand():
    lr = train_mod.learning_rate
    assert lr(config(lr=1e-3), 5, 40, 100) == 1e-3  # constant
    step = config(lr=1e-3, lr_step_epochs=2, lr_gamma=0.5)
    assert [lr(step, e, 0, 100) for e in (0, 1, 2, 5)] == pytest.approx([1e-3, 1e-3, 5e-4, 2.5e-4])
    cosine = config(lr=1e-3, lr_cosine=True, lr_warmup_steps=4)
    # warm-up: (s + 1) / 4 of lr; then 0.5 (1 + cos(pi (s - 4) / 96)) of lr
    assert [lr(cosine, 0, s, 100) for s in (0, 3)] == pytest.approx([2.5e-4, 1e-3])
    assert [lr(cosine, 0, s, 100) for s in (4, 52, 100)] == pytest.approx([1e-3, 5e-4, 0.0])
    assert lr(config(lr=2e-3, lr_cosine=True), 0, 25, 100) == pytest.approx(2e-3 * 0.5 * (1 + np.cos(np.pi / 4)))
    with pytest.raises(ValueError, match="two schedules"):
        lr(config(lr_cosine=True, lr_step_epochs=3), 0, 0, 10)


@pytest.mark.slow
@pytest.mark.parametrize("schedule", [{}, {"lr_cosine": True, "lr_warmup_steps": 2}], ids=["constant", "cosine"])
def test_a_crashed_run_resumes_to_the_same_model(tmp_path, data, monkeypatch, schedule):
    train, val = data
    v = Variant("tiny")
    ref = torch.load(fit("trajectory", v, MODEL, config(epochs=4, **schedule), train, val, tmp_path / "ref"),
                     weights_only=True)
    calls = {"n": 0}
    real_batch = train_mod.PaddedSplit.batch

    def crashing(*args, **kw):
        calls["n"] += 1
        if calls["n"] > 10:  # epochs 0 and 1 done (2 train + 2 batch-norm + 1 val batches each), then a crash
            raise KeyboardInterrupt
        return real_batch(*args, **kw)

    monkeypatch.setattr(train_mod.PaddedSplit, "batch", crashing)
    with pytest.raises(KeyboardInterrupt):
        fit("trajectory", v, MODEL, config(epochs=4, **schedule), train, val, tmp_path / "crash")
    assert torch.load(tmp_path / "crash" / "trajectory_last.pt", weights_only=True)["epoch"] == 1
    monkeypatch.setattr(train_mod.PaddedSplit, "batch", real_batch)
    resumed = torch.load(fit("trajectory", v, MODEL, config(epochs=4, **schedule), train, val, tmp_path / "crash"),
                         weights_only=True)
    assert all(torch.allclose(ref["model_state"][k].float(), resumed["model_state"][k].float()) for k in ref["model_state"])
    assert np.array_equal(curve_total(tmp_path / "ref" / "trajectory_curve.parquet"),
                          curve_total(tmp_path / "crash" / "trajectory_curve.parquet"))


def test_an_order_model_leaves_out_the_trajectory_keys_and_resumes_an_older_checkpoint(tmp_path, data, caplog):
    train, val = data
    v = Variant("tiny")
    fit("order", v, MODEL, config(order_epochs=1, epochs=3), train, val, tmp_path)
    last = torch.load(tmp_path / "order_last.pt", weights_only=True)
    assert not {"epochs", "steps", "loss_points"} & set(last["spec"]["train"])
    # a checkpoint written before the spec left them out still resumes
    last["spec"]["train"].update(epochs=3, steps=0, loss_points=12)
    torch.save(last, tmp_path / "order_last.pt")
    with caplog.at_level("INFO", logger=train_mod.log.name):
        fit("order", v, MODEL, config(order_epochs=2, epochs=40, loss_points=6), train, val, tmp_path)
    assert "resuming after epoch 0" in caplog.text
    assert torch.load(tmp_path / "order.pt", weights_only=True)["epochs"] == 2


def test_masked_diagrams_and_pose_only_models_train_and_predict(tmp_path, data):
    train, val = data
    masked = []
    for s in train:
        s = Sample(**{**s.__dict__})
        s.visible = torch.ones(s.n_parts, dtype=torch.bool)
        s.visible[1] = False  # a hidden diagram
        s.image = s.image.clone()
        s.image[1] = 0
        masked.append(s)
    v = Variant("mpa", model="manualpa", use_text=False, predict_trajectory=False, lambda_st=0, lambda_sr=0, lambda_rmse=1, mask_steps=2)
    cfg = config(epochs=2, order_epochs=2)
    order = fit("order", v, MODEL, cfg, masked, [], tmp_path)
    traj = fit("trajectory", v, MODEL, cfg, masked, [], tmp_path)
    order_model, _ = load_model(order)
    traj_model, spec = load_model(traj)
    assert spec["n_times"] == 1
    table = predict_variant("mpa", order_model, traj_model, masked[:2], seed=0)
    n_parts = sum(s.n_parts for s in masked[:2])
    assert len(table) == 2 * n_parts * 4  # two settings x parts x T
    for (setting, aid), g in table.groupby(["setting", "assembly_id"]):
        steps = g.groupby("step").part_id.nunique()
        assert (steps == 1).all() and g.part_id.nunique() == len(steps)  # a permutation
        q = g[["qw", "qx", "qy", "qz"]].to_numpy()
        assert np.allclose(np.linalg.norm(q, axis=1), 1)
    gt = table[table.setting == "gt_order"]
    assert (gt.part_id == "p" + gt.step.astype(str)).all()
    # heuristic path: the final pose reached at k = T-1, the stationary base never moves
    base = gt[(gt.assembly_id == "a00") & (gt.step == 0)]
    assert np.allclose(base[["tx", "ty", "tz"]].to_numpy(), base[["tx", "ty", "tz"]].to_numpy()[-1])


def test_eval_mode_matches_train_mode_after_batch_norm_recalibration(data):
    """Precise BN: eval-mode PointNet features equal train-mode ones on the same full batch."""
    from assemblybench.models.checkpoint import build_model, model_spec
    from assemblybench.models.data import collate
    from assemblybench.training.loop import recalibrate_batch_norm

    train, _ = data
    torch.manual_seed(0)
    model = build_model(model_spec("order", Variant("tiny"), MODEL, config(), train))
    with torch.no_grad():  # move the weights so the initial running statistics are stale
        for p in model.points.parameters():
            p.add_(0.3 * torch.randn_like(p))
    batch = collate(train)
    model.train()
    with torch.no_grad():
        reference = model.points(batch["points"], batch["mask"])
    model.eval()
    with torch.no_grad():
        stale = model.points(batch["points"], batch["mask"])
    recalibrate_batch_norm(model, train, batch_size=len(train), device="cpu")
    assert not model.training
    with torch.no_grad():
        evaluated = model.points(batch["points"], batch["mask"])
    scale = reference.abs().mean()
    # same statistics up to the unbiased (n-1) variance batch norm keeps, compounded over 5 layers
    assert (evaluated - reference).abs().mean() < 0.02 * scale
    assert (stale - reference).abs().mean() > 0.2 * scale


def test_batch_norm_over_a_subset_takes_the_statistics_of_its_rows_alone(data):
    """train.bn_assemblies: the statistics of a fixed seeded subset; all rows in order for 0."""
    from assemblybench.models.checkpoint import build_model, model_spec
    from assemblybench.training.loop import calibration_rows, recalibrate_batch_norm

    train, _ = data
    assert calibration_rows(len(train), 0, seed=0) == list(range(len(train)))
    assert calibration_rows(len(train), len(train) + 3, seed=0) == list(range(len(train)))
    rows = calibration_rows(len(train), 2, seed=0)
    assert len(rows) == 2 == len(set(rows)) and rows == calibration_rows(len(train), 2, seed=0)
    assert calibration_rows(40, 10, seed=0) != calibration_rows(40, 10, seed=1)
    torch.manual_seed(0)
    model = build_model(model_spec("order", Variant("tiny"), MODEL, config(), train))
    recalibrate_batch_norm(model, train, batch_size=2, device="cpu", rows=rows)
    subset = [m.running_mean.clone() for m in model.points.modules() if isinstance(m, torch.nn.BatchNorm1d)]
    model.train()
    recalibrate_batch_norm(model, [train[r] for r in rows], batch_size=2, device="cpu")
    alone = [m.running_mean for m in model.points.modules() if isinstance(m, torch.nn.BatchNorm1d)]
    assert all(torch.equal(a, b) for a, b in zip(subset, alone))  # one batch of those two rows, nothing else
    recalibrate_batch_norm(model, train, batch_size=2, device="cpu")
    everything = [m.running_mean for m in model.points.modules() if isinstance(m, torch.nn.BatchNorm1d)]
    assert not torch.equal(everything[0], subset[0])
