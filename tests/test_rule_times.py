"""Per-rule times from Snakemake benchmark files: summed by rule, studies left out, bad files named."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from assemblybench.report.rule_times import OTHER_TARGETS, rule_of, rule_times

RULES = Path(__file__).resolve().parents[1] / "workflow" / "rules"

HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"


def bench(root: Path, relative: str, seconds: float, rss: str, cpu: str) -> None:
    path = root / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER + f"{seconds}\t0:00:00\t{rss}\t1\t1\t1\t0\t0\t50\t{cpu}\n")


def test_jobs_are_summed_per_rule_and_other_targets_left_out(tmp_path):
    bench(tmp_path, "train_variant/assemblydyno.tsv", 400.4, "3000.0", "395.0")
    bench(tmp_path, "train_variant/manualpa.tsv", 300.2, "2500.5", "290.0")
    bench(tmp_path, "simulate_rollouts/assemblydyno/gt_order.tsv", 50.0, "4100.0", "95.5")
    bench(tmp_path, "dataset_build.tsv", 402.0, "NA", "NA")  # Snakemake writes NA where it measured nothing
    for other in ("seeds_train/assemblydyno_seed1.tsv", "scaling_train/manualpa_n30.tsv", "bench_training.tsv",
                  "report/readme.tsv", "report/seeds_table.tsv", "report/scaling_table.tsv",
                  "predict_val_split/assemblydyno.tsv", "evaluate_val_split/assemblydyno.tsv",
                  "report/validation_table.tsv", "diagnosis/assemblydyno_as_predicted_simulate.tsv",
                  "report/sim_diagnosis_table.tsv"):
        bench(tmp_path, other, 999.0, "1.0", "1.0")
    bench(tmp_path, "report/tables.tsv", 10.0, "900.0", "9.0")
    # rules that share a folder are told apart by the file's name
    bench(tmp_path, "evaluate/assemblydyno_gt_order.tsv", 6.0, "900.0", "5.0")
    bench(tmp_path, "evaluate/ground_truth_sim.tsv", 5.0, "800.0", "4.0")
    table = rule_times(tmp_path).set_index("rule")
    assert list(table.index) == ["`train_variant`", "`dataset_build`", "`simulate_rollouts`", "`report_tables`",
                                 "`evaluate_variant`", "`evaluate_gt_sim`", "all"]
    assert table.loc["`train_variant`"].tolist() == [2, "701", "400", "685", "3000"]
    assert table.loc["`dataset_build`"].tolist() == [1, "402", "402", "-", "-"]
    assert table.loc["all", "jobs"] == 7 and table.loc["all", "total (s)"] == "1174"
    # 395 + 290 + 95.5 + 9 + 5 + 4 = 798.5, printed to even (dataset_build's NA counts as nothing)
    assert table.loc["all", "CPU (s)"] == "798"


def benchmark_paths() -> dict[str, str]:
    """Each rule of the workflow -> its benchmark path under the run's benchmark folder, wildcards filled in."""
    paths = {}
    for smk in sorted(RULES.glob("*.smk")):
        for block in re.split(r"^(?=rule )", smk.read_text(), flags=re.M)[1:]:  # one block per rule
            rule = re.match(r"rule (\w+):", block).group(1)
            found = re.search(r'^    benchmark:\s*f"\{BENCH\}/([^"]+)"', block, flags=re.M)
            if found:
                paths[rule] = re.sub(r"\{\{(\w+)\}\}", r"\1_x", found.group(1))
    return paths


def test_every_rule_is_named_by_its_benchmark_file_or_left_out():
    paths = benchmark_paths()
    assert {"train_variant", "evaluate_variant", "evaluate_gt_sim", "evaluate_text_effect", "report_tables",
            "report_viewer", "fit_table", "evaluate_static"} <= set(paths)
    for rule, path in paths.items():
        assert path.startswith(OTHER_TARGETS) or rule_of(path) == rule, (rule, path)


def test_a_file_that_is_no_benchmark_is_an_error_naming_it(tmp_path):
    (tmp_path / "train_variant").mkdir()
    (tmp_path / "train_variant" / "broken.tsv").write_text("what\n1\n")
    with pytest.raises(ValueError, match="broken.tsv: not a Snakemake benchmark file"):
        rule_times(tmp_path)


def test_no_benchmarks_give_an_empty_table(tmp_path):
    assert rule_times(tmp_path).empty
