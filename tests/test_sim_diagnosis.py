"""The validation split's diagnosis table: parts stopped by contact and their distance to the
commanded pose, the assembled counts and the paired comparisons, on tables built by hand."""

import numpy as np
import pandas as pd
import pytest

from assemblybench.experiments.sim_diagnosis import Case, comparison_rows, diagnosis_rows, final_offsets, split_case
from assemblybench.io import schema
from assemblybench.stages import sim_diagnosis as stage


def metrics(variant, parts, assemblies, overall):
    """A METRICS table: per-part rows {(assembly, part): {metric: value}}, per-assembly rows
    {assembly: {metric: value}} and aggregate rows {metric: value}."""
    rows = []
    for (aid, pid), values in parts.items():
        rows += [{"metric": m, "value": v, "assembly_id": aid, "part_id": pid} for m, v in values.items()]
    for aid, values in assemblies.items():
        rows += [{"metric": m, "value": v, "assembly_id": aid} for m, v in values.items()]
    rows += [{"metric": m, "value": v} for m, v in overall.items()]
    frame = pd.DataFrame(rows, columns=schema.METRICS.names)
    frame["variant"], frame["setting"] = variant, "gt_order"
    return frame


def poses(finals: dict, table_schema) -> pd.DataFrame:
    """Two poses per part, the last at `finals[(assembly, part)]` (a translation)."""
    rows = []
    for step, ((aid, pid), t) in enumerate(finals.items()):
        for k, z in enumerate((2.0, 0.0)):
            rows.append({"variant": "m", "setting": "gt_order", "assembly_id": aid, "step": step, "k": k, "part_id": pid,
                         "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0, "tx": t[0], "ty": t[1], "tz": t[2] + z,
                         "contact": False, "blown_up": False})
    return pd.DataFrame(rows)[table_schema.names]


COMMANDED = {("a", "p1"): (0, 0, 0), ("a", "p2"): (0, 0, 1.0), ("a", "p3"): (1.0, 0, 0), ("b", "p1"): (0, 0, 0)}
# p2 stops 0.4 short of its commanded pose; p3 blew up far away
EXECUTED = {**COMMANDED, ("a", "p2"): (0, 0, 1.4), ("a", "p3"): (9.0, 0, 0)}
SCALES = pd.Series({"a": 0.5, "b": 1.0})


def reference_case(moves=None) -> Case:
    parts = {("a", "p1"): {"part_correct": 1, "sim_part_correct": 1, "sim_failed": 0},
             ("a", "p2"): {"part_correct": 1, "sim_part_correct": 0, "sim_failed": 0},
             ("a", "p3"): {"part_correct": 1, "sim_part_correct": 0, "sim_failed": 1},
             ("b", "p1"): {"part_correct": 0, "sim_part_correct": 1, "sim_failed": 0}}
    per_assembly = {"a": {"pa": 1.0, "sim_pa": 1.0, "sim_sr": 1.0}, "b": {"pa": 0.0, "sim_pa": 0.5, "sim_sr": 0.0}}
    overall = {"pa": 0.75, "sim_pa": 0.5, "sim_sr": 0.5, "n_parts": 4, "sim_start_intersects": 0.25}
    return Case(metrics("ref", parts, per_assembly, overall), poses(EXECUTED, schema.ROLLOUTS),
                poses(COMMANDED, schema.PREDICTIONS), moves)


def other_case() -> Case:
    parts = {key: {"part_correct": 0, "sim_part_correct": 0, "sim_failed": 0} for key in COMMANDED}
    per_assembly = {"a": {"pa": 0.0, "sim_pa": 0.5, "sim_sr": 0.0}, "b": {"pa": 0.0, "sim_pa": 0.5, "sim_sr": 0.0}}
    overall = {"pa": 0.0, "sim_pa": 0.5, "sim_sr": 0.0, "n_parts": 4, "sim_start_intersects": 0.5}
    return Case(metrics("other", parts, per_assembly, overall), poses(COMMANDED, schema.ROLLOUTS),
                poses(COMMANDED, schema.PREDICTIONS))


def test_a_part_correct_statically_that_stops_short_in_simulation_is_counted_with_its_distance():
    moves = pd.DataFrame({"moved_by": [0.0, 0.1, 0.3], "cleared": [True] * 3})
    rows = diagnosis_rows({"ref/backed_out": reference_case(moves), "other/as_predicted": other_case()}, SCALES)
    ref = rows.iloc[0]
    assert (ref.source, ref.starts, ref.final_poses) == ("ref", "backed_out", "predicted")
    # p2 only: p3 blew up, p1 reached its pose, b's p1 was wrong statically
    assert ref.n_static_correct == 3 and ref.n_stopped == 1
    assert ref.stopped_distance_q50 == pytest.approx(0.4 * 0.5)  # 0.4 short, in a 2-unit assembly
    assert (ref.n_sim_assembled, ref.n_assemblies) == (1, 2)
    assert (ref.n_starts_moved, ref.n_starts_checked, ref.moved_by_q50) == (2, 3, pytest.approx(0.2))
    other = rows.iloc[1]
    assert other.n_stopped == 0 and np.isnan(other.stopped_distance_q50) and other.n_starts_moved == 0


def test_the_reference_is_paired_with_sources_of_the_same_final_poses_and_starts():
    cases = {"ref/as_predicted": reference_case(), "other/as_predicted": other_case(),
             "other/backed_out": other_case(),  # no reference with backed-out starts: not compared
             "oracle_predicted/as_predicted": reference_case(), "oracle_heuristic/as_predicted": other_case()}
    pairs = comparison_rows(cases, "ref", n_resamples=200)
    assert list(zip(pairs.reference, pairs.other)) == [("ref", "other"), ("oracle_predicted", "oracle_heuristic")]
    first = pairs.iloc[0]
    assert first.sim_pa_diff == pytest.approx(0.25)  # (1.0 - 0.5 + 0.5 - 0.5) / 2
    assert (first.sim_sr_only_reference, first.sim_sr_only_other, first.n_sim_pairs) == (1, 0, 2)
    assert first.sim_sr_sign_p == pytest.approx(1.0)  # one discordant assembly cannot tell
    assert pairs.iloc[1].final_poses == "true"


def test_bad_case_names_and_missing_files_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="SOURCE/STARTS"):
        split_case("assemblydyno")
    with pytest.raises(ValueError, match="STARTS one of"):
        split_case("assemblydyno/pushed")
    args = stage_args(tmp_path, moves=None)
    with pytest.raises(ValueError, match="no --moves given"):
        stage.run(args)


def stage_args(tmp_path, moves):
    from types import SimpleNamespace
    case = "ref/backed_out"
    return SimpleNamespace(log=None, config='{"seed": 0}', metrics=[f"{case}={tmp_path}/m.parquet"],
                           rollouts=[f"{case}={tmp_path}/r.parquet"], predictions=[f"{case}={tmp_path}/p.parquet"],
                           moves=moves, dataset=str(tmp_path), reference="ref", out_md=str(tmp_path / "t.md"),
                           out_csv=str(tmp_path / "t.csv"), out_paired_csv=str(tmp_path / "p.csv"),
                           figure=str(tmp_path / "f"), precision_figure=None)


def test_identical_parts_may_trade_places_in_the_offset_from_the_truth():
    true = poses({("a", "p1"): (0, 0, 0), ("a", "p2"): (0, 0.004, 0), ("a", "p3"): (0.01, 0, 0)}, schema.PREDICTIONS)
    parts = pd.DataFrame({"assembly_id": "a", "part_id": ["p1", "p2", "p3"], "group_id": [0, 0, 1]})
    # p1 lands on p2's place (identical: no offset), p2 1 mm beside p1's, p3 3 mm from its own
    commanded = poses({("a", "p1"): (0, 0.004, 0), ("a", "p2"): (0.001, 0, 0), ("a", "p3"): (0.01, 0.003, 0)},
                      schema.PREDICTIONS)
    offsets = final_offsets(commanded, true, parts)
    assert offsets.to_dict() == pytest.approx({("a", "p1"): 0.0, ("a", "p2"): 0.001, ("a", "p3"): 0.003})


def test_the_table_and_figure_show_each_case(tmp_path):
    from assemblybench.experiments.sim_diagnosis import diagnosis_figure, diagnosis_markdown
    cases = {"ref/as_predicted": reference_case(), "other/as_predicted": other_case()}
    # the three statically correct parts of `ref` 0.5, 2 and 4 mm from the truth
    offsets = {"ref/as_predicted": pd.Series({("a", "p1"): 0.0005, ("a", "p2"): 0.002, ("a", "p3"): 0.004, ("b", "p1"): 0.0})}
    rows = diagnosis_rows(cases, SCALES, offsets)
    text = diagnosis_markdown(rows, comparison_rows(cases, "ref", n_resamples=200), {"ref": "Ref", "other": "Other"}, 0.95)
    ref_line = next(line for line in text.splitlines() if line.startswith("| predicted | Ref |"))
    # offset median 2 mm = 0.1 % of assembly a (scale 0.5: 2 m); one of three within 1 mm
    assert "| 75.0 | 50.0 | 1 of 2 | 25.0 | - | 1 of 3 | 2.0 / 0.1 | 33.3 | 20.0 / 20.0 / 20.0 |" in ref_line
    assert "| - | n/a |" in next(line for line in text.splitlines() if line.startswith("| predicted | Other |"))
    assert "| Ref - Other | +25.0 [" in text and "| 1 against 0 | 1.00 |" in text
    written = diagnosis_figure(rows, {"ref": "Ref"}, tmp_path / "diagnosis")
    assert [p.suffix for p in written] == [".png", ".pdf"] and all(p.stat().st_size > 0 for p in written)


def test_displaced_true_poses_are_named_by_their_offset_and_compared_with_the_undisplaced(tmp_path):
    from assemblybench.experiments.sim_diagnosis import (
        diagnosis_markdown,
        final_poses_of,
        offset_source,
        precision_figure,
        source_offset,
    )
    assert offset_source(0.003) == "oracle_offset_0.003" and source_offset("oracle_offset_0.003") == 0.003
    assert source_offset("oracle_predicted") == 0.0 and np.isnan(source_offset("ref"))
    assert [final_poses_of(s) for s in ("ref", "oracle_heuristic", "oracle_offset_0.01")] == [
        "predicted", "true", "true, displaced"]
    with pytest.raises(ValueError, match="oracle_offset_<share"):
        source_offset("oracle_offset_wide")
    # the undisplaced oracle assembles both assemblies, displaced by 1 % only b
    cases = {"ref/as_predicted": reference_case(), "oracle_predicted/as_predicted": reference_case(),
             "oracle_offset_0.01/as_predicted": other_case(), "oracle_heuristic_offset_0.01/as_predicted": other_case()}
    rows = diagnosis_rows(cases, SCALES)
    assert rows.set_index("source").offset.to_dict() == pytest.approx(
        {"ref": np.nan, "oracle_predicted": 0.0, "oracle_offset_0.01": 0.01, "oracle_heuristic_offset_0.01": 0.01},
        nan_ok=True)
    assert offset_source(0.01, "heuristic") == "oracle_heuristic_offset_0.01"
    pairs = comparison_rows(cases, "ref", n_resamples=200)
    # the reference's motion on the displaced poses is paired with it on the true poses, not with the
    # model's own poses; the heuristic's path on the displaced poses with the reference's motion on them
    assert pairs[["reference", "other"]].values.tolist() == [["oracle_predicted", "oracle_offset_0.01"],
                                                             ["oracle_offset_0.01", "oracle_heuristic_offset_0.01"]]
    text = diagnosis_markdown(rows, pairs, {"ref": "Ref", "reference": "Ref"}, 0.95)
    assert "| true + 1 % of size | Ref | as predicted |" in text
    assert "| true + 1 % of size | as predicted | Ref: true - displaced poses | +25.0 [" in text
    assert "| true + 1 % of size | heuristic | as predicted |" in text
    assert "| true + 1 % of size | as predicted | Ref - heuristic | +0.0 [" in text
    written = precision_figure(rows, {"ref": "Ref"}, tmp_path / "precision")
    assert [p.suffix for p in written] == [".png", ".pdf"] and all(p.stat().st_size > 0 for p in written)
    with pytest.raises(ValueError, match="no oracle_predicted"):
        precision_figure(rows[rows.source == "ref"], {}, tmp_path / "none")
