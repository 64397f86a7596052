"""The GPU benchmark's CPU-side pieces: tasks survive the trip through arrays, and the
CPU/GPU agreement is judged on final error and blow-ups (no simulation here)."""

import numpy as np
import trimesh

from assemblybench.bench.gpu import (
    _agreement,
    collision_task,
    config_of,
    final_error,
    parse_setting,
    reached,
    table,
    tasks_from_arrays,
    tasks_to_arrays,
)
from assemblybench.sim.config import SimConfig
from assemblybench.sim.rollout import RolloutResult, RolloutTask

IDENTITY = np.array([1.0, 0, 0, 0, 0, 0, 0])


def _task(T=4):
    box = trimesh.creation.box((0.02, 0.02, 0.04))  # 12 faces, below max_triangles: used as it is
    block = trimesh.creation.box((0.1, 0.1, 0.05))
    traj = np.repeat(IDENTITY[None], T, axis=0)
    traj[:, 6] = np.linspace(0.1, 0.03, T)
    return RolloutTask([block], IDENTITY[None].copy(), box, traj, scale=10.0, key=("a", 1))


def _result(executed, blown_up=False):
    return RolloutResult(executed, np.zeros(len(executed), bool), blown_up, None, 60, 0.0)


def test_tasks_round_trip_through_arrays_with_references():
    task = collision_task(_task(), SimConfig())
    ref = _result(task.trajectory + 0.001)
    arrays = tasks_to_arrays({"s": task}, {"s": ref})
    moving = int(arrays["s/moving_mesh"])
    assert arrays[f"mesh{moving}_v"].dtype == np.float32 and arrays[f"mesh{moving}_f"].dtype == np.int32
    tasks, refs = tasks_from_arrays(arrays)
    back = tasks["s"]
    np.testing.assert_array_equal(back.moving_mesh.vertices, task.moving_mesh.vertices)
    np.testing.assert_array_equal(back.moving_mesh.faces, task.moving_mesh.faces)
    np.testing.assert_array_equal(back.fixed_meshes[0].faces, task.fixed_meshes[0].faces)
    np.testing.assert_array_equal(back.trajectory, task.trajectory)
    assert back.scale == 10.0 and len(back.fixed_meshes) == 1
    np.testing.assert_array_equal(refs["s"]["executed"], ref.executed)
    assert int(refs["s"]["substeps"]) == 60 and not bool(refs["s"]["blown_up"])


def test_small_meshes_are_kept_vertex_for_vertex():
    task = _task()
    ct = collision_task(task, SimConfig())
    np.testing.assert_array_equal(ct.moving_mesh.vertices, task.moving_mesh.vertices.astype(np.float32))
    assert len(ct.moving_mesh.faces) == 12


def test_final_error_and_reached():
    task = _task()
    end = task.trajectory[-1].copy()
    assert final_error(task, end) == 0.0
    end[4] += 0.003  # 3 mm sideways: every vertex 3 mm off
    assert abs(final_error(task, end) - 0.003) < 1e-12
    assert reached(task, end) is False  # 3 mm * scale 10 = 0.03 of the assembly size > 0.01
    end[4] = 0.0005  # 0.005 of the size
    assert reached(task, end) is True


def test_agreement_compares_reached_and_blown_up():
    task = _task()
    blocked = task.trajectory.copy()
    blocked[-1, 6] = 0.07  # stopped 40 mm short
    ref = {"executed": task.trajectory, "blown_up": np.array(False), "substeps": np.array(60)}
    same = _agreement(task, ref, _result(task.trajectory))
    assert same["agrees"] and same["cpu_reached"] and same["max_pose_diff_mm"] == 0.0
    differs = _agreement(task, ref, _result(blocked))
    assert not differs["agrees"] and not differs["gpu_reached"]
    assert abs(differs["gpu_final_error_mm"] - 40.0) < 1e-9 and abs(differs["max_pose_diff_mm"] - 40.0) < 1e-9


def test_table_has_a_column_per_batch_size():
    row = {"n_triangles": 24, "substeps": 60, "cpu_final_error_mm": 0.1, "gpu_final_error_mm": 0.2, "agrees": True,
           "single_rollouts_per_s": 2.0, "batched": {"1": {"rollouts_per_s": 2.5}, "64": {"skipped": "budget"}}}
    text = table({"peg": row}, [1, 64])
    header, _, line = text.splitlines()
    assert header.count("worlds/s") == 2
    assert line == "| peg | 24 | 60 | 0.10 | 0.20 | True | 2.00 | 2.5 | skip |"


def test_cuda_graph_flag_changes_nothing_on_cpu():
    from assemblybench.sim.rollout import rollout_batch

    task = _task(T=3)
    config = SimConfig(device="cpu", substeps=4, max_substep_motion=10.0)
    with_graph = rollout_batch([task], config, cuda_graph=True)[0]
    without = rollout_batch([task], config, cuda_graph=False)[0]
    np.testing.assert_array_equal(with_graph.executed, without.executed)
    assert with_graph.info["cuda_graph"] is False


def test_settings_parse_into_config_overrides():
    assert parse_setting("exported") == ("exported", {})
    assert parse_setting("sdf:sdf_max_resolution=64,collide_every=1,solver=xpbd") == (
        "sdf", {"sdf_max_resolution": 64, "collide_every": 1, "solver": "xpbd"})
    import pytest

    with pytest.raises(ValueError, match="not key=value"):
        parse_setting("bad:collide_every")


def test_exported_config_travels_with_the_tasks():
    import dataclasses
    import json

    config = SimConfig(collide_every=5, device="cpu")
    arrays = tasks_to_arrays({"s": collision_task(_task(), config)})
    assert config_of(arrays) == SimConfig()  # an export without settings: the defaults
    arrays["sim_config"] = np.array(json.dumps(dataclasses.asdict(config)))
    assert config_of(arrays) == config.with_(device="auto")


def test_meshes_shared_by_tasks_are_stored_once_and_shared_again():
    a, b = collision_task(_task(), SimConfig()), collision_task(_task(T=6), SimConfig())
    arrays = tasks_to_arrays({"a": a, "b": b})
    assert sum(1 for k in arrays if k.startswith("mesh") and k.endswith("_v")) == 2  # box and block, once each
    tasks, _ = tasks_from_arrays(arrays)
    assert tasks["a"].moving_mesh is tasks["b"].moving_mesh
    assert tasks["a"].fixed_meshes[0] is tasks["b"].fixed_meshes[0]
    np.testing.assert_array_equal(tasks["b"].trajectory, b.trajectory)


def test_older_exports_with_meshes_per_task_still_load():
    task = collision_task(_task(), SimConfig())
    old = {"names": np.array(["s"]), "s/n_fixed": np.array(1), "s/fixed0_v": np.asarray(task.fixed_meshes[0].vertices, np.float32),
           "s/fixed0_f": np.asarray(task.fixed_meshes[0].faces, np.int32), "s/fixed_poses": task.fixed_poses,
           "s/moving_v": np.asarray(task.moving_mesh.vertices, np.float32),
           "s/moving_f": np.asarray(task.moving_mesh.faces, np.int32), "s/trajectory": task.trajectory,
           "s/scale": np.array(task.scale)}
    back, refs = tasks_from_arrays(old)
    np.testing.assert_array_equal(back["s"].moving_mesh.faces, task.moving_mesh.faces)
    assert refs["s"] == {}


def test_model_stats_count_models_and_buffer_use():
    from assemblybench.bench.gpu import model_stats

    info = lambda n, peak: {"worlds_in_model": n, "reducer_peak": peak, "reducer_capacity": 100, "peak_contacts": 3}  # noqa: E731
    results = [_result(np.zeros((2, 7))) for _ in range(5)]
    for r, i in zip(results, [info(3, 30)] * 3 + [info(2, 50)] * 2):
        r.info = i
    stats = model_stats(results)
    assert stats["models"] == 2 and stats["largest_model_worlds"] == 3
    assert stats["reducer_peak"] == 50 and stats["reducer_peak_per_world"] == 25 and stats["contacts_dropped"] == 0
