"""The seeds study's tables from hand-made METRICS tables: per-seed rows, means, spreads and
paired differences worked out by hand."""

import numpy as np
import pandas as pd
import pytest

from assemblybench.report.seeds import (
    paired_assemblies,
    pairs_to_resolve,
    paper_gap_power,
    seed_summary,
    seed_table,
    seeds_figure,
    seeds_markdown,
    sign_test,
    smallest_resolved_gap,
)


def metrics(variant, pa_per_assembly, sim_pa=None, sim_sr=None, setting="gt_order", per_assembly_sim=None):
    """A METRICS-shaped frame: aggregate pa/sr/scd (and sim) rows and per-assembly pa rows;
    per_assembly_sim [(sim_pa, sim_sr), ...] adds per-assembly simulated rows."""
    agg = [("pa", float(np.mean(pa_per_assembly))), ("sr", 0.0), ("scd", 0.01)]
    if sim_pa is not None:
        agg += [("sim_pa", sim_pa), ("sim_sr", sim_sr), ("n_sim_assemblies", 2.0), ("start_intersects", 0.25)]
    rows = [dict(variant=variant, setting=setting, metric=m, value=v, assembly_id=None, part_id=None, step=None, k=None,
                 category=None) for m, v in agg]
    rows += [dict(variant=variant, setting=setting, metric="pa", value=float(v), assembly_id=f"a{i}", part_id=None,
                  step=None, k=None, category=None) for i, v in enumerate(pa_per_assembly)]
    for i, values in enumerate(per_assembly_sim or []):
        rows += [dict(variant=variant, setting=setting, metric=m, value=float(v), assembly_id=f"a{i}", part_id=None,
                      step=None, k=None, category=None) for m, v in zip(("sim_pa", "sim_sr"), values)]
    return pd.DataFrame(rows)


def runs():
    # full: PA 0.5 / 0.4 / 0.6, sim SR 0.5 / 0 / 0.5; ablation: PA 0.45 / 0.5 / 0.35, sim SR 0 / 0 / 0.5
    return [(0, "full", metrics("full", [0.4, 0.6], 0.3, 0.5)), (1, "full", metrics("full", [0.4, 0.4], 0.2, 0.0)),
            (2, "full", metrics("full", [0.6, 0.6], 0.4, 0.5)),
            (2, "ablation", metrics("ablation", [0.3, 0.4], 0.1, 0.5)),
            (0, "ablation", metrics("ablation", [0.45, 0.45], 0.1, 0.0)),
            (1, "ablation", metrics("ablation", [0.5, 0.5], 0.3, 0.0))]


def test_one_row_per_run_in_the_given_variant_order_and_by_seed():
    table = seed_table(runs(), n_resamples=50)
    assert list(zip(table.variant, table.seed)) == [("full", 0), ("full", 1), ("full", 2), ("ablation", 0),
                                                     ("ablation", 1), ("ablation", 2)]
    assert table.pa.tolist() == pytest.approx([0.5, 0.4, 0.6, 0.45, 0.5, 0.35])
    assert table.sim_sr.tolist() == pytest.approx([0.5, 0.0, 0.5, 0.0, 0.0, 0.5])
    assert (table.n_sim_assemblies == 2).all() and (table.n_assemblies == 2).all()


def test_summary_means_spreads_and_paired_gaps():
    summary = seed_summary(seed_table(runs(), n_resamples=50), "full").set_index("variant")
    full, ablation = summary.loc["full"], summary.loc["ablation"]
    assert full.n_seeds == 3 and full.seeds == "0 1 2"
    assert full.pa_mean == pytest.approx(0.5) and full.pa_sd == pytest.approx(0.1)  # sqrt((0.01 + 0.01) / 2)
    assert ablation.pa_mean == pytest.approx(0.4333333) and ablation.pa_sd == pytest.approx(0.0763763)
    # full - ablation per seed: PA +0.05, -0.10, +0.25; sim SR +0.5, 0, 0; sim PA +0.2, -0.1, +0.3
    assert ablation.pa_gap == pytest.approx(0.0666667) and ablation.pa_ahead == 2 and ablation.pa_paired == 3
    assert ablation.sim_sr_gap == pytest.approx(0.1666667) and ablation.sim_sr_ahead == 1  # ties are not ahead
    assert ablation.sim_pa_gap == pytest.approx(0.1333333) and ablation.sim_pa_ahead == 2
    assert np.isnan(full.get("pa_gap", np.nan))  # the reference is not compared with itself
    # sim SR 0.5 / 0 / 0.5 of 2 simulated assemblies each: 1 + 0 + 1 successes of 6
    assert (full.sim_successes, full.sim_assemblies) == (2, 6) and (ablation.sim_successes, ablation.sim_assemblies) == (1, 6)


def test_markdown_and_figure(tmp_path):
    table = seed_table(runs(), n_resamples=50)
    text = seeds_markdown(table, seed_summary(table, "full"), "full")
    assert "| full | 1 | 40.0 [40.0, 40.0] | 0.0 | 10.00 | 20.0 | 0.0 | 25.0 |" in text
    assert "| full | 0 1 2 | 50.0 +- 10.0 | 30.0 +- 10.0 | 33.3 +- 28.9 | (reference) |" in text
    assert "| (reference) | (reference) | 2 of 6 |" in text and "| +16.7 (1 of 3) | 1 of 6 |" in text
    assert "| ablation | 0 1 2 | 43.3 +- 7.6 | 16.7 +- 11.5 | 16.7 +- 28.9 | +6.7 (2 of 3) | +13.3 (2 of 3) | +16.7 (1 of 3) |" in text
    files = seeds_figure(table, tmp_path / "figures" / "seeds")
    assert all(f.stat().st_size > 1000 for f in files)


def test_a_static_only_run_has_no_simulated_metrics():
    table = seed_table([(0, "full", metrics("full", [1.0])), (1, "full", metrics("full", [0.0]))], n_resamples=20)
    assert table.sim_pa.isna().all() and table.start_intersects.isna().all()
    summary = seed_summary(table, "full")
    assert summary.pa_mean.iloc[0] == pytest.approx(0.5) and np.isnan(summary.sim_pa_mean.iloc[0])
    assert "| full | 0 1 | 50.0 +- 70.7 | - +- - |" in seeds_markdown(table, summary, "full")


def test_bad_runs_are_errors_naming_what_is_wrong():
    with pytest.raises(ValueError, match="given twice"):
        seed_table([(0, "full", metrics("full", [1.0])), (0, "full", metrics("full", [0.5]))], n_resamples=20)
    with pytest.raises(ValueError, match="reference variant 'other' has no runs"):
        seed_summary(seed_table(runs(), n_resamples=20), "other")


def test_the_seeds_table_command_writes_tables_and_figure(tmp_path):
    from assemblybench.cli import main
    from assemblybench.io import schema

    args = []
    for seed, variant, frame in runs():
        path = tmp_path / f"{variant}_{seed}.parquet"
        frame = frame.assign(step=frame.step.astype("Int32"), k=frame.k.astype("Int32"))
        schema.write_table(frame, path, schema.METRICS)
        args.append(f"{seed}:{variant}={path}")
    out = tmp_path / "tables"
    main(["seeds-table", "--run", *args, "--reference", "full", "--out-md", str(out / "seeds.md"),
          "--out-csv", str(out / "seeds.csv"), "--figure", str(tmp_path / "figures" / "seeds"),
          "--config", '{"seed": 0, "metrics": {"bootstrap_resamples": 20}}'])
    assert "on 2 assemblies, simulated metrics on all of them" in (out / "seeds.md").read_text()
    assert pd.read_csv(out / "seeds.csv").shape[0] == 6
    assert pd.read_csv(out / "seeds_summary.csv").set_index("variant").loc["ablation", "pa_ahead"] == 2
    assert pd.read_csv(out / "seeds_pairs.csv").set_index("variant").loc["ablation", "n_pairs"] == 6
    assert (tmp_path / "figures" / "seeds.png").exists()
    with pytest.raises(ValueError, match="SEED:VARIANT=PATH"):
        main(["seeds-table", "--run", f"x:full={tmp_path / 'full_0.parquet'}", "--reference", "full", "--out-md",
              str(out / "a.md"), "--out-csv", str(out / "a.csv"), "--figure", str(tmp_path / "a"), "--config", "{}"])


def test_sign_test_by_hand():
    # 1 win, 5 losses: P(X <= 1) = (1 + 6) / 64 on each side
    assert sign_test(1, 5) == pytest.approx(14 / 64)
    assert sign_test(5, 1) == sign_test(1, 5)
    assert sign_test(3, 3) == 1.0 and sign_test(0, 0) == 1.0
    assert sign_test(0, 6) == pytest.approx(2 / 64)


def test_paired_assemblies_pool_seeds_and_assemblies():
    # seed 0: full sim PA (1, 0.5), SR (1, 0); ablation (0.5, 0.5), SR (0, 0)
    # seed 1: full (0, 1), SR (0, 1);          ablation (0.5, 1), SR (1, 1); seed 2 only for full: left out
    runs = [(0, "full", metrics("full", [1.0, 0.5], 0.75, 0.5, per_assembly_sim=[(1.0, 1), (0.5, 0)])),
            (1, "full", metrics("full", [0.5, 0.5], 0.5, 0.5, per_assembly_sim=[(0.0, 0), (1.0, 1)])),
            (2, "full", metrics("full", [0.0, 0.0], 0.0, 0.0, per_assembly_sim=[(0.0, 0), (0.0, 0)])),
            (0, "ablation", metrics("ablation", [0.5, 0.5], 0.5, 0.0, per_assembly_sim=[(0.5, 0), (0.5, 0)])),
            (1, "ablation", metrics("ablation", [0.5, 0.0], 0.75, 1.0, per_assembly_sim=[(0.5, 1), (1.0, 1)]))]
    pairs = paired_assemblies(runs, "full", n_resamples=200).set_index("variant")
    row = pairs.loc["ablation"]
    assert row.n_pairs == 4 and row.n_sim_pairs == 4
    # PA differences: +0.5, 0, 0, +0.5 -> mean 0.25; sim PA: +0.5, 0, -0.5, 0 -> mean 0
    assert row.pa_diff == pytest.approx(0.25) and row.sim_pa_diff == pytest.approx(0.0)
    assert row.pa_diff_lo <= 0.25 <= row.pa_diff_hi and row.pa_diff_lo >= 0.0
    # sample sd of (+0.5, 0, 0, +0.5): sqrt(4 * 0.25^2 / 3); of (+0.5, 0, -0.5, 0): sqrt(0.5 / 3)
    assert row.pa_diff_sd == pytest.approx(0.2886751) and row.sim_pa_diff_sd == pytest.approx(0.4082483)
    # SR: full only on (0, a0); ablation only on (1, a0)
    assert (row.sim_sr_only_reference, row.sim_sr_only_model) == (1, 1) and row.sim_sr_sign_p == 1.0
    assert "full" not in pairs.index
    text = seeds_markdown(seed_table(runs, n_resamples=20), seed_summary(seed_table(runs, n_resamples=20), "full"),
                          "full", pairs=pairs.reset_index())
    assert "| ablation | 4 | +25.0 [" in text and "| 4 | +0.0 [" in text and "| 1 | 1 | 1.00 |" in text


def test_pairs_a_gap_needs_by_hand():
    # z(0.975) + z(0.8) = 1.959964 + 0.841621 = 2.801585; (2.801585 * 0.25 / 0.05)^2 = 196.2 -> 197
    assert pairs_to_resolve(0.25, 0.05) == 197
    assert smallest_resolved_gap(0.25, 196) == pytest.approx(2.801585 * 0.25 / 14)
    # at 90 % confidence: z(0.95) = 1.644854; (2.486475 * 0.25 / 0.05)^2 = 154.6 -> 155
    assert pairs_to_resolve(0.25, 0.05, level=0.90) == 155
    assert np.isnan(pairs_to_resolve(0.25, 0.0)) and np.isnan(pairs_to_resolve(0.25, -0.01))
    assert np.isnan(pairs_to_resolve(float("nan"), 0.05)) and np.isnan(smallest_resolved_gap(0.25, 1))


def test_the_paper_gap_of_a_row_and_the_pairs_it_needs():
    pairs = pd.DataFrame({"variant": ["wo_text", "ablation"], "n_pairs": [180, 180], "n_sim_pairs": [100, 100],
                          "pa_diff_sd": [0.25, 0.25], "sim_pa_diff_sd": [0.2, 0.2]})
    out = paper_gap_power(pairs, "assemblydyno", "gt_order").set_index("variant")
    text = out.loc["wo_text"]
    # the paper's Table 2, GT order: PA 79.69 - 78.19, sim PA 70.15 - 67.96
    assert text.pa_paper_gap == pytest.approx(0.015) and text.sim_pa_paper_gap == pytest.approx(0.0219)
    assert text.pa_pairs_needed == 2181  # (2.801585 * 0.25 / 0.015)^2 = 2180.2
    assert text.sim_pa_pairs_needed == 655  # (2.801585 * 0.2 / 0.0219)^2 = 654.6
    assert text.pa_resolved == pytest.approx(2.801585 * 0.25 / np.sqrt(180))
    ablation = out.loc["ablation"]  # not a row of the paper's table
    assert np.isnan(ablation.pa_paper_gap) and np.isnan(ablation.pa_pairs_needed) and ablation.pa_resolved > 0
    table = seed_table(runs(), n_resamples=20)
    md = seeds_markdown(table, seed_summary(table, "full"), "full", pairs=out.reset_index().assign(
        **{c: 0.0 for c in ("pa_diff", "pa_diff_lo", "pa_diff_hi", "sim_pa_diff", "sim_pa_diff_lo", "sim_pa_diff_hi")},
        sim_sr_only_reference=0, sim_sr_only_model=0, sim_sr_sign_p=1.0))
    assert "| wo_text | 5.2 | +1.50 | 2,181 | 5.6 | +2.19 | 655 |" in md
    assert "| ablation | 5.2 | - | - | 5.6 | - | - |" in md
