"""End to end: tiny dataset, predictions and rollouts tables -> the evaluate stage."""

import argparse
import json

import numpy as np
import pandas as pd
import pytest
import trimesh

from assemblybench.io import schema
from assemblybench.stages.evaluate import failures_path, run_evaluate, run_evaluate_gt_sim

T = 3
CUBE = (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) - 0.25) * 0.02  # 2 cm, metres
TETRA_FACES = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]  # every part's mesh: the tetrahedron of its points
SCALE = 2.0  # normalised = 2 x metres (the metrics do not check it against the bbox)


def straight(start, end):
    """T poses, identity rotation, translation from start to end."""
    t = np.linspace(start, end, T)
    return np.concatenate([np.tile([1.0, 0, 0, 0], (T, 1)), t], axis=1)


# assembly A: base + two identical bolts; B: base + plate; C is in the train split
TRUE = {
    "A": [("base", 0, "stationary", straight([0, 0, 0], [0, 0, 0])),
          ("bolt1", 1, "translational", straight([0.1, 0, 0.3], [0.1, 0, 0.05])),
          ("bolt2", 1, "translational", straight([-0.1, 0, 0.3], [-0.1, 0, 0.05]))],
    "B": [("base", 0, "stationary", straight([0, 0, 0], [0, 0, 0])),
          ("plate", 1, "insertion", straight([0, 0.2, 0.1], [0, 0, 0.1]))],
    "C": [("base", 0, "stationary", straight([0, 0, 0], [0, 0, 0])),
          ("plate", 1, "insertion", straight([0, 0.2, 0.1], [0, 0, 0.1]))],
}


def pose_rows(aid, step, part, traj, **extra):
    return [{"assembly_id": aid, "step": step, "k": k, "part_id": part, **dict(zip(schema.POSE_COLUMNS, traj[k])), **extra} for k in range(T)]


def write_dataset(root):
    asm, parts, points, trajs, steps = [], [], [], [], []
    for aid, plist in TRUE.items():
        asm.append({"assembly_id": aid, "source": "synthetic", "family": "test", "n_parts": len(plist), "split": "train" if aid == "C" else "test", "seed": 0, "scale": SCALE, "plan_time_s": 0.0})
        for step, (pid, group, cat, traj) in enumerate(plist):
            parts.append({"assembly_id": aid, "part_id": pid, "name": pid, "kind": None, "group_id": group, "mesh_path": f"meshes/{aid}/{pid}.obj", "extent_x": 0.02, "extent_y": 0.02, "extent_z": 0.02, "volume": 1e-6, "n_points": len(CUBE)})
            points.append({"assembly_id": aid, "part_id": pid, "points": CUBE.tolist()})
            steps.append({"assembly_id": aid, "step": step, "part_id": pid, "category": cat, "text": None, "diagram_path": None, "segmentation_path": None, "flag": None})
            trajs += pose_rows(aid, step, pid, traj)
            (root / "meshes" / aid).mkdir(parents=True, exist_ok=True)
            trimesh.Trimesh(CUBE, TETRA_FACES, process=False).export(root / "meshes" / aid / f"{pid}.obj")
    for name, rows, sch in [("assemblies", asm, schema.ASSEMBLIES), ("parts", parts, schema.PARTS), ("points", points, schema.POINTS), ("trajectories", trajs, schema.TRAJECTORIES), ("steps", steps, schema.STEPS)]:
        schema.write_table(pd.DataFrame(rows), root / f"{name}.parquet", sch)


def traj_of(aid, pid):
    return next(t for p, _, _, t in TRUE[aid] if p == pid)


@pytest.fixture
def tables(tmp_path):
    write_dataset(tmp_path / "dataset")
    keys = dict(variant="full", setting="standard")
    # A: bolts swapped (identical, so correct); B: no prediction at all (rejected upstream)
    pred = pose_rows("A", 0, "base", traj_of("A", "base"), **keys)
    pred += pose_rows("A", 1, "bolt2", traj_of("A", "bolt1"), **keys)
    pred += pose_rows("A", 2, "bolt1", traj_of("A", "bolt2"), **keys)
    # gt_order: perfect predictions of both assemblies
    for aid in "AB":
        for step, (pid, _, _, traj) in enumerate(TRUE[aid]):
            pred += pose_rows(aid, step, pid, traj, variant="full", setting="gt_order")
    schema.write_table(pd.DataFrame(pred), tmp_path / "pred.parquet", schema.PREDICTIONS)
    # rollouts of the standard setting: base pushed 5 mm along z, bolt2 exact, bolt1 blew up
    base = traj_of("A", "base").copy()
    base[:, 6] += 0.005
    roll = pose_rows("A", 0, "base", base, contact=False, blown_up=False, **keys)
    roll += pose_rows("A", 1, "bolt2", traj_of("A", "bolt1"), contact=True, blown_up=False, **keys)
    roll += pose_rows("A", 2, "bolt1", traj_of("A", "bolt2"), contact=True, blown_up=True, **keys)
    schema.write_table(pd.DataFrame(roll), tmp_path / "roll.parquet", schema.ROLLOUTS)
    return tmp_path


def args_for(tmp, **kw):
    base = dict(dataset=str(tmp / "dataset"), predictions=str(tmp / "pred.parquet"), rollouts=str(tmp / "roll.parquet"), out=str(tmp / "metrics.parquet"), failures=None, variant=None, setting=None, config=json.dumps({"seed": 0, "metrics": {"bootstrap_resamples": 50}}), log=str(tmp / "evaluate.log"))
    base.update(kw)
    return argparse.Namespace(**base)


def agg(frame, setting, metric, **keys):
    sel = (frame.setting == setting) & (frame.metric == metric)
    for col in ("assembly_id", "part_id", "step", "k", "category"):
        sel &= frame[col].isna() if col not in keys else frame[col] == keys[col]
    values = frame[sel].value
    assert len(values) == 1, f"{metric} {keys}: {len(values)} rows"
    return values.iloc[0]


def per_part(frame, setting, metric, assembly_id, part_id):
    sel = (frame.setting == setting) & (frame.metric == metric) & (frame.assembly_id == assembly_id) & (frame.part_id == part_id)
    assert sel.sum() == 1
    return frame[sel].value.iloc[0]


def test_evaluate_stage_end_to_end(tables):
    assert run_evaluate(args_for(tables)) == 0
    m = schema.read_table(tables / "metrics.parquet", schema.METRICS)
    assert set(m.variant) == {"full"} and set(m.setting) == {"standard", "gt_order"}
    assert "C" not in set(m.assembly_id.dropna())

    # standard: A is right (bolts interchangeable), B has no predictions
    assert agg(m, "standard", "pa", assembly_id="A") == 1.0
    assert agg(m, "standard", "kd", assembly_id="A") == pytest.approx(1.0)
    assert agg(m, "standard", "kd", assembly_id="B") == 0.0
    assert agg(m, "standard", "pa") == 0.5 and agg(m, "standard", "sr") == 0.5
    assert agg(m, "standard", "kd") == pytest.approx(0.5)
    # plain tau on A: bolt1 predicted at step 2, bolt2 at 1: (2 - 1) / 3 = 1/3; B: 0
    assert agg(m, "standard", "kd_plain", assembly_id="A") == pytest.approx(1 / 3)
    assert agg(m, "standard", "kd_plain") == pytest.approx(1 / 6)
    assert agg(m, "standard", "n_missing_parts") == 2 and agg(m, "standard", "n_parts") == 5
    assert agg(m, "standard", "scd", assembly_id="A") == pytest.approx(0.0, abs=1e-12)
    assert per_part(m, "standard", "pred_step", "A", "bolt1") == 2

    # simulated: base off by 5 mm = 0.01 normalised -> CD = 2e-4 at every frame
    assert per_part(m, "standard", "acd", "A", "base") == pytest.approx(2e-4)
    assert per_part(m, "standard", "fcd", "A", "bolt2") == pytest.approx(0.0, abs=1e-12)
    # bolt1's rollout blew up: scored on its executed poses (exact here), counted as failed
    assert per_part(m, "standard", "fcd", "A", "bolt1") == pytest.approx(0.0, abs=1e-12)
    assert per_part(m, "standard", "sim_part_correct", "A", "bolt1") == 0.0
    assert agg(m, "standard", "sim_pa", assembly_id="A") == pytest.approx(2 / 3)
    assert agg(m, "standard", "sim_pa") == pytest.approx(1 / 3) and agg(m, "standard", "sim_sr") == 0.0
    assert per_part(m, "standard", "sim_failed", "A", "bolt1") == 1.0 and per_part(m, "standard", "sim_failed", "A", "base") == 0.0
    # FCD over the 5 parts (B has no rollouts: inf), bolt1 blown up:
    #   headline, bolt1 as failed: sorted [0, 2e-4, inf, inf, inf]
    #   executed, bolt1 on its (exact) poses: sorted [0, 0, 2e-4, inf, inf]
    assert agg(m, "standard", "fcd_q25") == pytest.approx(2e-4) and agg(m, "standard", "fcd_q50") == np.inf
    assert agg(m, "standard", "fcd_q25_executed") == pytest.approx(0.0, abs=1e-12)
    assert agg(m, "standard", "fcd_q50_executed") == pytest.approx(2e-4)
    assert agg(m, "standard", "acd_q25") == pytest.approx(2e-4) and agg(m, "standard", "acd_q25_executed") == pytest.approx(0.0, abs=1e-12)
    # per category: translational = the two bolts, one blown up
    assert agg(m, "standard", "mfcd", category="translational") == np.inf
    assert agg(m, "standard", "mfcd_executed", category="translational") == pytest.approx(0.0, abs=1e-12)
    assert agg(m, "standard", "n_failed_rollouts") == 3
    assert agg(m, "standard", "pa", category="translational") == 1.0
    assert agg(m, "standard", "pa", category="insertion") == 0.0
    assert agg(m, "standard", "sim_pa", category="stationary") == 0.5
    assert agg(m, "standard", "pa_by_n_steps", step=2) == 0.0 and agg(m, "standard", "pa_by_n_steps", step=3) == 1.0
    assert agg(m, "standard", "trans_err_pred_q50", k=0) == pytest.approx(0.0)
    # commanded starts: A's bolts start 30 cm above the base, clear; bolt1's rollout (blown up) is
    # the one failure among the 2 clear starts; B has no usable prediction, so no start is checked
    assert agg(m, "standard", "n_checked_starts") == 2 and agg(m, "standard", "start_intersects") == 0.0
    assert agg(m, "standard", "n_sim_checked_starts") == 2 and agg(m, "standard", "sim_failed_clear_start") == 0.5
    assert np.isnan(agg(m, "standard", "sim_failed_intersecting_start"))
    assert per_part(m, "standard", "start_gap", "A", "bolt2") > 0.4  # normalised: 2 x (0.3 m - a few cm)

    # gt_order: perfect, no ordering metric; the true starts checked statically (A's 2 bolts, B's plate), clear
    assert agg(m, "gt_order", "pa") == 1.0 and agg(m, "gt_order", "sr") == 1.0
    assert agg(m, "gt_order", "n_checked_starts") == 3 and agg(m, "gt_order", "start_intersects") == 0.0
    # the true approaches themselves: the full reach from the true direction, for each of the 3 moving parts
    assert agg(m, "gt_order", "n_approaches") == 3
    assert per_part(m, "gt_order", "approach_length", "A", "bolt1") == pytest.approx(0.25 * SCALE)  # lowered 25 cm
    assert agg(m, "gt_order", "approach_reach_q50") == pytest.approx(1.0) and agg(m, "gt_order", "approach_cos_q25") == pytest.approx(1.0)
    assert not ((m.setting == "gt_order") & (m.metric == "kd")).any()

    f = schema.read_table(failures_path(tables / "metrics.parquet"), schema.REJECTS)
    assert (f.stage == "evaluate:full/gt_order").sum() == 5  # no rollouts of gt_order: every part fails
    f = f[f.stage == "evaluate:full/standard"]
    reasons = {(r.assembly_id, r.part_id): r.reason for r in f[f.path.str.endswith("pred.parquet")].itertuples()}
    assert reasons == {("B", "base"): "no prediction for this assembly", ("B", "plate"): "no prediction for this assembly"}
    assert "blew up" in f[(f.assembly_id == "A") & (f.part_id == "bolt1")].reason.iloc[0]
    assert (tables / "evaluate.log").read_text().count("standard") >= 1


def test_evaluate_gt_sim_lists_exceptions(tables):
    rows = []
    for aid in "AB":
        for step, (pid, _, _, traj) in enumerate(TRUE[aid]):
            traj = traj.copy()
            if pid == "plate":
                traj[:, 5] += 0.05  # stuck 5 cm short: fails
            # bolt2 ends exact but was flagged as blown up: a failure all the same
            rows += pose_rows(aid, step, pid, traj, variant="ground_truth", setting="gt_order", contact=False, blown_up=pid == "bolt2")
    schema.write_table(pd.DataFrame(rows), tables / "gt_roll.parquet", schema.ROLLOUTS)
    args = argparse.Namespace(dataset=str(tables / "dataset"), rollouts=str(tables / "gt_roll.parquet"), out=str(tables / "gt.parquet"), exceptions=str(tables / "gt_exc.parquet"), config=json.dumps({"metrics": {"bootstrap_resamples": 50}}), log=None)
    assert run_evaluate_gt_sim(args) == 0
    m = schema.read_table(tables / "gt.parquet", schema.METRICS)
    assert agg(m, "gt_order", "sim_pa") == pytest.approx((2 / 3 + 1 / 2) / 2) and agg(m, "gt_order", "sim_sr") == 0.0
    assert agg(m, "gt_order", "pa") == 1.0
    exc = schema.read_table(tables / "gt_exc.parquet", schema.GT_SIM_EXCEPTIONS)
    assert list(zip(exc.assembly_id, exc.part_id)) == [("A", "bolt2"), ("B", "plate")]
    assert "blew up" in exc.reason.iloc[0] and exc.reason.iloc[1].startswith("final chamfer")


def test_predictions_of_another_split_are_an_error_naming_both(tables):
    # the predictions cover the test split (A, B); the training split's C has none of them
    config = json.dumps({"seed": 0, "metrics": {"split": "train", "bootstrap_resamples": 50}})
    with pytest.raises(ValueError, match=r"pred\.parquet: full/(standard|gt_order) predicts none of the 1 assemblies evaluated "
                                         r"\(metrics split 'train'\)"):
        run_evaluate(args_for(tables, config=config))


def test_evaluate_refuses_unknown_config_keys(tables):
    with pytest.raises(ValueError, match=r"config section 'metrics': .*'pa_treshold' was unexpected"):
        run_evaluate(args_for(tables, config=json.dumps({"metrics": {"pa_treshold": 0.02}})))


def test_text_effect_from_two_metrics_tables(tables):
    from assemblybench.stages.evaluate import run_text_effect

    assert run_evaluate(args_for(tables)) == 0
    full = schema.read_table(tables / "metrics.parquet", schema.METRICS)
    ablation = full.copy()
    ablation["variant"] = "wo_text"
    sel = ablation.metric == "part_cd"
    ablation.loc[sel, "value"] = ablation.loc[sel, "value"] + 0.01  # every part 0.01 worse without text
    schema.write_table(ablation, tables / "ablation.parquet", schema.METRICS)
    args = argparse.Namespace(full=str(tables / "metrics.parquet"), ablation=str(tables / "ablation.parquet"), out=str(tables / "te.parquet"), config=json.dumps({"metrics": {"text_effect_bins": 1}}), log=None)
    assert run_text_effect(args) == 0
    te = schema.read_table(tables / "te.parquet", schema.TEXT_EFFECT)
    # standard: A's 3 parts are finite (B's are missing: +inf, left out); gt_order: all 5 parts
    assert dict(zip(te.setting, te.n)) == {"gt_order": 5, "standard": 3}
    np.testing.assert_allclose(te.median_diff, 0.01)
    assert set(te.variant) == {"full"} and set(te.ablation) == {"wo_text"}


def _gt_order_rollouts(tmp, aids, name):
    """Rollouts of the perfect gt_order predictions: the true trajectories, executed exactly."""
    rows = []
    for aid in aids:
        for step, (pid, _, _, traj) in enumerate(TRUE[aid]):
            rows += pose_rows(aid, step, pid, traj, variant="full", setting="gt_order", contact=False, blown_up=False)
    schema.write_table(pd.DataFrame(rows), tmp / name, schema.ROLLOUTS)
    return str(tmp / name)


def _subset_config(max_assemblies):
    return json.dumps({"seed": 0, "metrics": {"bootstrap_resamples": 50}, "sim": {"split": "test", "max_assemblies": max_assemblies}})


def test_simulated_metrics_over_the_simulated_subset_static_over_the_split(tables):
    from assemblybench.sim.config import subset_ids

    [chosen] = subset_ids(["A", "B"], 1, seed=0)
    n_chosen = len(TRUE[chosen])
    rollouts = _gt_order_rollouts(tables, [chosen], "subset_roll.parquet")
    assert run_evaluate(args_for(tables, rollouts=rollouts, variant="full", setting="gt_order", config=_subset_config(1))) == 0
    m = schema.read_table(tables / "metrics.parquet", schema.METRICS)
    # static: both test assemblies; simulated: the one of the subset, exact (the other is not a failure)
    assert agg(m, "gt_order", "n_assemblies") == 2 and agg(m, "gt_order", "n_parts") == 5 and agg(m, "gt_order", "pa") == 1.0
    assert agg(m, "gt_order", "n_sim_assemblies") == 1
    assert agg(m, "gt_order", "sim_pa") == 1.0 and agg(m, "gt_order", "sim_sr") == 1.0
    assert agg(m, "gt_order", "n_failed_rollouts") == 0
    for name in ("acd_q75", "fcd_q75", "acd_q75_executed", "fcd_q75_executed"):
        assert agg(m, "gt_order", name) == pytest.approx(0.0, abs=1e-12)  # no +inf from the unsimulated assembly
    assert set(m[m.metric == "acd"].assembly_id) == {chosen} and len(m[m.metric == "acd"]) == n_chosen
    assert set(m[m.metric == "sim_pa"].assembly_id.dropna()) == {chosen}
    # per category: static over every part, simulated over the subset's parts only
    assert agg(m, "gt_order", "n_parts", category="stationary") == 2 and agg(m, "gt_order", "pa", category="stationary") == 1.0
    assert agg(m, "gt_order", "sim_pa", category="stationary") == 1.0
    assert agg(m, "gt_order", "mfcd", category="stationary") == pytest.approx(0.0, abs=1e-12)
    other_category = "insertion" if chosen == "A" else "translational"  # only in the unsimulated assembly
    assert agg(m, "gt_order", "pa", category=other_category) == 1.0
    assert not ((m.metric == "sim_pa") & (m.category == other_category)).any()
    assert agg(m, "gt_order", "n_assemblies_by_n_steps", step=len(TRUE[chosen])) == 1
    assert not ((m.metric == "sim_pa_by_n_steps") & (m.step == 5 - n_chosen)).any()
    failures = schema.read_table(failures_path(tables / "metrics.parquet"), schema.REJECTS)
    assert failures.empty

    # without the subset the same rollouts leave the other assembly failed
    assert run_evaluate(args_for(tables, rollouts=rollouts, variant="full", setting="gt_order", config=_subset_config(0))) == 0
    m = schema.read_table(tables / "metrics.parquet", schema.METRICS)
    assert agg(m, "gt_order", "n_sim_assemblies") == 2 and agg(m, "gt_order", "sim_pa") == 0.5
    assert agg(m, "gt_order", "n_failed_rollouts") == 5 - n_chosen


def test_missing_rollout_inside_the_subset_counts_failed(tables):
    from assemblybench.sim.config import subset_ids

    [chosen] = subset_ids(["A", "B"], 1, seed=0)
    [other] = sorted({"A", "B"} - {chosen})
    # rollouts of the assembly outside the subset only: the subset's assembly has none
    rollouts = _gt_order_rollouts(tables, [other], "other_roll.parquet")
    assert run_evaluate(args_for(tables, rollouts=rollouts, variant="full", setting="gt_order", config=_subset_config(1))) == 0
    m = schema.read_table(tables / "metrics.parquet", schema.METRICS)
    assert agg(m, "gt_order", "pa") == 1.0 and agg(m, "gt_order", "n_assemblies") == 2
    assert agg(m, "gt_order", "n_sim_assemblies") == 1
    assert agg(m, "gt_order", "sim_pa") == 0.0 and agg(m, "gt_order", "sim_sr") == 0.0
    assert agg(m, "gt_order", "n_failed_rollouts") == len(TRUE[chosen]) and agg(m, "gt_order", "fcd_q25") == np.inf
    assert set(m[m.metric == "acd"].assembly_id) == {chosen}
    failures = schema.read_table(failures_path(tables / "metrics.parquet"), schema.REJECTS)
    assert set(failures.assembly_id) == {chosen} and (failures.reason == "no rollout for this assembly").all()


def test_evaluate_gt_sim_scores_the_simulated_subset(tables):
    from assemblybench.sim.config import subset_ids

    [chosen] = subset_ids(["A", "B"], 1, seed=0)
    rows = []
    for step, (pid, _, _, traj) in enumerate(TRUE[chosen]):
        rows += pose_rows(chosen, step, pid, traj, variant="ground_truth", setting="gt_order", contact=False, blown_up=False)
    schema.write_table(pd.DataFrame(rows), tables / "gt_roll.parquet", schema.ROLLOUTS)
    args = argparse.Namespace(dataset=str(tables / "dataset"), rollouts=str(tables / "gt_roll.parquet"), out=str(tables / "gt.parquet"),
                              exceptions=str(tables / "gt_exc.parquet"), config=_subset_config(1), log=None)
    assert run_evaluate_gt_sim(args) == 0
    m = schema.read_table(tables / "gt.parquet", schema.METRICS)
    assert agg(m, "gt_order", "n_assemblies") == 1 and agg(m, "gt_order", "n_sim_assemblies") == 1
    assert agg(m, "gt_order", "sim_pa") == 1.0
    assert schema.read_table(tables / "gt_exc.parquet", schema.GT_SIM_EXCEPTIONS).empty
