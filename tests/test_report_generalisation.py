"""Fit vs generalisation and data-scaling tables from hand-made METRICS tables."""

import math

import numpy as np
import pandas as pd
import pytest

from assemblybench.report.generalisation import (
    final_position_error,
    fit_markdown,
    fit_table,
    scaling_caption,
    scaling_display,
    scaling_figure,
    scaling_table,
    split_markdown,
    split_table,
    summarise,
)


def metrics(variant, pa_per_assembly, sr=0.0, scd=0.02, setting="gt_order"):
    """A METRICS-shaped frame: aggregate pa/sr/scd rows and per-assembly pa rows."""
    rows = [dict(variant=variant, setting=setting, metric=m, value=v, assembly_id=None, part_id=None, step=None, k=None,
                 category=None) for m, v in (("pa", float(np.mean(pa_per_assembly))), ("sr", sr), ("scd", scd))]
    rows += [dict(variant=variant, setting=setting, metric="pa", value=float(v), assembly_id=f"a{i}", part_id=None,
                  step=None, k=None, category=None) for i, v in enumerate(pa_per_assembly)]
    return pd.DataFrame(rows)


def test_summary_reads_aggregates_and_bootstraps_assemblies():
    s = summarise(metrics("m", [0.0, 0.5, 1.0, 0.5]), n_resamples=200)
    assert s["pa"] == pytest.approx(0.5) and s["scd"] == 0.02 and s["n_assemblies"] == 4
    assert 0.0 <= s["pa_lo"] <= 0.5 <= s["pa_hi"] <= 1.0
    assert math.isnan(s["start_intersects"])  # not measured
    measured = pd.concat([metrics("m", [1.0]), metrics("m", [1.0]).iloc[:1].assign(metric="start_intersects", value=0.25)])
    assert summarise(measured, n_resamples=20)["start_intersects"] == 0.25
    assert math.isnan(summarise(measured, n_resamples=20)["approach_reach"])
    reach = pd.concat([measured, metrics("m", [1.0]).iloc[:1].assign(metric="approach_reach_q50", value=0.7)])
    assert summarise(reach, n_resamples=20)["approach_reach"] == 0.7
    with pytest.raises(ValueError, match="standard"):
        summarise(metrics("m", [1.0]), setting="standard")


def test_fit_table_puts_train_beside_test():
    table = fit_table({"m": metrics("m", [1.0, 1.0]), "b": metrics("b", [0.2, 0.2])},
                      {"m": metrics("m", [0.5, 0.0]), "b": metrics("b", [0.2, 0.2])}, n_resamples=50)
    got = table.set_index(["variant", "split"]).pa
    assert got[("m", "train")] == 1.0 and got[("m", "test")] == 0.25 and got[("b", "test")] == pytest.approx(0.2)
    text = fit_markdown(table)
    assert "| m | 100.0 [100.0, 100.0] | 25.0 [" in text and text.count("\n") == 4
    assert "starts inside" not in text  # not measured: no columns for it
    table.loc[table.split == "train", "start_intersects"] = 0.5
    text = fit_markdown(table)
    assert text.splitlines()[0].endswith("| train starts inside placed parts (%) | test starts inside placed parts (%) |")
    assert text.splitlines()[1] == "|---" * 9 + "|"
    assert text.splitlines()[2].endswith("| 50.0 | - |")
    # the approach measures get their own column pairs, in a fixed order, once measured
    table["approach_reach"] = [0.74, 0.73, 0.5, 0.4]
    lines = fit_markdown(table).splitlines()
    assert lines[0].endswith("| test starts inside placed parts (%) | train approach reach 50% (% of true) | "
                             "test approach reach 50% (% of true) |")
    assert lines[1] == "|---" * 11 + "|" and lines[2].endswith("| 50.0 | - | 74.0 | 73.0 |")
    # and the final position error last, from the last frame's rows of each split's metrics
    errors = {split: pd.concat([metrics("m", [1.0]), frame_errors("m", {0: (0.5, 0.5, 0.5), 5: (0.01, e, 0.2)})])
              for split, e in (("train", 0.056), ("test", 0.102))}
    table = fit_table({"m": errors["train"]}, {"m": errors["test"]}, n_resamples=20)
    lines = fit_markdown(table).splitlines()
    assert lines[0].endswith("| train final position error 50% (% of size) | test final position error 50% (% of size) |")
    assert lines[2].endswith("| 5.6 | 10.2 |") and table.final_error_q25.tolist() == [0.01, 0.01]


def test_split_table_has_one_row_per_variant():
    measured = pd.concat([metrics("m", [1.0, 0.5]), metrics("m", [1.0]).iloc[:1].assign(metric="start_intersects", value=0.3)])
    table = split_table({"m": measured, "b": metrics("b", [0.0, 0.2])}, n_resamples=50)
    assert table.variant.tolist() == ["m", "b"] and table.pa.tolist() == pytest.approx([0.75, 0.1])
    lines = split_markdown(table).splitlines()
    assert lines[0] == "| Model | PA (%) [95% CI] | SR (%) | SCD (1e-3) | starts inside placed parts (%) |"
    assert lines[1] == "|---" * 5 + "|"
    assert lines[2].startswith("| m | 75.0 [") and lines[2].endswith("| 0.0 | 20.00 | 30.0 |")
    assert lines[3].endswith("| 20.00 | - |")  # not measured for b


def test_scaling_table_and_figure(tmp_path):
    runs = [(60, "m", metrics("m", [0.5, 0.5])), (15, "m", metrics("m", [0.1, 0.1])), (30, "m", metrics("m", [0.3, 0.3]))]
    table = scaling_table(runs, n_resamples=50)
    assert list(table.n_train) == [15, 30, 60] and list(table.columns[:6]) == ["n_train", "variant", "setting", "pa", "sr", "scd"]
    assert table.pa.tolist() == pytest.approx([0.1, 0.3, 0.5])
    files = scaling_figure(table, {"mean_pose": 0.2}, tmp_path / "figures" / "data_scaling")
    assert all(f.stat().st_size > 1000 for f in files) and not math.isnan(table.pa_lo.iloc[0])
    # the interval's level goes with the table into its caption and column
    assert "PA 95 % CI" in scaling_display(table) and "a 95 % percentile bootstrap" in scaling_caption(table)
    ninety = scaling_table(runs, n_resamples=50, level=0.9)
    assert "PA 90 % CI" in scaling_display(ninety) and "a 90 % percentile bootstrap" in scaling_caption(ninety)
    assert "PA 95 % CI" in scaling_display(table.drop(columns="ci_level"))  # a table of before the column
    # with the start share measured: a third panel, so a wider figure
    import matplotlib.image

    table["start_intersects"] = [0.6, 0.55, 0.5]
    wide = scaling_figure(table, {"mean_pose": 0.2}, tmp_path / "figures" / "data_scaling_starts")[0]
    assert matplotlib.image.imread(wide).shape[1] > matplotlib.image.imread(files[0]).shape[1]
    # with the final position error measured: a fourth panel
    table["final_error_q50"] = [0.2, 0.15, 0.1]
    for q in (25, 75):
        table[f"final_error_q{q}"] = table.final_error_q50 * q / 50
    wider = scaling_figure(table, {"mean_pose": 0.2}, tmp_path / "figures" / "data_scaling_error")[0]
    assert matplotlib.image.imread(wider).shape[1] > matplotlib.image.imread(wide).shape[1]


def frame_errors(variant, quartiles_by_k):
    """The per-frame rows of the predicted translation error: {k: (q25, q50, q75)}."""
    return pd.DataFrame([dict(variant=variant, setting="gt_order", metric=f"trans_err_pred_q{q}", value=v, assembly_id=None,
                              part_id=None, step=None, k=k, category=None)
                         for k, values in quartiles_by_k.items() for q, v in zip((25, 50, 75), values)])


def test_final_position_error_is_the_last_frames_quartiles():
    m = pd.concat([metrics("m", [0.5]), frame_errors("m", {0: (0.3, 0.4, 0.5), 1: (0.02, 0.05, 0.09)})])
    assert final_position_error(m) == {"final_error_q25": 0.02, "final_error_q50": 0.05, "final_error_q75": 0.09}
    assert all(math.isnan(v) for v in final_position_error(metrics("m", [0.5])).values())  # not written
    assert all(math.isnan(v) for v in final_position_error(m, setting="standard").values())
    table = scaling_table([(30, "m", m), (15, "m", metrics("m", [0.1]))], n_resamples=20)
    assert table.final_error_q50.iloc[1] == 0.05 and math.isnan(table.final_error_q50.iloc[0])


def test_pa_threshold_passes_a_translation_of_seven_percent():
    """The docstring's bound: CD(x, x + d) <= 2 d^2, so PA's 0.01 passes any pure translation up to 7.1 % of the size."""
    from assemblybench.metrics.chamfer import chamfer_distance

    points = np.random.default_rng(0).uniform(-0.1, 0.1, (256, 3))
    for d in (0.01, 0.03, 0.07):
        cd = chamfer_distance(points, points + [d, 0, 0])
        assert cd <= 2 * d * d + 1e-12
    assert chamfer_distance(points, points + [0.0707, 0, 0]) <= 0.01
