"""config/gpu.yaml, the one-GPU-host run: a dry run of the whole workflow with the GPU profile
parses and plans every stage, and the file departs from config/paper.yaml only where it says so."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _key_lines(node, prefix: str = "") -> dict[str, int]:
    """{dotted key: line (0-based) of the key} of a composed YAML mapping."""
    out = {}
    for k, v in node.value:
        name = f"{prefix}{k.value}"
        out[name] = k.start_mark.line
        if isinstance(v, yaml.MappingNode):
            out.update(_key_lines(v, f"{name}."))
    return out


def test_every_departure_from_the_paper_config_is_commented():
    gpu_text = (REPO / "config" / "gpu.yaml").read_text()
    gpu = _flat(yaml.safe_load(gpu_text))
    paper = _flat(yaml.safe_load((REPO / "config" / "paper.yaml").read_text()))
    departures = {k for k in gpu if k not in paper or gpu[k] != paper[k]}
    assert "name" in departures and "sim.device" in departures
    assert set(paper) <= set(gpu)  # nothing of the paper's dropped
    lines = gpu_text.splitlines()
    where = _key_lines(yaml.compose(gpu_text))
    for key in departures:
        assert "#" in lines[where[key]], f"{key} departs from paper.yaml without a comment"
    assert gpu["dataset.n_assemblies"] == 2789 and gpu["model.dim"] == 768 and gpu["train.batch_size"] == 64


def test_gpu_config_passes_the_schema():
    from assemblybench.config import load_config

    cfg = load_config(str(REPO / "config" / "gpu.yaml"))
    assert cfg["sim"]["batch_size"] == 2048


def test_dry_run_with_the_gpu_profile(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    done = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "--profile", str(REPO / "profiles" / "gpu"), "-s", str(REPO / "Snakefile"),
         "--directory", str(work), "--configfile", str(REPO / "config" / "gpu.yaml")],
        cwd=work, env=env, capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    for rule in ("dataset_build", "manuals_render", "features_encode", "train_variant", "predict_variant",
                 "simulate_rollouts", "simulate_ground_truth", "evaluate_variant", "report_page"):
        assert rule in done.stdout, rule
    assert "results/gpu/" in done.stdout
