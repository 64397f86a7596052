"""The 3D viewer pages without a browser: display meshes, the page data of each track, the page
itself, the `viewer` subcommand and the report's links (hand-built results folder)."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest
import trimesh

from assemblybench.cli import main
from assemblybench.io import schema
from assemblybench.report.viewer import THREE_FILE, THREE_LICENSE, VENDOR, page_html, three_version
from assemblybench.report.viewer_data import ViewerData, ViewerSources, clean_poses
from assemblybench.report.viewer_index import read_index, viewer_links
from assemblybench.report.viewer_mesh import decode_positions, display_mesh, quantisation_error
from assemblybench.sim.collision_mesh import surface_hausdorff
from test_report_fixtures import T, write_results


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """The report fixture plus a rollout table of asm_a in which p2's step blew up."""
    root = write_results(tmp_path_factory.mktemp("viewer") / "results")
    pred = schema.read_table(root / "variants" / "assemblydyno" / "predictions.parquet", schema.PREDICTIONS)
    rows = pred[(pred.setting == "gt_order") & (pred.assembly_id == "asm_a")].copy()
    rows["contact"] = False
    rows["blown_up"] = rows.part_id == "p2"
    schema.write_table(rows, root / "variants" / "assemblydyno" / "rollouts_gt_order.parquet", schema.ROLLOUTS)
    rejects = pd.DataFrame([{"stage": "simulate:assemblydyno/gt_order", "assembly_id": "asm_a", "part_id": "p2",
                             "path": None, "reason": "interval 0 moved 8.76 sim units, commanded 0.292"}])
    schema.write_table(rejects, root / "variants" / "assemblydyno" / "rollouts_gt_order_rejects.parquet", schema.REJECTS)
    return root


def sources(root, **kw) -> ViewerSources:
    base = dict(dataset=root / "dataset", manuals=root / "manuals",
                predictions=root / "variants" / "assemblydyno" / "predictions.parquet",
                rollouts=root / "variants" / "assemblydyno" / "rollouts_gt_order.parquet",
                rollout_rejects=root / "variants" / "assemblydyno" / "rollouts_gt_order_rejects.parquet",
                metrics=root / "metrics" / "assemblydyno" / "gt_order.parquet")
    return ViewerSources(**{**base, **kw})


# ---------------------------------------------------------------- display meshes

def test_a_fine_mesh_is_decimated_within_its_tolerance_and_the_error_is_stated():
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.02)  # 20,480 faces
    packed = display_mesh(sphere, max_faces=800, tolerance_m=0.2e-3)
    assert packed.n_faces_original == len(sphere.faces)
    assert packed.n_faces <= 1600  # 800, or one doubling of the budget
    assert 0 < packed.error_m <= 0.2e-3 + quantisation_error(packed.step)
    # the stated error bounds the real one: the decoded mesh against the original surface
    drawn = trimesh.Trimesh(decode_positions(packed), np.frombuffer(packed.indices, "<u2").reshape(-1, 3))
    assert surface_hausdorff(sphere, drawn, n_samples=4000) <= 1.5 * packed.error_m


def test_a_coarse_mesh_is_kept_and_only_quantised():
    box = trimesh.creation.box((0.03, 0.02, 0.01))
    packed = display_mesh(box, max_faces=800, tolerance_m=1e-4)
    assert packed.n_faces == packed.n_faces_original == 12
    err = np.abs(decode_positions(packed) - box.vertices).max()
    assert err <= quantisation_error(packed.step) and packed.error_m == pytest.approx(quantisation_error(packed.step))
    assert quantisation_error(packed.step) < 1e-6  # 16 bits over 3 cm


def test_a_mesh_the_decimation_cannot_bring_under_tolerance_is_drawn_as_it_is():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.02)
    packed = display_mesh(sphere, max_faces=20, tolerance_m=1e-9)
    assert packed.n_faces == len(sphere.faces)


def test_unusable_poses_are_held_at_the_last_usable_one():
    poses = np.tile([1.0, 0, 0, 0, 0.1, 0.2, 0.3], (4, 1))
    poses[2, :4] = 0.0  # the simulator's lost pose
    poses[3, 5] = np.nan
    clean, bad = clean_poses(poses)
    assert bad and np.isfinite(clean).all()
    np.testing.assert_allclose(clean[2:], np.tile(poses[1], (2, 1)))
    all_bad, flagged = clean_poses(np.zeros((3, 7)))
    assert flagged and np.allclose(all_bad[:, 0], 1.0)


# ---------------------------------------------------------------- page data

def track(data, key):
    return next(t for t in data["tracks"] if t["key"] == key)


def test_page_data_has_every_track_and_marks_the_blown_up_rollout(results):
    data = ViewerData(sources(results)).assembly("asm_a")
    assert [t["key"] for t in data["tracks"]] == ["gt", "pred", "sim"] and data["missing_tracks"] == []
    assert data["T"] == T and len(data["parts"]) == len(data["steps"]) == 3
    # three identical boxes share one display mesh
    assert len(data["meshes"]) == 1 and {p["mesh"] for p in data["parts"]} == {0}
    gt, pred, sim = (track(data, k) for k in ("gt", "pred", "sim"))
    true = schema.read_table(results / "dataset" / "trajectories.parquet", schema.TRAJECTORIES)
    p1 = true[(true.assembly_id == "asm_a") & (true.part_id == "p1")].sort_values("k")
    np.testing.assert_allclose(gt["parts"][1]["poses"], p1[schema.POSE_COLUMNS].to_numpy(), atol=1e-6)
    np.testing.assert_allclose(np.array(pred["parts"][1]["poses"])[:, 5], p1.ty + 0.003, atol=1e-6)  # the fixture's shift
    failed = {p["part"]: p for p in sim["parts"] if p["failed"]}
    assert list(failed) == [2] and "8.76 sim units" in failed[2]["status"]["text"]
    # the simulator held earlier parts at their predicted final pose: the rest pose of the sim track
    assert sim["parts"][1]["rest"] == pred["parts"][1]["poses"][-1]
    assert data["steps"][2]["text"] == "Attach block 2." and data["steps"][2]["diagram"].startswith("data:image/png;base64,")
    assert data["camera"]["from_manual"] is False  # the fixture has no camera ranking: the default isometric view
    assert data["display"]["max_error_m"] < 1e-6


def test_an_assembly_outside_the_simulated_subset_has_no_sim_track_and_says_why(results):
    data = ViewerData(sources(results)).assembly("asm_b")
    assert [t["key"] for t in data["tracks"]] == ["gt", "pred"]
    assert data["missing_tracks"] == ["not in the simulated subset (sim.max_assemblies)"]
    alone = ViewerData(sources(results, predictions=None, rollouts=None, metrics=None)).assembly("asm_b")
    assert [t["key"] for t in alone["tracks"]] == ["gt"] and len(alone["missing_tracks"]) == 2


def test_in_the_standard_setting_a_part_moves_at_its_predicted_step(results, tmp_path):
    pred = schema.read_table(results / "variants" / "assemblydyno" / "predictions.parquet", schema.PREDICTIONS)
    std = pred[(pred.setting == "standard") & (pred.assembly_id == "asm_b")].copy()
    std["step"] = std.part_id.map({"p0": 0, "p1": 2, "p2": 1}).astype("int32")  # the model swapped two steps
    schema.write_table(std, tmp_path / "predictions.parquet", schema.PREDICTIONS)
    data = ViewerData(sources(results, predictions=tmp_path / "predictions.parquet", setting="standard",
                              rollouts=None, metrics=None)).assembly("asm_b")
    steps = {p["part"]: p["step"] for p in track(data, "pred")["parts"]}
    assert steps == {0: 0, 1: 2, 2: 1}
    assert [p["step"] for p in data["parts"]] == [0, 1, 2]  # colours and the manual stay in the true order


def test_the_camera_looks_from_the_manuals_chosen_view(results, tmp_path):
    ranking = pd.DataFrame([{"assembly_id": "asm_a", "camera": "az225_el-35", "azimuth_deg": 225.0,
                             "elevation_deg": -35.264, "score": 1.0, "rank": 0}])
    manuals = tmp_path / "manuals"
    manuals.mkdir()
    for f in (results / "manuals").iterdir():
        (manuals / f.name).symlink_to(f)
    schema.write_table(ranking, manuals / "camera_ranking.parquet", schema.CAMERA_RANKING)
    cam = ViewerData(sources(results, manuals=manuals)).assembly("asm_a")["camera"]
    assert cam["from_manual"] and cam["name"] == "az225_el-35"
    az, el = np.radians(225.0), np.radians(-35.264)
    np.testing.assert_allclose(cam["to_eye"], [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], atol=1e-9)
    assert cam["up"] == [0.0, 0.0, 1.0] and cam["half"] > 0.05  # framed on the whole true motion (5 cm paths)


# ---------------------------------------------------------------- the page

def test_the_page_carries_its_data_and_loads_three_from_beside_it(results):
    data = ViewerData(sources(results)).assembly("asm_a")
    data["steps"][0]["text"] = "a text with </script> in it"  # must not end the data's script
    html = page_html(data)
    assert "{{" not in html
    blob = re.search(r'<script type="application/json" id="viewer-data">(.*?)</script>', html, re.S).group(1)
    assert json.loads(blob.replace("<\\/", "</"))["steps"][0]["text"] == "a text with </script> in it"
    assert f'<script src="{THREE_FILE}"></script>' in html and "http://" not in html and "https://" not in html
    inline = page_html(data, inline_three=True)
    assert "<script src=" not in inline and len(inline) > len(html) + 400_000


def test_the_vendored_three_js_has_its_version_and_licence():
    bundle = (VENDOR / THREE_FILE).read_text()
    version = three_version()
    assert re.fullmatch(r"0\.\d+\.\d+", version)
    assert f'"{version.split(".")[1]}"' in bundle  # three's REVISION constant inside the bundle
    assert "MIT License" in (VENDOR / THREE_LICENSE).read_text()
    assert (VENDOR / "update_three.sh").stat().st_mode & 0o111  # the update script runs as it is


# ---------------------------------------------------------------- the subcommand and the report's links

def test_viewer_stage_writes_a_page_per_test_assembly_and_the_report_links_them(results, tmp_path):
    out = tmp_path / "report" / "viewer"
    variant = results / "variants" / "assemblydyno"
    assert main(["viewer", "--dataset", str(results / "dataset"), "--manuals", str(results / "manuals"),
                 "--predictions", str(variant / "predictions.parquet"), "--rollouts", str(variant / "rollouts_gt_order.parquet"),
                 "--metrics", str(results / "metrics" / "assemblydyno" / "gt_order.parquet"), "--out", str(out),
                 "--log", str(tmp_path / "viewer.log")]) == 0
    assert sorted(p.name for p in out.glob("*.html")) == ["asm_a.html", "asm_b.html"]
    assert (out / THREE_FILE).read_bytes() == (VENDOR / THREE_FILE).read_bytes() and (out / THREE_LICENSE).exists()
    index = read_index(out)
    assert index["variant"] == "assemblydyno" and index["three"] == three_version()
    by_id = {p["assembly_id"]: p for p in index["pages"]}
    assert by_id["asm_a"]["failed_parts"] == 1 and by_id["asm_b"]["failed_parts"] is None
    assert all(p["bytes"] < 100_000 for p in index["pages"])
    assert "viewer pages" in (tmp_path / "viewer.log").read_text()

    from assemblybench.report.page import report_page
    links = viewer_links(out, tmp_path / "report")
    html = report_page("t", "i", [], [], links)
    for aid in ("asm_a", "asm_b"):
        assert f'href="viewer/{aid}.html"' in html


def test_viewer_stage_names_a_missing_input_and_how_to_build_it(results, tmp_path):
    missing = tmp_path / "rollouts_gt_order.parquet"
    with pytest.raises(FileNotFoundError, match=r"rollouts_gt_order\.parquet.*simulate stage"):
        main(["viewer", "--dataset", str(results / "dataset"), "--rollouts", str(missing), "--out", str(tmp_path / "v")])
    with pytest.raises(FileNotFoundError, match="no viewer index"):
        read_index(tmp_path)
    with pytest.raises(ValueError, match="no assemblies in split 'val'"):
        main(["viewer", "--dataset", str(results / "dataset"), "--out", str(tmp_path / "v"),
              "--config", '{"report": {"viewer_split": "val"}}'])
