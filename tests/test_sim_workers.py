"""sim.workers says how many Newton processes a job runs, not what it computes: another count
reuses every cached rollout chunk and changes no job's config in the workflow."""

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
    listed = re.search(r"^SIM_RUN_ONLY_KEYS = (\(.*\))$", common, re.M)
    assert listed and eval(listed.group(1)) == RUN_ONLY_KEYS


def test_workers_option_overrides_the_config():
    config = {"sim": {"workers": 2, "mu": 0.3}}
    assert sim_section(config, None).workers == 2
    assert sim_section(config, 5).workers == 5 and sim_section(config, 5).mu == 0.3
    with pytest.raises(ValueError, match="--workers 0"):
        sim_section(config, 0)


def _simulation_commands(tmp_path: Path, workers: int) -> dict[str, str]:
    overlay = tmp_path / f"workers{workers}.yaml"
    overlay.write_text(f"sim:\n  workers: {workers}\n")
    work = tmp_path / f"work{workers}"
    work.mkdir()
    done = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "-p", "--cores", "8", "-s", str(REPO / "Snakefile"),
         "--directory", str(work), "--configfile", str(REPO / "config" / "config.yaml"), str(overlay)],
        cwd=work, capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    commands = [line for line in done.stdout.splitlines() if re.search(r"assemblybench (simulate|postprocess)", line)]
    assert all(f" --workers {workers} " in c for c in commands)  # the count reaches the job as its threads
    # keyed by the output, the command without its process count
    return {re.search(r"--out (\S+)", c).group(1): re.sub(r" --workers \d+", "", c) for c in commands}


@pytest.mark.slow
def test_another_process_count_changes_no_simulation_job(tmp_path):
    one, four = _simulation_commands(tmp_path, 1), _simulation_commands(tmp_path, 4)
    assert len(one) >= 30 and one == four
    assert all('"workers"' not in c for c in one.values())
