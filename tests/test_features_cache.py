"""The feature cache on a tiny dataset + manuals fixture (encoders real for images, stubbed for text)."""

import numpy as np
import pandas as pd
import pytest
import torch
import trimesh
from PIL import Image, ImageDraw

from assemblybench.features import cache as cache_mod
from assemblybench.features.cache import FeaturesConfig, build_feature_cache, load_cached
from assemblybench.io import schema

T = 4


def make_fixture(root, n_assemblies=4, n_parts=3, n_points=64, seed=0):
    """A dataset folder and a manuals folder that follow the stage contracts.

    Each assembly: a base plate and two identical blocks (one group) that come
    down onto it; one PNG per step draws the parts placed so far.
    """
    rng = np.random.default_rng(seed)
    data, manuals = root / "dataset", root / "manuals"
    (manuals / "diagrams").mkdir(parents=True)
    splits = (["train"] * (n_assemblies - 2) + ["val", "test"])[:n_assemblies]
    rows = {k: [] for k in ("assemblies", "parts", "points", "trajectories", "steps", "msteps", "cameras")}
    for a in range(n_assemblies):
        aid = f"asm{a:02d}"
        (data / "meshes" / aid).mkdir(parents=True)
        offset = rng.normal(size=3)  # the world frame is not centred on the assembly
        extents = [(0.4, 0.4, 0.05), (0.1, 0.1, 0.1), (0.1, 0.1, 0.1)][:n_parts]
        finals = [offset, offset + [-0.1, 0, 0.075], offset + [0.1, 0, 0.075]][:n_parts]
        for i, (ext, fin) in enumerate(zip(extents, finals)):
            pid = f"p{i}"
            mesh = trimesh.creation.box(extents=ext)
            mesh.export(data / "meshes" / aid / f"{pid}.obj")
            pts = trimesh.sample.sample_surface(mesh, n_points, seed=a * 10 + i)[0].astype(np.float32)
            rows["parts"].append(dict(assembly_id=aid, part_id=pid, name="block" if i else "plate", kind=None,
                                      group_id=0 if i == 0 else 1, mesh_path=f"meshes/{aid}/{pid}.obj",
                                      extent_x=ext[0], extent_y=ext[1], extent_z=ext[2], volume=float(np.prod(ext)),
                                      n_points=n_points))
            rows["points"].append(dict(assembly_id=aid, part_id=pid, points=[list(map(float, p)) for p in pts]))
            for k in range(T):
                lift = 0.0 if i == 0 else 0.3 * (1 - k / (T - 1))
                t = np.asarray(fin) + [0, 0, lift]
                rows["trajectories"].append(dict(assembly_id=aid, step=i, k=k, part_id=pid, qw=1.0, qx=0.0, qy=0.0, qz=0.0,
                                                 tx=t[0], ty=t[1], tz=t[2]))
            cat = "stationary" if i == 0 else "translational"
            rows["steps"].append(dict(assembly_id=aid, step=i, part_id=pid, category=cat, text=None, diagram_path=None,
                                      segmentation_path=None, flag=None))
            img = Image.new("RGB", (224, 224), "white")
            draw = ImageDraw.Draw(img)
            for j in range(i + 1):  # the object after step i
                x0 = 40 + 50 * j + 5 * a
                draw.rectangle([x0, 80 + 20 * j, x0 + 60, 150], outline="black", width=2)
            path = f"diagrams/{aid}_{i}.png"
            img.save(manuals / path)
            text = None if (a == 0 and i == 2) else f"Step {i + 1}: place the {'plate' if i == 0 else 'block'}."
            rows["msteps"].append(dict(assembly_id=aid, step=i, part_id=pid, category=cat, text=text, diagram_path=path,
                                       segmentation_path=None, flag=None))
        azimuth = (45.0, 135.0, 225.0, 315.0)[a % 4]  # the manual's camera (rank 0) varies by assembly
        rows["cameras"].append(dict(assembly_id=aid, camera=f"az{azimuth:03.0f}_el+35", azimuth_deg=azimuth,
                                    elevation_deg=35.264, score=1.0, rank=0))
        rows["assemblies"].append(dict(assembly_id=aid, source="synthetic", family="fixture", n_parts=n_parts,
                                       split=splits[a], seed=seed, scale=1 / 0.4, plan_time_s=0.0))
    frames = {k: pd.DataFrame(v) for k, v in rows.items()}
    for col in ("step", "k"):
        frames["trajectories"][col] = frames["trajectories"][col].astype("int32")
    for k in ("steps", "msteps"):
        frames[k]["step"] = frames[k]["step"].astype("int32")
    frames["parts"] = frames["parts"].astype({"group_id": "int32", "n_points": "int32"})
    frames["assemblies"] = frames["assemblies"].astype({"n_parts": "int32"})
    schema.write_table(frames["assemblies"], data / "assemblies.parquet", schema.ASSEMBLIES)
    schema.write_table(frames["parts"], data / "parts.parquet", schema.PARTS)
    schema.write_table(frames["points"], data / "points.parquet", schema.POINTS)
    schema.write_table(frames["trajectories"], data / "trajectories.parquet", schema.TRAJECTORIES)
    schema.write_table(frames["steps"], data / "steps.parquet", schema.STEPS)
    schema.write_table(frames["msteps"], manuals / "steps.parquet", schema.STEPS)
    schema.write_table(frames["cameras"].astype({"rank": "int32"}), manuals / "camera_ranking.parquet",
                       schema.CAMERA_RANKING)
    pd.DataFrame(columns=schema.REJECTS.names).pipe(schema.write_table, data / "rejects.parquet", schema.REJECTS)
    return data, manuals


class StubText:
    """Deterministic 8-d unit vectors from the text's bytes (the cache logic is under test, not MiniLM)."""

    dim = 8

    def __call__(self, texts):
        out = torch.tensor([[float(sum(t.encode()) % (7 + j)) + 1 for j in range(8)] for t in texts])
        return torch.nn.functional.normalize(out, dim=-1)


@pytest.fixture
def stub_text(monkeypatch):
    monkeypatch.setattr(cache_mod, "build_text_encoder", lambda cfg, device: StubText())


@pytest.mark.slow
def test_cache_shapes_masks_and_resume(tmp_path, stub_text, monkeypatch):
    _, manuals = make_fixture(tmp_path, n_assemblies=2)
    cfg = FeaturesConfig(mask_steps=2, seed=0)
    out = tmp_path / "features"
    index = build_feature_cache(["asm00", "asm01"], manuals, out, cfg)
    assert list(index.n_tokens) == [49, 49] and list(index.image_dim) == [1280, 1280]
    assert schema.read_table(out / "index.parquet", schema.FEATURES_INDEX).missing_texts.tolist() == [1, 0]
    f = load_cached(out, "asm01")
    assert f["manual_camera"] == "az135_el+35"  # asm01's chosen camera, and its frame: a turn by -135 deg about z
    assert np.allclose(f["manual_frame"], [np.cos(np.radians(-67.5)), 0, 0, np.sin(np.radians(-67.5))])
    f = load_cached(out, "asm00")
    assert f["image"].shape == (3, 49, 1280) and f["text"].shape == (3, 8)
    assert f["has_text"].tolist() == [True, True, False] and float(f["text"][2].abs().sum()) == 0
    vis = f["visible_masked"]
    assert vis[0] and 1 <= int((~vis).sum()) <= 2
    hidden = torch.nonzero(~vis).flatten()
    assert float(f["image_masked"][hidden].abs().sum()) == 0
    assert torch.equal(f["image_masked"][0], f["image"][0])  # step 0 is never masked
    if vis[2] and not vis[1]:  # step 2 then shows parts 1 and 2 together
        assert not torch.equal(f["image_masked"][2], f["image"][2])

    # a second run encodes nothing
    def fail(*a, **k):
        raise AssertionError("re-encoded a cached assembly")

    monkeypatch.setattr(cache_mod, "build_image_encoder", fail)
    again = build_feature_cache(["asm00", "asm01"], manuals, out, cfg)
    assert again.equals(index)


def test_missing_manual_steps_name_the_file(tmp_path, stub_text):
    _, manuals = make_fixture(tmp_path, n_assemblies=2)
    with pytest.raises(ValueError, match="steps.parquet"):
        build_feature_cache(["asm00", "nope"], manuals, tmp_path / "f", FeaturesConfig())
