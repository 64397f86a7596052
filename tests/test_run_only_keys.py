"""The process counts (dataset.workers, manuals.workers, sim.workers) say how a job runs, not
what it computes: another count reuses every cached rollout chunk and changes no job's config
in the workflow, so a larger machine reruns nothing."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from assemblybench.sim.config import SimConfig
from assemblybench.sim.tasks import RUN_ONLY_KEYS, _digest, computed_settings
from assemblybench.stages.simulate import sim_section

REPO = Path(__file__).resolve().parents[1]


def test_chunk_digest_ignores_the_process_count_only():
    frame = pd.DataFrame({"assembly_id": ["a", "a"], "step": [0, 1], "k": [0, 0], "tx": [0.0, 0.5]})
    one = _digest(frame, SimConfig(workers=1))
    assert one == _digest(frame, SimConfig(workers=4))
    assert "workers" not in computed_settings(SimConfig(workers=4))
    assert one != _digest(frame, SimConfig(workers=1, mu=0.3))  # a setting of the rollouts does count
    assert one != _digest(frame.assign(tx=[0.0, 0.6]), SimConfig(workers=1))


def test_the_workflow_leaves_out_the_same_keys():
    common = (REPO / "workflow" / "rules" / "common.smk").read_text()
    listed = re.search(r"^RUN_ONLY_KEYS = (\{.*\})$", common, re.M)
    assert listed
    workflow_keys = eval(listed.group(1))
    assert workflow_keys["sim"] == RUN_ONLY_KEYS
    assert workflow_keys["dataset"] == workflow_keys["manuals"] == ("workers",)


def test_the_caches_of_the_data_stages_ignore_the_process_count():
    from assemblybench.io.build import DatasetConfig, cache_digest
    from assemblybench.manuals.build import config_fingerprint
    from assemblybench.manuals.config import ManualsConfig
    from assemblybench.planning.config import PlannerConfig, TrajectoryConfig

    planner, trajectory = PlannerConfig(), TrajectoryConfig()
    assert cache_digest(DatasetConfig(workers=1), planner, trajectory) == cache_digest(DatasetConfig(workers=8), planner, trajectory)
    assert config_fingerprint(ManualsConfig(workers=1)) == config_fingerprint(ManualsConfig(workers=8))


def test_workers_option_overrides_the_config():
    config = {"sim": {"workers": 2, "mu": 0.3}}
    assert sim_section(config, None).workers == 2
    assert sim_section(config, 5).workers == 5 and sim_section(config, 5).mu == 0.3
    with pytest.raises(ValueError, match="--workers 0"):
        sim_section(config, 0)


def _workflow_commands(tmp_path: Path, workers: int) -> list[str]:
    """Every command of the default target's dry run with all three process counts set to
    `workers`, without its --workers, sorted."""
    overlay = tmp_path / f"workers{workers}.yaml"
    overlay.write_text("".join(f"{section}:\n  workers: {workers}\n" for section in ("dataset", "manuals", "sim")))
    work = tmp_path / f"work{workers}"
    work.mkdir()
    done = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "-p", "--cores", "8", "-s", str(REPO / "Snakefile"),
         "--directory", str(work), "--configfile", str(REPO / "config" / "config.yaml"), str(overlay)],
        cwd=work, capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    commands = [line.split("Shell command: ", 1)[1] for line in done.stdout.splitlines() if "Shell command: " in line]
    counted = [c for c in commands if re.search(r"assemblybench (dataset|manuals|simulate|simulate-gt|simulate-gt-arm|postprocess) ", c)]
    assert all(f" --workers {workers} " in c for c in counted)  # the count reaches the job as its threads
    return sorted(re.sub(r" --workers \d+", "", c) for c in commands)


@pytest.mark.slow
def test_another_process_count_changes_no_job(tmp_path):
    one, four = _workflow_commands(tmp_path, 1), _workflow_commands(tmp_path, 4)
    assert len(one) >= 100 and one == four
    assert all('"workers"' not in c for c in one)
