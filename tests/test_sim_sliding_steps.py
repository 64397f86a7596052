"""True steps of generated assemblies whose parts slide face to face along a fixed part (a
bracket along its rail, a wheel onto its axle): planned collision-free with the planner's
contact tolerance, they must go in when replayed with the project's simulator settings. With
the paper's margin (1e-5) and collision detection every 5th substep the same steps were blocked
tens of millimetres short."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from assemblybench.config import build
from assemblybench.io import schema
from assemblybench.io.build import DatasetConfig, Source, build_one
from assemblybench.planning import PlannerConfig, TrajectoryConfig
from assemblybench.sim.config import SimConfig
from assemblybench.sim.rollout import RolloutTask, rollout_batch
from assemblybench.sim.scenes import final_error
from conftest import default_config

pytestmark = pytest.mark.slow
CONFIG = default_config()

# (assembly id and seed as the default dataset draws them, the step that slides)
SLIDING_STEPS = [("brackets_on_rail", "brackets_on_rail_00037", 784068100, 4), ("wheel_axle", "wheel_axle_00035", 2001582931, 3)]


def step_task(family: str, assembly_id: str, seed: int, step: int, out_dir: Path) -> RolloutTask:
    """Generate and plan one assembly, and return its true step `step` with the earlier parts fixed."""
    cfg = build(DatasetConfig, CONFIG["dataset"], "dataset")
    rows = build_one(Source(assembly_id, seed, family), cfg, PlannerConfig.from_dict(CONFIG["planner"]),
                     TrajectoryConfig.from_dict(CONFIG["trajectory"]), out_dir)
    assert "assembly" in rows, rows["rejects"]
    traj = {}
    for r in rows["trajectories"]:
        traj.setdefault((r["step"], r["part_id"]), []).append([r[c] for c in schema.POSE_COLUMNS])
    mesh = {p["part_id"]: trimesh.load(out_dir / p["mesh_path"], process=False) for p in rows["parts"]}
    by_step = sorted((s, pid, np.array(poses)) for (s, pid), poses in traj.items())
    earlier = by_step[:step]
    _, moving, trajectory = by_step[step]
    return RolloutTask([mesh[pid] for _, pid, _ in earlier], np.array([p[-1] for _, _, p in earlier]),
                       mesh[moving], trajectory, rows["assembly"]["scale"], key=(assembly_id, step))


@pytest.fixture(scope="module")
def sliding_tasks(tmp_path_factory):
    return [step_task(*spec, tmp_path_factory.mktemp(spec[1])) for spec in SLIDING_STEPS]


def test_sliding_true_steps_go_in_with_the_project_settings(sliding_tasks):
    config = SimConfig.from_dict(CONFIG["sim"]).with_(device="cpu")
    for task, res in zip(sliding_tasks, rollout_batch(sliding_tasks, config)):
        assert not res.blown_up, task.key
        assert final_error(task, res.executed[-1]) * task.scale < 1e-3, task.key  # 0.1 % of the assembly


def test_the_papers_margin_with_stale_contacts_blocks_them(sliding_tasks):
    config = SimConfig.from_dict(CONFIG["sim"]).with_(device="cpu", thickness=1e-5, collide_every=5)
    for task, res in zip(sliding_tasks, rollout_batch(sliding_tasks, config)):
        assert final_error(task, res.executed[-1]) * task.scale > 0.1, task.key  # stuck a tenth of the assembly short
