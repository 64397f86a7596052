"""The principal-component projection of the image tokens (features/token_pca.py)."""

import math

import numpy as np
import pytest
import torch

from assemblybench.features import cache as cache_mod
from assemblybench.features import token_pca
from assemblybench.features.cache import FeaturesConfig, build_feature_cache, load_cached
from assemblybench.io.dataset import Dataset
from assemblybench.models.data import load_samples
from test_features_cache import StubText, make_fixture


def test_two_tokens_on_a_line_project_to_plus_and_minus_root_two():
    # tokens (0, 0) and (2, 2): mean (1, 1), covariance [[2, 2], [2, 2]], first component (1, 1) / sqrt(2)
    moments = token_pca.TokenMoments()
    moments.add(torch.tensor([[[0.0, 0.0]], [[2.0, 2.0]]]), torch.tensor([True, True]))
    pca = moments.fit(1)
    assert torch.allclose(pca["mean"], torch.tensor([1.0, 1.0]))
    assert torch.allclose(pca["basis"][:, 0], torch.tensor([1.0, 1.0]) / math.sqrt(2))
    assert pca["explained"].tolist() == pytest.approx([4.0]) and pca["total_variance"] == pytest.approx(4.0)
    coords = token_pca.project(pca, torch.tensor([[[0.0, 0.0]], [[2.0, 2.0]], [[5.0, 5.0]]]), torch.tensor([True, True, False]))
    assert coords[:, 0, 0].tolist() == pytest.approx([-math.sqrt(2), math.sqrt(2), 0.0])  # a hidden step stays zero


def test_fit_agrees_with_numpy_and_fixes_the_signs():
    rng = np.random.default_rng(0)
    directions = np.linalg.qr(rng.normal(size=(12, 3)))[0]  # three orthonormal directions, variances 9, 4, 1
    x = 5.0 + rng.normal(size=(4000, 3)) * [3.0, 2.0, 1.0] @ directions.T + 0.01 * rng.normal(size=(4000, 12))
    moments = token_pca.TokenMoments()
    for chunk in np.array_split(x, 8):  # eight assemblies of one step of 500 tokens
        moments.add(torch.tensor(chunk, dtype=torch.float32)[None], torch.tensor([True]))
    pca = moments.fit(3)
    values, vectors = np.linalg.eigh(np.cov(x.T))
    assert pca["explained"].numpy() == pytest.approx(values[::-1][:3], rel=1e-4)
    assert np.abs(pca["basis"].numpy().T @ vectors[:, ::-1][:, :3]) == pytest.approx(np.eye(3), abs=1e-4)
    largest = pca["basis"].abs().argmax(dim=0)
    assert (pca["basis"][largest, torch.arange(3)] > 0).all()
    assert np.abs(pca["basis"].numpy().T @ directions) == pytest.approx(np.eye(3), abs=0.05)  # sampling error of 4000 tokens


def test_hidden_steps_do_not_enter_the_fit():
    shown = torch.tensor([[[0.0, 0.0]], [[2.0, 2.0]], [[100.0, -100.0]]])
    moments = token_pca.TokenMoments()
    moments.add(shown, torch.tensor([True, True, False]))
    assert moments.n == 2 and torch.allclose(moments.fit(1)["mean"], torch.tensor([1.0, 1.0]))


def test_bad_settings_and_mismatched_caches_are_refused():
    moments = token_pca.TokenMoments()
    with pytest.raises(ValueError, match="no shown diagram"):
        moments.fit(2)
    moments.add(torch.randn(3, 4, 6), torch.tensor([True, True, True]))
    with pytest.raises(ValueError, match="pca_channels = 7.*choose 1..6"):
        moments.fit(7)
    with pytest.raises(ValueError, match=r"a\.pt: tokens of 5 channels.*projects 6.*rerun the features stage"):
        token_pca.project(moments.fit(2), torch.randn(1, 4, 5), torch.tensor([True]), "a.pt")


class StubImages:
    """4 tokens of 16 channels: the 8 x 8 block means of the diagram's grey levels (no network)."""

    def __call__(self, images):
        grey = torch.as_tensor(np.asarray(images)).float().mean(dim=-1)  # (B, 224, 224)
        blocks = torch.nn.functional.adaptive_avg_pool2d(grey[:, None], 8).reshape(len(images), 4, 16)
        return blocks


@pytest.fixture
def stub_encoders(monkeypatch):
    monkeypatch.setattr(cache_mod, "build_text_encoder", lambda cfg, device: StubText())
    monkeypatch.setattr(cache_mod, "build_image_encoder", lambda cfg, device: StubImages())


def test_the_features_stage_fits_on_the_training_split_and_the_models_read_the_projection(tmp_path, stub_encoders):
    data, manuals = make_fixture(tmp_path, n_assemblies=5)  # asm00-02 train, asm03 val, asm04 test
    dataset = Dataset(data)
    ids, train_ids = dataset.ids(), dataset.ids("train")
    out = tmp_path / "features"
    build_feature_cache(ids, manuals, out, FeaturesConfig(mask_steps=2, pca_channels=3), train_ids=train_ids)
    pca = token_pca.load(out)
    expected = token_pca.TokenMoments()
    for a in train_ids:
        cached = load_cached(out, a)
        expected.add(cached["image"], cached["visible"])
    reference = expected.fit(3)
    assert torch.equal(pca["basis"], reference["basis"]) and torch.equal(pca["mean"], reference["mean"])
    with_val = token_pca.TokenMoments()
    for a in [*train_ids, "asm03"]:
        cached = load_cached(out, a)
        with_val.add(cached["image"], cached["visible"])
    assert not torch.allclose(with_val.fit(3)["mean"], pca["mean"])  # the validation diagrams would have moved it

    for masked in (False, True):
        sample = load_samples(dataset, out, "test", 16, 0, masked)[0]
        cached = load_cached(out, "asm04")
        image, shown = ("image_masked", "visible_masked") if masked else ("image", "visible")
        assert sample.image.shape == (3, 4, 3) and sample.image.dtype == torch.float16
        assert torch.equal(sample.image, token_pca.project(pca, cached[image], cached[shown]))

    build_feature_cache(ids, manuals, out, FeaturesConfig(mask_steps=2, pca_channels=0), train_ids=train_ids)
    assert token_pca.load(out) is None  # channels 0: the tokens as cached
    assert load_samples(dataset, out, "test", 16, 0, False)[0].image.shape == (3, 4, 16)


def test_a_projection_without_training_assemblies_is_refused(tmp_path, stub_encoders):
    data, manuals = make_fixture(tmp_path, n_assemblies=4)
    with pytest.raises(ValueError, match="none of the assemblies is in the training split"):
        build_feature_cache(["asm02", "asm03"], manuals, tmp_path / "f", FeaturesConfig(pca_channels=2), train_ids=["asm00"])
