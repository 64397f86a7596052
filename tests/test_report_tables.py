"""The result tables: the right number in the right cell, units applied once, "not run" for absent variants."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from assemblybench.report import paper_numbers as paper
from assemblybench.report import result_tables as rt
from assemblybench.report.results import bin_labels, display_value
from test_report_fixtures import full_metrics, metrics_frame

REPO = Path(__file__).resolve().parents[1]


def _cell(table, column, **where):
    sel = pd.Series(True, index=table.index)
    for k, v in where.items():
        sel &= table[k] == v
    assert sel.sum() == 1, f"expected one row for {where}, found {sel.sum()}"
    return table.loc[sel, column].item()


def test_display_units():
    assert display_value("scd", 0.00391) == pytest.approx(3.91)
    assert display_value("acd_q50", 0.03477) == pytest.approx(34.77)
    assert display_value("pa", 0.7121) == pytest.approx(71.21)
    assert display_value("sim_sr_by_n_steps_lo", 0.5) == pytest.approx(50.0)
    assert display_value("kd", 0.819) == pytest.approx(0.819)
    assert display_value("n_parts", 6) == 6


def test_main_table_cells_and_not_run():
    metrics = {
        ("assemblydyno", "standard"): metrics_frame("assemblydyno", "standard", {"kd": 0.8123, "scd": 0.00391, "pa": 0.7121, "sr": 0.3464,
                                                                                 "acd_q50": 0.0123, "sim_pa": 0.5}),
        ("assemblydyno", "gt_order"): metrics_frame("assemblydyno", "gt_order", {"scd": 0.005, "pa": 0.8}),
    }
    table = rt.main_table(metrics)
    std = dict(Setting=paper.SETTING_LABELS["standard"], Model="AssemblyDyno")
    assert _cell(table, "KD", **std) == "0.812 (0.819)"
    assert _cell(table, "SCD (1e-3)", **std) == "3.91 (3.91)"
    assert _cell(table, "PA (%)", **std) == "71.21 (71.21)"
    assert _cell(table, "SR (%)", **std) == "34.64 (34.64)"
    assert _cell(table, "ACD 50%", **std) == "12.30 (34.77)"
    assert _cell(table, "sim PA (%)", **std) == "50.00 (42.76)"
    # a metric the run did not produce (no rollouts for FCD)
    assert _cell(table, "FCD 50%", **std) == "n/a (15.97)"
    gt = dict(Setting=paper.SETTING_LABELS["gt_order"], Model="AssemblyDyno")
    assert _cell(table, "KD", **gt) == "-"
    assert _cell(table, "PA (%)", **gt) == "80.00 (79.69)"
    # variants that were not run keep their rows
    assert _cell(table, "PA (%)", Setting=paper.SETTING_LABELS["standard"], Model="ManualPA") == "not run (70.04)"
    assert _cell(table, "KD", Setting=paper.SETTING_LABELS["standard"], Model="w/o trajectory") == "not run (0.819)"
    # the sanity baselines have rows in both settings, no paper number, and were not run here
    assert _cell(table, "PA (%)", Setting=paper.SETTING_LABELS["gt_order"], Model=paper.label("mean_pose")) == "not run"
    assert len(table) == 12
    assert (table.Note == "").all() and rt.sanity_callout(table).startswith("The sanity baselines were not run")


def test_main_table_kd_plain_and_blown_up_quartiles():
    frame = metrics_frame("assemblydyno", "standard", {"kd": 0.724, "kd_plain": 0.5181, "acd_q50": float("inf"), "acd_q50_executed": 0.0123,
                                                       "fcd_q75": float("inf"), "fcd_q75_executed": 0.2})
    table = rt.main_table({("assemblydyno", "standard"): frame, ("assemblydyno", "gt_order"): frame.assign(setting="gt_order")})
    std = dict(Setting=paper.SETTING_LABELS["standard"], Model="AssemblyDyno")
    assert _cell(table, "KD", **std) == "0.724 (0.819)" and _cell(table, "KD plain", **std) == "0.518"
    # blow-ups as failures: the median falls among them; the executed-pose median beside it
    assert _cell(table, "ACD 50%", **std) == "inf (34.77)" and _cell(table, "ACD 50% executed", **std) == "12.30"
    assert _cell(table, "FCD 75%", **std) == "inf (110.30)" and _cell(table, "FCD 75% executed", **std) == "200.00"
    assert _cell(table, "KD plain", Setting=paper.SETTING_LABELS["gt_order"], Model="AssemblyDyno") == "-"
    assert list(table.columns[:4]) == ["Setting", "Model", "KD", "KD plain"]
    from assemblybench.report.tables import to_latex, to_markdown

    assert "| inf (34.77) |" in to_markdown(table) and "inf (34.77) &" in to_latex(table)


def _with_baselines(pa: dict) -> dict:
    """METRICS tables of both settings: {variant: static PA share}; variants absent from `pa` not run."""
    return {(v, s): metrics_frame(v, s, {"pa": p, "scd": 0.01}) for v, p in pa.items() for s in ("standard", "gt_order")}


def test_sanity_baselines_in_every_table_and_learned_rows_not_beating_them_marked():
    metrics = _with_baselines({"assemblydyno": 0.20, "wo_text": 0.106, "manualpa": 0.05, "origin_identity": 0.097, "mean_pose": 0.106,
                               "wo_lt": 0.3})
    main = rt.main_table(metrics)
    gt = paper.SETTING_LABELS["gt_order"]
    mark = rt.SANITY_MARK
    assert _cell(main, "PA (%)", Setting=gt, Model=paper.label("mean_pose")) == "10.60"
    assert _cell(main, "PA (%)", Setting=gt, Model=paper.label("origin_identity")) == "9.70"
    # above the better baseline (mean_pose, 10.60 %): unmarked; equal or below: marked with the reason
    assert _cell(main, "Note", Setting=gt, Model="AssemblyDyno") == ""
    assert _cell(main, "Note", Setting=gt, Model=f"w/o text {mark}") == f"{mark} does not beat the better sanity baseline (mean_pose PA 10.60 %)"
    assert _cell(main, "PA (%)", Setting=gt, Model=f"ManualPA {mark}") == "5.00 (77.40)"
    assert _cell(main, "Note", Setting=gt, Model="w/o trajectory") == ""  # not run: nothing to compare
    assert main.Model.isin([paper.label(b) for b in paper.SANITY_BASELINES]).sum() == 4  # baselines never marked
    callout = rt.sanity_callout(main)
    assert callout.count("w/o text") == 2 and callout.count("ManualPA") == 2 and "AssemblyDyno" not in callout
    assert "mean_pose PA 10.60 %" in callout
    # read back from CSV (as the page does): the same sentence
    import io

    back = pd.read_csv(io.StringIO(main.to_csv(index=False)), dtype=str, keep_default_na=False)
    assert rt.sanity_callout(back) == callout

    ab = rt.ablation_table(metrics)
    assert _cell(ab, "PA (%)", Model=paper.label("mean_pose")) == "10.60" and _cell(ab, "Group", Model=paper.label("origin_identity")) == "Sanity baseline"
    # every sensitivity row of the paper ("not run" here) unless the run's variants table is given:
    # then only its own rows (the default's main model takes lambda_P = lambda_SR = 1 and has
    # lambda_sr_20 and lambda_p_20 instead)
    assert set(paper.SENSITIVITY_VARIANTS) <= {v for v in paper.VARIANT_LABELS if paper.label(v) in set(ab.Model)}
    default_names = pd.read_csv(REPO / "config" / "variants_default.tsv", sep="\t").name.tolist()
    ab_default = rt.ablation_table(metrics, variants=default_names)
    sensitivity = ab_default[ab_default.Group == "Sensitivity"].Model.tolist()
    assert sensitivity == [paper.label(v) for v in ("lambda_r_1", "lambda_r_10", "lambda_sr_10", "lambda_sr_20", "lambda_p_20")]
    assert _cell(ab_default, "PA (%)", Model=paper.label("lambda_sr_20")) == "not run (79.69)"
    assert _cell(ab_default, "PA (%)", Model=paper.label("lambda_p_20")) == "not run (79.69)"
    masked = rt.masked_table(metrics)
    assert _cell(masked, "PA (%)", Variant="origin_identity") == "9.70" and _cell(masked, "Masked", Variant="mean_pose") == "-"
    cat = rt.category_table(metrics)
    assert f"sim PA (%) {paper.label('mean_pose')}" in cat.columns
    assert _cell(cat, f"mACD (1e-3) {paper.label('origin_identity')}", Setting=gt, Category="All") == "n/a"


def test_one_baseline_run_is_enough_and_every_model_beating_it_is_said():
    metrics = _with_baselines({"assemblydyno": 0.5, "manualpa": 0.4, "wo_text": 0.45, "wo_trajectory": 0.41, "origin_identity": 0.1})
    main = rt.main_table(metrics)
    assert (main.Note == "").all()
    assert _cell(main, "PA (%)", Setting=paper.SETTING_LABELS["standard"], Model=paper.label("mean_pose")) == "not run"
    assert rt.sanity_callout(main) == "Every learned model that was run beats the better sanity baseline on static PA."
    assert rt.better_sanity_baseline(metrics, "gt_order") == ("origin_identity", 0.1)
    assert rt.better_sanity_baseline({}, "gt_order") is None


def test_main_table_ignores_non_aggregate_rows():
    # a per-category PA of 0.1 and a per-bin PA of 0.2 must not be read as the aggregate 0.9
    frame = metrics_frame("manualpa", "gt_order", {"pa": 0.9}, categories={"rotational": {"pa": 0.1}}, bins={2: {"pa": 0.2}})
    table = rt.main_table({("manualpa", "gt_order"): frame})
    assert _cell(table, "PA (%)", Setting=paper.SETTING_LABELS["gt_order"], Model="ManualPA") == "90.00 (77.40)"


def test_category_table():
    ours = metrics_frame("assemblydyno", "gt_order", {"acd_q50": 0.00997, "fcd_q50": 0.004, "sim_pa": 0.7},
                         categories={"rotational": {"macd": 0.0145, "mfcd": 0.0072, "sim_pa": 0.597, "pa": 0.9}})
    table = rt.category_table({("assemblydyno", "gt_order"): ours})
    rot = dict(Setting=paper.SETTING_LABELS["gt_order"], Category="Rotational")
    assert _cell(table, "mACD (1e-3) AssemblyDyno", **rot) == "14.50 (14.49)"
    assert _cell(table, "mFCD (1e-3) AssemblyDyno", **rot) == "7.20 (7.21)"
    assert _cell(table, "sim PA (%) AssemblyDyno", **rot) == "59.70 (59.70)"
    assert _cell(table, "sim PA (%) ManualPA", **rot) == "not run (6.50)"
    every = dict(Setting=paper.SETTING_LABELS["gt_order"], Category="All")
    assert _cell(table, "mACD (1e-3) AssemblyDyno", **every) == "9.97 (9.97)"
    assert _cell(table, "sim PA (%) AssemblyDyno", **every) == "70.00 (70.10)"
    # a category with no parts in our split
    assert _cell(table, "mACD (1e-3) AssemblyDyno", Setting=paper.SETTING_LABELS["gt_order"], Category="Insertion") == "n/a (100.24)"
    assert len(table) == 12


def test_ablation_and_masked_tables():
    metrics = {("wo_lt", "gt_order"): metrics_frame("wo_lt", "gt_order", {"scd": 0.0042, "pa": 0.6843, "fcd_q50": 0.00692, "sim_sr": 0.25}),
               ("manualpa_masked", "gt_order"): metrics_frame("manualpa_masked", "gt_order", {"scd": 0.00602, "pa": 0.609, "sr": 0.09286}),
               ("manualpa_masked", "standard"): metrics_frame("manualpa_masked", "standard", {"scd": 1.0, "pa": 1.0, "sr": 1.0})}
    ab = rt.ablation_table(metrics)
    assert _cell(ab, "SCD (1e-3)", Model="w/o L_T") == "4.20 (4.19)"
    assert _cell(ab, "mFCD (1e-3)", Model="w/o L_T") == "6.92 (6.92)"
    assert _cell(ab, "sim SR (%)", Model="w/o L_T") == "25.00 (25.00)"
    assert _cell(ab, "PA (%)", Model="lambda_R = 10") == "not run (79.49)"
    assert list(ab.Group.unique()) == ["Loss ablation", "Sensitivity", "Sanity baseline"] and len(ab) == 13
    masked = rt.masked_table(metrics)
    assert _cell(masked, "SR (%)", Variant="manualpa_masked") == "9.29 (9.29)"
    assert _cell(masked, "SCD (1e-3)", Variant="manualpa_masked") == "6.02 (6.02)"  # the GT-order row, not the standard one
    assert _cell(masked, "PA (%)", Variant="assemblydyno") == "not run (77.08)"
    assert list(masked.Masked) == ["no", "yes", "no", "yes", "-", "-"]


def test_classical_table():
    planning = pd.DataFrame({"algorithm": ["RRT", "rrt", "rrt-connect", "our planner"], "time_limit_s": [1, 3, 1, 1],
                             "success_rate": [0.029, 0.05, 0.5, 0.75]})
    table = rt.classical_table(planning)
    assert _cell(table, "1 s", Algorithm="RRT") == "2.9 (2.9)"
    assert _cell(table, "3 s", Algorithm="RRT") == "5.0"  # the paper has no 3 s column
    assert _cell(table, "2 s", Algorithm="RRT") == "n/a (3.6)"  # run, but not with this limit
    assert _cell(table, "1 s", Algorithm="RRT-Connect") == "50.0 (2.9)"
    assert _cell(table, "1 s", Algorithm="Assemble Them All") == "not run (4.6)"
    assert _cell(table, "1 s", Algorithm="our planner") == "75.0"
    assert rt.classical_table(None).iloc[0, 1] == "not run (2.9)"
    with pytest.raises(ValueError, match="share"):
        rt.classical_table(planning.assign(success_rate=[2.9, 5, 50, 75]), "planning.parquet")


def test_simulator_table():
    gt = metrics_frame("ground_truth", "gt_order", {"sim_pa": 0.975, "sim_sr": 0.5, "fcd_q50": 0.0012, "n_parts": 40})
    exc = pd.DataFrame({"assembly_id": ["a", "b"], "step": [1, 2], "part_id": ["x", "y"], "category": ["insertion"] * 2,
                        "acd": [0.1, 0.2], "fcd": [0.02, 0.03], "reason": ["final chamfer 0.02 > 0.01", "final chamfer 0.03 > 0.01"]})
    friction = pd.DataFrame({"metric": ["stuck_share", "n_steps"], "value": [0.125, 16]})
    post = pd.DataFrame({"metric": ["pa_before", "pa_after"], "value": [0.8, 0.7053]})
    table = rt.simulator_table(gt, exc, friction, post)
    by = table.set_index("Statistic")
    assert by.loc["simulated PA (%)", "Ours"] == "97.50"
    assert by.loc["median FCD (1e-3)", "Ours"] == "1.20"
    assert by.loc["true parts failing in simulation", "Ours"] == "2"
    assert by.loc["  b step 2 (insertion)", "Ours"] == "final chamfer 0.03 > 0.01"  # few: each named
    many = pd.concat([exc] * 6, ignore_index=True)
    grouped = rt.simulator_table(gt, many, friction, post).set_index("Statistic")
    assert grouped.loc["  failing: final chamfer # > #", "Ours"] == "12"
    assert by.loc["stuck_share (%)", "Ours"] == "12.50"
    assert by.loc["n_steps", "Ours"] == "16.00"
    assert by.loc["pa_after (%)", "Ours"] == "70.53" and by.loc["pa_after (%)", "Paper"] == "70.53"
    absent = rt.simulator_table(None, None, None, None)
    assert (absent.Ours == "not run").sum() == 4


def test_simulator_settings_table():
    table = rt.simulator_settings_table({"gravity": 0.0, "substeps": 60, "mu": 0.0, "solver": "xpbd"}).set_index("Parameter")
    assert table.loc["substeps", "Ours"] == "60" and table.loc["substeps", "Paper"] == "60"
    assert table.loc["ke", "Ours"] == "n/a" and table.loc["ke", "Paper"] == "100000"
    assert table.loc["solver", "Ours"] == "xpbd"


def test_bin_labels():
    assert bin_labels([2, 3, 4, 6, 10]) == ["2", "3", "4-5", "6-9", ">=10"]


def test_full_fixture_through_every_table():
    metrics = {(v, s): full_metrics(v, s, b) for v, b in (("assemblydyno", 1.0), ("manualpa", -5.0)) for s in ("standard", "gt_order")}
    main = rt.main_table(metrics)
    assert _cell(main, "PA (%)", Setting=paper.SETTING_LABELS["standard"], Model="ManualPA") == "65.00 (70.04)"
    cat = rt.category_table(metrics)
    assert _cell(cat, "mACD (1e-3) ManualPA", Setting=paper.SETTING_LABELS["standard"], Category="Insertion") == "30.00 (250.08)"


def test_start_table_shows_shares_counts_and_gaps_with_the_replayed_truth_first():
    start = {"n_checked_starts": 296, "start_intersects": 0.7, "n_sim_checked_starts": 32, "sim_start_intersects": 0.6875,
             "sim_failed_intersecting_start": 0.90909, "sim_failed_clear_start": 0.1, "start_gap_q25": 0.0,
             "start_gap_q50": 0.0, "start_gap_q75": 0.0328, "approach_reach_q50": 0.4651, "approach_cos_q50": 0.9083,
             "start_intersects_approach": 0.3125, "start_intersects_pose": 0.25}
    metrics = {("assemblydyno", "gt_order"): metrics_frame("assemblydyno", "gt_order", start),
               ("manualpa", "gt_order"): metrics_frame("manualpa", "gt_order", {"pa": 0.4})}  # evaluated, no rollouts
    gt_sim = metrics_frame("ground_truth", "gt_order", {"n_checked_starts": 30, "start_intersects": 0.0,
                                                        "n_sim_checked_starts": 30, "sim_start_intersects": 0.0,
                                                        "sim_failed_clear_start": 0.0, "start_gap_q50": 0.0377})
    table = rt.start_table(metrics, gt_sim)
    gt = dict(Setting=paper.SETTING_LABELS["gt_order"])
    assert table.Model.iloc[0] == rt.GROUND_TRUTH_LABEL
    assert _cell(table, "Start inside placed parts (%)", Model=rt.GROUND_TRUTH_LABEL, **gt) == "0.0"
    assert _cell(table, "Failed, start inside (%)", Model=rt.GROUND_TRUTH_LABEL, **gt) == "n/a"  # none to fail
    assert _cell(table, "Start gap 50% (% size)", Model=rt.GROUND_TRUTH_LABEL, **gt) == "3.8"
    assert _cell(table, "Steps", Model="AssemblyDyno", **gt) == "296"
    assert _cell(table, "Start inside placed parts (%)", Model="AssemblyDyno", **gt) == "70.0"
    assert _cell(table, "Start inside, predicted approach from the true pose (%)", Model="AssemblyDyno", **gt) == "31.2"
    assert _cell(table, "Start inside, true approach from the predicted pose (%)", Model="AssemblyDyno", **gt) == "25.0"
    assert _cell(table, "Start inside, true approach from the predicted pose (%)", Model=rt.GROUND_TRUTH_LABEL, **gt) == "n/a"
    assert _cell(table, "Simulated steps", Model="AssemblyDyno", **gt) == "32"
    assert _cell(table, "Simulated: start inside (%)", Model="AssemblyDyno", **gt) == "68.8"
    assert _cell(table, "Failed, start inside (%)", Model="AssemblyDyno", **gt) == "90.9"
    assert _cell(table, "Failed, start clear (%)", Model="AssemblyDyno", **gt) == "10.0"
    assert _cell(table, "Start gap 75% (% size)", Model="AssemblyDyno", **gt) == "3.3"
    assert _cell(table, "Approach reach 50% (% of true)", Model="AssemblyDyno", **gt) == "46.5"
    assert _cell(table, "Approach cosine 50%", Model="AssemblyDyno", **gt) == "0.91"
    assert _cell(table, "Start inside placed parts (%)", Model="ManualPA", **gt) == "n/a"
    assert _cell(table, "Simulated steps", Model="ManualPA", Setting=paper.SETTING_LABELS["standard"]) == "not run"
    # the truth once, then every main variant and sanity baseline in both settings
    assert len(table) == 1 + 2 * (len(paper.MAIN_VARIANTS) + len(paper.SANITY_BASELINES))
    assert rt.start_table(metrics, None).iloc[0]["Simulated steps"] == "not run"
