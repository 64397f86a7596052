"""The workflow itself: the DAG resolves under every profile, and a tiny config runs end to end."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


def snakemake(*args: str, cwd: Path, timeout: int = 1800, checkout: Path = REPO) -> subprocess.CompletedProcess:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
           "HF_HUB_OFFLINE": "1", "TRANSFORMERS_OFFLINE": "1"}
    return subprocess.run([*SNAKEMAKE, "-s", str(checkout / "Snakefile"), "--directory", str(cwd), *args],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("profile", ["default", "gpu", "slurm"])
@pytest.mark.parametrize("configfile", ["config/config.yaml", "config/paper.yaml"])
def test_dry_run_plans_every_stage(tmp_path, profile, configfile):
    if profile == "slurm":
        pytest.importorskip("snakemake_executor_plugin_slurm")
    done = snakemake("-n", "--profile", str(REPO / "profiles" / profile), "--configfile", str(REPO / configfile),
                     cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    for rule in ("dataset_build", "manuals_render", "features_encode", "train_order", "train_variant",
                 "predict_variant", "simulate_rollouts", "evaluate_variant", "report_page"):
        assert rule in done.stdout, f"{rule} missing from the plan"


def test_one_ablation_builds_only_what_it_needs(tmp_path):
    done = snakemake("-n", "--cores", "2", "results/default/metrics/wo_lsr/gt_order.parquet", cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "train_variant" in done.stdout and "wo_lsr" in done.stdout
    # only the ablation's own trajectory model, no other variant's
    assert "variants/wo_text/" not in done.stdout and "report_page" not in done.stdout


def test_a_longer_training_encodes_the_same_features(tmp_path):
    """The features stage gets only the train section's device, so editing the training leaves its job as it is."""
    longer = tmp_path / "longer.yaml"
    longer.write_text("train:\n  epochs: 100\n  lr: 2.0e-3\n")

    def features_command(*extra):
        done = snakemake("-n", "-p", "--cores", "2", "results/default/features/index.parquet", *extra, cwd=tmp_path, timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        return [line for line in done.stdout.splitlines() if line.startswith("Shell command: assemblybench features")]

    default = features_command()
    assert len(default) == 1 and '"device": "auto"' in default[0] and "epochs" not in default[0]
    assert features_command("--configfile", str(longer)) == default


def test_a_longer_trajectory_training_keeps_the_order_models(tmp_path):
    """The order models get every train key but those only the trajectory model reads, so more
    epochs or steps retrain the trajectory models alone; a learning rate reaches both."""
    def order_commands(overrides: str):
        extra = tmp_path / "extra.yaml"
        extra.write_text(overrides)
        done = snakemake("-n", "-p", "--cores", "2", "results/default/order/assemblydyno-img1-txt1-mask0/order.pt",
                         "--configfile", str(extra), cwd=tmp_path, timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        return [line for line in done.stdout.splitlines() if line.startswith("Shell command: assemblybench train --model order")]

    default = order_commands("seed: 0\n")
    assert len(default) == 1 and '"order_epochs": 15' in default[0] and '"epochs"' not in default[0]
    assert order_commands("train:\n  epochs: 7\n  steps: 300\n  loss_points: 16\n") == default
    assert order_commands("train:\n  lr: 2.0e-3\n") != default


def test_the_seeds_target_trains_each_other_seed_and_reuses_the_default_models(tmp_path):
    done = snakemake("-n", "--cores", "2", "seeds", cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    plan = done.stdout
    for variant in ("assemblydyno", "wo_text", "wo_trajectory", "manualpa"):
        for seed in (1, 2):
            assert f"results/default/seeds/{variant}/seed{seed}/metrics_gt_order.parquet" in plan
        assert f"results/default/metrics/{variant}/gt_order.parquet" in plan  # seed 0: the default run's
    assert "seed0" not in plan and "variants/wo_lsr/" not in plan  # no retraining, no other variant


def test_the_larger_scaling_config_trains_both_models_at_five_sizes_on_a_dataset_of_its_own(tmp_path):
    done = snakemake("-n", "--cores", "2", "scaling", "--configfile", str(REPO / "config" / "scaling_960.yaml"),
                     cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    plan = done.stdout
    for variant in ("assemblydyno", "manualpa"):
        for size in (60, 120, 240, 480, 960):
            assert f"results/scale1200/scaling/{variant}/n{size}/metrics.parquet" in plan
    assert "results/scale1200/dataset/" in plan and "results/default/" not in plan


def test_seeds_on_their_own_sim_subset_simulate_the_default_models_too(tmp_path):
    own = tmp_path / "all_simulated.yaml"
    own.write_text("seeds:\n  sim_assemblies: 0\n")
    done = snakemake("-n", "-p", "--cores", "2", "seeds", "--configfile", str(own), cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    commands = [line.split("assemblybench ", 1)[1] for line in done.stdout.splitlines() if "assemblybench " in line]
    seed0_sims = [c for c in commands if c.startswith("simulate ") and "/seed0/" in c]
    assert len(seed0_sims) == 4  # one per variant, from the default run's predictions, on every test assembly
    for command in seed0_sims:
        assert "results/default/variants/" in command and '"max_assemblies": 0' in command
    assert not any(c.startswith("train ") and "/seed0" in c for c in commands)
    assert "results/default/seeds/assemblydyno/seed0/metrics_gt_order.parquet" in done.stdout


def test_a_bad_seeds_section_fails_at_start(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("seeds:\n  train_seeds: [0, 1]\n")
    done = snakemake("-n", "seeds", "--cores", "1", "--configfile", str(bad), cwd=tmp_path, timeout=300)
    assert done.returncode != 0 and "seeds.train_seeds" in done.stdout + done.stderr


def test_a_bad_config_key_fails_at_start_with_its_name(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("dataset:\n  n_points: -5\n")
    done = snakemake("-n", "--cores", "1", "--configfile", str(bad), cwd=tmp_path, timeout=300)
    assert done.returncode != 0
    assert "n_points" in done.stdout + done.stderr


def run_tiny(cwd: Path) -> Path:
    """The tiny workflow run to its end in `cwd`; returns `cwd`."""
    done = snakemake("--cores", "2", "--configfile", str(REPO / "config" / "test.yaml"), cwd=cwd, timeout=3600)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    return cwd


@pytest.mark.slow
def test_tiny_config_runs_end_to_end(tiny_run):
    tmp_path = tiny_run
    results = tmp_path / "results" / "test"
    assert (results / "report" / "index.html").stat().st_size > 10_000
    main = (results / "tables" / "main.md").read_text()
    assert "AssemblyDyno" in main
    metrics = pd.read_parquet(results / "metrics" / "assemblydyno" / "gt_order.parquet")
    aggregate = metrics[metrics.assembly_id.isna() & metrics.category.isna() & metrics.step.isna() & metrics.k.isna()]
    values = dict(zip(aggregate.metric, aggregate.value))
    assert 0.0 <= values["pa"] <= 1.0 and 0.0 <= values["sim_pa"] <= 1.0
    # every part but the first of each test assembly has its start checked against the parts before it
    steps = pd.read_parquet(results / "dataset" / "steps.parquet")
    split = pd.read_parquet(results / "dataset" / "assemblies.parquet").set_index("assembly_id").split
    test_steps = steps[steps.assembly_id.map(split) == "test"]
    assert values["n_checked_starts"] == len(test_steps) - test_steps.assembly_id.nunique()
    assert 0.0 <= values["start_intersects"] <= 1.0
    assert "Where rollouts fail" in (results / "tables" / "rollout_starts.md").read_text()
    # every rule left a log and a benchmark
    assert any((tmp_path / "logs" / "test").rglob("*.log"))
    assert any((tmp_path / "benchmarks" / "test").rglob("*.tsv"))
    # and the run stamped the machine's speed at its start and its end
    stamps = pd.read_csv(tmp_path / "benchmarks" / "test" / "machine_speed.csv")
    assert list(stamps.event[:2]) == ["start", "success"] and (stamps.matmul_gflops_1_thread > 0).all()
    # a second run has nothing to do: every output is cached
    again = snakemake("--cores", "2", "--configfile", str(REPO / "config" / "test.yaml"), "-n", cwd=tmp_path, timeout=300)
    assert "Nothing to be done" in again.stdout + again.stderr


@pytest.mark.slow
def test_a_moved_checkout_finds_its_results_up_to_date(tiny_run, tmp_path):
    """No job's params or inputs name a path of the checkout: the same results under a copy of the
    workflow in another folder (a cluster's, say) have nothing to rerun."""
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.copy(REPO / "Snakefile", moved / "Snakefile")
    for folder in ("workflow", "config"):
        shutil.copytree(REPO / folder, moved / folder)
    # every rerun trigger is on (params, input, code, mtime): a path in any of them would rerun jobs
    again = snakemake("-n", "--cores", "2", "--configfile", str(moved / "config" / "test.yaml"), cwd=tiny_run,
                      timeout=300, checkout=moved)
    assert "Nothing to be done" in again.stdout + again.stderr, again.stdout[-3000:]


def test_every_rule_logs_through_its_commands_log_option():
    """One log convention: a rule with a shell command passes `--log {log:q}`, never a redirection."""
    for path in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        for rule in path.read_text().split("\nrule ")[1:]:
            name, body = rule.split(":", 1)
            if "shell:" not in body:
                continue  # a target only
            shell = body.split("shell:", 1)[1]
            assert "--log {log:q}" in shell, f"{path.name}: rule {name} passes no --log {{log:q}}"
            assert not any(s in shell for s in ("2>", "| tee", "> {log}")), f"{path.name}: rule {name} redirects its log"
