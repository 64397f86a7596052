"""The targets table from hand-made METRICS tables: each claim met or not, and resolved or not, worked out by hand."""

import numpy as np
import pandas as pd

from assemblybench.report.targets import COLUMNS, targets_table


def metrics(variant, pa, sim_sr=None):
    """Aggregate pa (the mean of the per-assembly values) and per-assembly pa rows; sim_sr [0/1 per
    assembly] adds per-assembly simulated successes of the first len(sim_sr) assemblies."""
    rows = [dict(variant=variant, setting="gt_order", metric="pa", value=float(np.mean(pa)), assembly_id=None,
                 part_id=None, step=None, k=None, category=None)]
    rows += [dict(variant=variant, setting="gt_order", metric="pa", value=float(v), assembly_id=f"a{i}", part_id=None,
                  step=None, k=None, category=None) for i, v in enumerate(pa)]
    for i, v in enumerate(sim_sr or []):
        rows += [dict(variant=variant, setting="gt_order", metric=m, value=float(v), assembly_id=f"a{i}", part_id=None,
                      step=None, k=None, category=None) for m in ("sim_pa", "sim_sr")]
    return pd.DataFrame(rows)


def tables(**variants):
    return {(name, "gt_order"): frame for name, frame in variants.items()}


def by_target(table):
    assert list(table.columns) == COLUMNS
    return table.set_index("Target")


def test_a_clear_win_on_every_target():
    # AssemblyDyno PA 0.8 on all ten assemblies, the baselines 0.1 and 0.2, w/o text 0.5;
    # in simulation AssemblyDyno assembles 7 of 8, the heuristic-trajectory rows none
    ten = [0.8] * 10
    t = by_target(targets_table(tables(
        assemblydyno=metrics("assemblydyno", ten, [1] * 7 + [0]),
        wo_text=metrics("wo_text", [0.5] * 10),
        wo_trajectory=metrics("wo_trajectory", [0.6] * 10, [0] * 8),
        manualpa=metrics("manualpa", [0.6] * 10, [0] * 8),
        origin_identity=metrics("origin_identity", [0.1] * 10),
        mean_pose=metrics("mean_pose", [0.2] * 10)), n_resamples=200))
    assert t.loc["AssemblyDyno static PA at least 40 %", "Measured"] == "80.0 % [80.0, 80.0]"
    ratio = t.loc["AssemblyDyno static PA at least 3x the better sanity baseline"]
    assert ratio.Measured == "80.0 % = 4.0x Sanity: mean pose (20.0 %)"
    assert "+30.0 points [+30.0, +30.0] over 10 assemblies" in t.loc["w/o text static PA below AssemblyDyno", "Measured"]
    sim = t.loc["AssemblyDyno sim SR above w/o trajectory", "Measured"]
    # 7 discordant assemblies, all one way: p = 2 / 2^7
    assert sim == ("7 of 8 assemblies against 0 of 8; assembled by AssemblyDyno only 7, by w/o trajectory only 0, "
                   "sign test p = 0.02")
    assert (t.Met == "yes").all() and (t["Resolved at 95 %"] == "yes").all()
    assert t.loc["AssemblyDyno static PA at least 40 %", "Paper"] == "79.69 %"
    assert t.loc["AssemblyDyno sim SR above ManualPA", "Paper"] == "33.57 % against 2.14 %"


def test_misses_and_ties_are_not_met_and_small_gaps_are_not_resolved():
    # AssemblyDyno 0.25 / 0.75 alternating (mean 0.5: above the floor, but its interval reaches below it);
    # the better baseline at 0.2 puts the 3x bar at 0.6; w/o text level on average;
    # in simulation AssemblyDyno and w/o trajectory assemble the same one of three, ManualPA the other two
    ad = [0.25, 0.75] * 5
    t = by_target(targets_table(tables(
        assemblydyno=metrics("assemblydyno", ad, [1, 0, 0]),
        wo_text=metrics("wo_text", [0.75, 0.25] * 5),
        wo_trajectory=metrics("wo_trajectory", ad, [1, 0, 0]),
        manualpa=metrics("manualpa", ad, [0, 1, 1]),
        mean_pose=metrics("mean_pose", [0.2] * 10)), n_resamples=200))
    floor = t.loc["AssemblyDyno static PA at least 40 %"]
    assert (floor.Met, floor["Resolved at 95 %"]) == ("yes", "no")
    bar = t.loc["AssemblyDyno static PA at least 3x the better sanity baseline"]
    assert bar.Measured.startswith("50.0 % = 2.5x") and bar.Met == "no"
    text = t.loc["w/o text static PA below AssemblyDyno"]
    assert "+0.0 points" in text.Measured and (text.Met, text["Resolved at 95 %"]) == ("no", "no")
    tie = t.loc["AssemblyDyno sim SR above w/o trajectory"]
    assert tie.Measured.endswith("only 0, by w/o trajectory only 0, sign test p = 1.00") and tie.Met == "no"
    behind = t.loc["AssemblyDyno sim SR above ManualPA"]
    # 1 against 2 of 3, all three assemblies discordant: p = 2 x (1 + 3) / 8 = 1
    assert behind.Measured.startswith("1 of 3 assemblies against 2 of 3") and behind.Met == "no"
    assert behind["Resolved at 95 %"] == "no"


def test_a_variant_that_did_not_run_is_named_not_guessed():
    t = by_target(targets_table(tables(assemblydyno=metrics("assemblydyno", [0.6] * 4, [1, 0])), n_resamples=50))
    assert t.loc["w/o text static PA below AssemblyDyno", "Measured"] == "not run: wo_text"
    assert t.loc["AssemblyDyno sim SR above ManualPA", "Met"] == "n/a"
    baseline = t.loc["AssemblyDyno static PA at least 3x the better sanity baseline"]
    assert baseline.Measured == "not run: origin_identity, mean_pose"
    assert t.loc["AssemblyDyno static PA at least 40 %", "Met"] == "yes"


def test_a_run_without_simulation_says_so():
    t = by_target(targets_table(tables(assemblydyno=metrics("assemblydyno", [0.6] * 4),
                                       wo_trajectory=metrics("wo_trajectory", [0.5] * 4)), n_resamples=50))
    row = t.loc["AssemblyDyno sim SR above w/o trajectory"]
    assert (row.Measured, row.Met, row["Resolved at 95 %"]) == ("not simulated", "n/a", "n/a")
