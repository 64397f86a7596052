"""The README's results block comes from a results folder: replaced, figures copied, idempotent."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from assemblybench.cli import main
from assemblybench.io import schema
from assemblybench.report.readme import BEGIN, END, MarkersMissing, update_readme
from test_report_fixtures import write_dataset

README = f"""# Project

Intro.

## Results of the default run
{BEGIN}

An old table that must go.

{END}
## Dataset

Kept as it is.
"""
MAIN = "### Part assembly results (Table 2)\n\n| Setting | Model | PA (%) |\n|---|---|---|\n| GT part order | AssemblyDyno | 42.0 (79.7) |\n"


def fake_run(root: Path, *, optional: bool = False) -> Path:
    """A results folder with a dataset of 2 test + 1 train assemblies, tables/main.md and two figures."""
    results = root / "results" / "default"
    dataset = write_dataset(results / "dataset")
    assemblies = schema.read_table(dataset / "assemblies.parquet", schema.ASSEMBLIES)
    extra = assemblies.iloc[[0]].assign(assembly_id="asm_c", split="train")
    schema.write_table(pd.concat([assemblies, extra], ignore_index=True), dataset / "assemblies.parquet", schema.ASSEMBLIES)
    (results / "tables").mkdir(parents=True)
    (results / "tables" / "main.md").write_text(MAIN)
    (results / "figures").mkdir(parents=True)
    for name in ("steps_pa_sr", "translation_error"):
        (results / "figures" / f"{name}.png").write_bytes(b"png of " + name.encode())
    if optional:
        (results / "tables" / "fit_generalisation.md").write_text("| Model | train PA (%) | test PA (%) |\n|---|---|---|\n"
                                                                 "| assemblydyno | 74.3 | 6.1 |\n")
        pd.DataFrame({"n_train": [24, 48], "variant": "assemblydyno", "setting": "gt_order", "pa": [0.094, 0.111],
                      "sr": [0.0, 0.0], "scd": [0.0346, 0.0166], "pa_lo": [0.05, 0.07], "pa_hi": [0.12, 0.15],
                      "pa_origin_identity": 0.143, "start_intersects": [0.8, 0.7], "final_error_q25": [0.07, 0.05],
                      "final_error_q50": [0.15, 0.101], "final_error_q75": [0.3, 0.172]}).to_csv(results / "tables" / "data_scaling.csv", index=False)
        (results / "figures" / "data_scaling.png").write_bytes(b"png of scaling")
        (results / "tables" / "seeds.md").write_text("Training seeds, gt_order setting.\n\n| Model | seed | PA (%) |\n"
                                                     "|---|---|---|\n| assemblydyno | 1 | 41.2 |\n")
        (results / "figures" / "seeds.png").write_bytes(b"png of seeds")
        (results / "tables" / "validation.md").write_text("Static metrics on the validation split.\n\n"
                                                          "| Model | PA (%) [95% CI] |\n|---|---|\n| assemblydyno | 44.0 [40.0, 48.0] |\n")
        (results / "tables" / "sim_diagnosis.md").write_text("GT part order, the validation split.\n\n"
                                                             "| Final poses | sim PA (%) |\n|---|---|\n| true | 68.3 |\n")
        (results / "figures" / "sim_diagnosis.png").write_bytes(b"png of diagnosis")
        (results / "figures" / "sim_precision.png").write_bytes(b"png of the precision curve")
        (results / "tables" / "targets.md").write_text("| Target | Met |\n|---|---|\n| AssemblyDyno static PA at least 40 % | yes |\n")
        (results / "tables" / "rollout_starts.md").write_text("### Where rollouts fail: intersecting starts\n\n"
                                                              "| Model | Start inside placed parts (%) |\n|---|---|\n"
                                                              "| AssemblyDyno | 68.8 |\n")
    return results


@pytest.fixture
def repo(tmp_path) -> Path:
    (tmp_path / "README.md").write_text(README)
    return tmp_path


def block(readme: Path) -> str:
    text = readme.read_text()
    return text[text.index(BEGIN) + len(BEGIN) + 1:text.index(END)]  # the lines between the markers


def test_the_block_is_replaced_from_the_run_and_the_rest_kept(repo):
    results = fake_run(repo)
    update = update_readme(results, repo / "README.md", repo / "docs", name="default")
    text = (repo / "README.md").read_text()
    assert text.startswith("# Project\n\nIntro.\n\n## Results of the default run\n" + BEGIN + "\n")
    assert text.endswith(END + "\n## Dataset\n\nKept as it is.\n")
    new = block(repo / "README.md")
    assert "An old table" not in new
    assert "The `default` config's run" in new and "3 assemblies (1 train, 2 test)" in new
    assert MAIN.strip() in new and "Each cell: ours (paper)" in new  # the table as written, its caption below
    assert "![PA and SR vs number of steps](docs/steps_pa_sr.png)" in new
    assert "(docs/translation_error.png)" in new
    assert update.figures == ["steps_pa_sr", "translation_error"]
    for name in update.figures:
        assert (repo / "docs" / f"{name}.png").read_bytes() == (results / "figures" / f"{name}.png").read_bytes()


def test_a_second_run_changes_nothing(repo):
    results = fake_run(repo, optional=True)
    first = update_readme(results, repo / "README.md", repo / "docs")
    assert repo / "README.md" in first.changed and len(first.changed) == 7  # README and six figures
    files = [repo / "README.md", *sorted((repo / "docs").iterdir())]
    before = {f: (f.read_bytes(), f.stat().st_mtime_ns) for f in files}
    second = update_readme(results, repo / "README.md", repo / "docs")
    assert second.changed == [] and second.block == first.block
    assert {f: (f.read_bytes(), f.stat().st_mtime_ns) for f in files} == before


def test_a_changed_run_rewrites_only_the_block_and_the_changed_figure(repo):
    results = fake_run(repo)
    update_readme(results, repo / "README.md", repo / "docs")
    (results / "tables" / "main.md").write_text(MAIN.replace("42.0", "43.5"))
    (results / "figures" / "steps_pa_sr.png").write_bytes(b"new png")
    update = update_readme(results, repo / "README.md", repo / "docs")
    assert update.changed == [repo / "docs" / "steps_pa_sr.png", repo / "README.md"]
    assert "43.5 (79.7)" in block(repo / "README.md") and "42.0" not in (repo / "README.md").read_text()
    assert (repo / "docs" / "steps_pa_sr.png").read_bytes() == b"new png"


def test_absent_optional_files_are_left_out(repo):
    update_readme(fake_run(repo), repo / "README.md", repo / "docs")
    new = block(repo / "README.md")
    for absent in ("Targets of the run", "Where rollouts fail", "Fit vs generalisation", "Training seeds", "seeds.png", "Data scaling", "data_scaling", "dataset_stats"):
        assert absent not in new, absent
    # no placeholder either: the one heading is the main table's, the two images the run's
    assert [line for line in new.splitlines() if line.startswith("#")] == ["### Part assembly results (Table 2)"]
    assert new.count("![") == 2
    assert sorted(p.name for p in (repo / "docs").iterdir()) == ["steps_pa_sr.png", "translation_error.png"]


def test_optional_tables_and_figures_are_shown_when_the_run_has_them(repo):
    results = fake_run(repo, optional=True)
    (results / "figures" / "dataset_stats.png").write_bytes(b"png of stats")
    update_readme(results, repo / "README.md", repo / "docs")
    new = block(repo / "README.md")
    assert "### Fit vs generalisation" in new and "| assemblydyno | 74.3 | 6.1 |" in new
    # right below the main table, with the report's caption
    starts = new[new.index("### Where rollouts fail"):new.index("### Fit vs generalisation")]
    assert new.index("### Part assembly results") < new.index("### Where rollouts fail")
    # the targets between them, headed and captioned by the report's names
    targets = new[new.index("### Targets of the run"):new.index("### Where rollouts fail")]
    assert new.index("### Part assembly results") < new.index("### Targets of the run")
    assert "| AssemblyDyno static PA at least 40 % | yes |" in targets and "Resolved at 95 %" in targets
    assert "| AssemblyDyno | 68.8 |" in starts and "Ground truth: the dataset's true trajectories" in starts
    # the validation split's table after the fit table, before the seeds
    validation = new[new.index("### Validation split"):new.index("### Training seeds")]
    assert new.index("### Fit vs generalisation") < new.index("### Validation split")
    assert "| assemblydyno | 44.0 [40.0, 48.0] |" in validation
    # the simulation diagnosis (validation split too) after it, with its figure
    diagnosis = new[new.index("### Why simulated success lags static success"):new.index("### Training seeds")]
    assert new.index("### Validation split") < new.index("### Why simulated success lags static success")
    assert "| true | 68.3 |" in diagnosis and "(docs/sim_diagnosis.png)" in diagnosis
    assert diagnosis.index("(docs/sim_diagnosis.png)") < diagnosis.index(
        "![Simulated success against the displacement of the true final poses](docs/sim_precision.png)")
    seeds = new[new.index("### Training seeds"):new.index("### Data scaling")]
    assert "| assemblydyno | 1 | 41.2 |" in seeds and "![Training seeds](docs/seeds.png)" in seeds
    scaling = new[new.index("### Data scaling"):]
    assert "| 48 | assemblydyno | gt_order | 11.1 | [7.0, 15.0] | 0.0 | 16.60 | 70.0 | 10.1 [5.0, 17.2] | 14.3 |" in scaling
    assert "the same number of optimiser steps at every size (`scaling.steps`), static metrics on the test split" in scaling
    assert scaling.index("(docs/data_scaling.png)") < scaling.index("(docs/steps_pa_sr.png)")
    assert "(docs/dataset_stats.png)" in new
    assert (repo / "docs" / "data_scaling.png").read_bytes() == b"png of scaling"
    assert (repo / "docs" / "seeds.png").read_bytes() == b"png of seeds"


def test_links_are_relative_to_the_readme(tmp_path):
    (tmp_path / "project").mkdir()
    readme = tmp_path / "project" / "README.md"
    readme.write_text(README)
    update_readme(fake_run(tmp_path), readme, tmp_path / "site" / "img")
    assert "(../site/img/steps_pa_sr.png)" in block(readme)


@pytest.mark.parametrize("text", ["# no markers\n", f"{BEGIN}\nonly the beginning\n", f"{END}\n{BEGIN}\n",
                                  f"{BEGIN}\n{END}\n{BEGIN}\n{END}\n"])
def test_missing_or_broken_markers_raise_naming_the_readme(repo, text):
    (repo / "README.md").write_text(text)
    with pytest.raises(MarkersMissing, match=r"README\.md.*results:"):
        update_readme(fake_run(repo), repo / "README.md", repo / "docs")
    assert (repo / "README.md").read_text() == text and not (repo / "docs").exists()


def test_the_run_s_per_rule_times_close_the_block_when_its_benchmarks_are_given(repo):
    results = fake_run(repo)
    benchmarks = repo / "benchmarks" / "default"
    (benchmarks / "train_variant").mkdir(parents=True)
    (benchmarks / "train_variant" / "assemblydyno.tsv").write_text(
        "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
        "416.2\t0:06:56\t3038.0\t1\t1\t1\t0\t0\t99\t410.0\n")
    text = update_readme(results, repo / "README.md", repo / "docs", "default", benchmarks).block
    assert "### Per-rule times" in text and "| `train_variant` | 1 | 416 | 416 | 410 | 3038 |" in text
    assert text.index("### Per-rule times") > text.index("![")  # after the figures
    assert "The machine's speed" not in text  # no stamps: no sentence
    (benchmarks / "machine_speed.csv").write_text(
        "time_utc,event,cpu,cores,load_1min,matmul_gflops_1_thread,matmul_gflops_all_cores,copy_gb_s_1_thread\n"
        "2026-01-01T10:00:00Z,start,AMD EPYC,2,0.1,88.2,170.9,31.0\n")
    text = update_readme(results, repo / "README.md", repo / "docs", "default", benchmarks).block
    assert "largest resident set. The machine's speed at the start and end of each workflow run" in text
    assert "| `train_variant` | 1 | 416 | 416 | 410 | 3038 |" in text  # the stamps are no job's benchmark
    assert "### Per-rule times" not in update_readme(results, repo / "README.md", repo / "docs", "default").block
    with pytest.raises(FileNotFoundError, match="no benchmarks folder"):
        update_readme(results, repo / "README.md", repo / "docs", "default", repo / "nowhere")


def test_the_command_writes_the_readme_and_the_stamp_and_fails_without_markers(repo):
    results = fake_run(repo)
    stamp, log = results / "report" / "readme.stamp", repo / "readme.log"
    argv = ["readme-results", "--results", str(results), "--readme", str(repo / "README.md"), "--docs", str(repo / "docs"),
            "--name", "default", "--stamp", str(stamp), "--log", str(log)]
    assert main(argv) == 0
    assert stamp.read_text() == block(repo / "README.md")
    (repo / "README.md").write_text("# no markers\n")
    assert main(argv) != 0
    assert f"{repo / 'README.md'}: no '{BEGIN}' line" in log.read_text()
