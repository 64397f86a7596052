"""Guaranteed fault behaviours: bad input that must fail cleanly, never hang, crash or score.

Each test names one fault and what is guaranteed for it, so this module is the list
of what holds. Add new fault guarantees here.

- A predicted step whose motion is beyond a plausible range (an interval moving the
  part more than ``rollout.MAX_INTERVAL_MOTION`` assembly lengths, or poses that
  overflow once scaled) is a failed step with a reason, like a NaN prediction; the
  substep count is capped whatever the trajectory.
- A zero (or non-finite) quaternion is a missing pose in every metric: predicted or
  executed, for a part with or without an identical copy.
- An imported assembly is cached by the contents of its files, and its files are the
  dataset rule's inputs: a mesh repaired in place is imported again.
- An unknown config key is an error at the top level, in ``dataset``, ``bench``,
  ``dataset.imports[]`` and ``dataset.splits`` as in every other section; split
  fractions that do not sum to 1 stop the build (and the workflow's parse) before any
  assembly is planned.
- Every row of the variants table is checked when it is read, the workflow's parse
  included: a non-finite or negative loss weight, a short row, an empty or unsafe name
  (anything but ``[A-Za-z0-9_-]+``) and ``mask_steps`` other than 0 or
  ``features.mask_steps`` are errors naming the row and the column. A table without the
  ``assemblydyno`` row leaves the classical table out of the report; asking for it
  names the missing row.
- An import path that is a file, or holds nothing to import, stops with an error
  naming it; so does an import path none of whose assemblies is accepted, and a
  dataset with no assembly. One bad assembly among several is a rejects row.
- Every interpolation of a name, path or wildcard in a rule's shell command is shell
  quoted (``{x:q}``): a hostile variant name cannot run a command.
- A rollout with a zero quaternion in any frame is a failed rollout (``sim_failed``).
- A simulated part is *seated* only when no point of it ends farther than 1 % of the
  assembly's longest side from home: a plug stopped above its socket, which PA
  counts as correct, is not seated; a failed rollout never is.
- Checkpoints and feature caches are read weights-only: a file holding anything but
  plain tensors and containers is refused (naming the stage to rerun), never
  unpickled; training over such a ``*_last.pt`` starts afresh. A run resumes when
  map_location put the saved RNG state on a GPU. The dataset's per-assembly cache is
  JSON, never pickle (checked in ``test_dataset_build.py``).
- The chat writer warns when the key or diagrams would travel over plain http to
  another host, and asks again only after 429 and 5xx answers.
- Killing Snakemake stops its running jobs and their pool workers within seconds,
  also through the shell that runs a job and outlives Snakemake.
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from assemblybench.metrics.chamfer import missing_poses, relative_pose_chamfer
from assemblybench.metrics.config import MetricsConfig
from assemblybench.metrics.evaluation import GroundTruth, evaluate_assembly
from assemblybench.metrics.final_pose import match_identical_parts, shape_chamfer
from assemblybench.metrics.trajectory import trajectory_chamfers, translation_errors
from assemblybench.sim.config import SimConfig
from assemblybench.sim.rollout import RolloutTask, max_substep_factor, rollout_batch, substeps_for

# ---------------------------------------------------------------- implausible predicted motion

BOX = trimesh.creation.box((0.1, 0.1, 0.1))  # a 0.1 m assembly: scale 10 normalises it


def _moving_to(distance_m: float, T: int = 12) -> np.ndarray:
    traj = np.tile([1.0, 0, 0, 0, 0.2, 0, 0], (T, 1))
    traj[:, 4] += np.linspace(distance_m, 0.0, T)
    return traj


def test_substeps_are_capped_for_any_trajectory():
    cfg = SimConfig(device="cpu")
    verts = BOX.vertices * cfg.unit_length * 10.0
    cap = cfg.substeps * max_substep_factor(cfg)
    assert cap < 100 * cfg.substeps
    for d in (1e3, 1e200):  # 1e3 m asked for 5 million substeps per interval
        with np.errstate(over="ignore", invalid="ignore"):
            traj_sim = _moving_to(d) * np.r_[np.ones(4), np.full(3, cfg.unit_length * 10.0)]
            assert substeps_for(verts, traj_sim, cfg) == cap
    assert substeps_for(verts, _moving_to(0.05) * np.r_[np.ones(4), np.full(3, 100.0)], cfg) == cfg.substeps


def test_implausible_predicted_motion_is_a_failed_step():
    cfg = SimConfig(device="cpu")
    fixed = np.array([[1.0, 0, 0, 0, 0, 0, 0]])
    # 1e3 m and 1e308 m (overflows in simulation units) away on a 0.1 m assembly
    tasks = [RolloutTask([BOX], fixed, BOX, _moving_to(d), 10.0, key=(i,)) for i, d in enumerate([1e3, 1e308])]
    results = rollout_batch(tasks, cfg)  # fails before any Newton model is built: no hang, no crash
    for i, r in enumerate(results):
        assert r.blown_up and "beyond a plausible range" in r.reason
        assert r.executed.shape == (12, 7) and r.key == (i,) and r.substeps == 0
    assert "interval 0 moves the part" in results[0].reason


# ---------------------------------------------------------------- zero quaternions in the metrics

T = 4
RNG = np.random.default_rng(0)
POINTS = RNG.normal(size=(3, 50, 3)) * 0.1  # base, and two identical bolts (one group)
POINTS[2] = POINTS[1]
GROUPS = np.array([0, 1, 1])


def _still(x: float) -> np.ndarray:
    return np.tile([1.0, 0, 0, 0, x, 0, 0], (T, 1))


def _truth() -> GroundTruth:
    trajs = np.stack([_still(0.0), _still(0.3), _still(-0.3)])
    return GroundTruth("a", 1.0, ["base", "bolt1", "bolt2"], GROUPS, ["stationary"] * 3, POINTS, trajs)


def _zero_quat(traj: np.ndarray, part: int) -> np.ndarray:
    out = traj.copy()
    out[part, :, :4] = 0.0
    return out


def test_zero_and_non_finite_quaternions_are_missing_poses():
    poses = np.array([[1.0, 0, 0, 0, 0, 0, 0], [0.0, 0, 0, 0, 0, 0, 0], [np.inf, 0, 0, 0, 0, 0, 0], [1.0, 0, 0, 0, np.nan, 0, 0]])
    assert missing_poses(poses).tolist() == [False, True, True, True]
    np.testing.assert_array_equal(relative_pose_chamfer(POINTS[0], poses, poses[:1].repeat(4, 0))[1:], np.inf)


@pytest.mark.parametrize("part", [0, 1])  # the base has no identical copy, bolt1 has one
def test_a_zero_quaternion_is_scored_like_a_nan_pose(part):
    gt = _truth()
    zero = _zero_quat(gt.trajectories, part)
    nan = gt.trajectories.copy()
    nan[part] = np.nan
    cfg = MetricsConfig()
    with np.errstate(divide="ignore", invalid="ignore"):
        r_zero = evaluate_assembly(gt, zero, None, cfg, executed=zero, executed_failed=np.zeros(3, bool))
    r_nan = evaluate_assembly(gt, nan, None, cfg, executed=nan, executed_failed=np.zeros(3, bool))
    assert np.isfinite(r_zero.scd) and r_zero.scd == pytest.approx(r_nan.scd)
    assert np.isinf(r_zero.part_cd[part]) and np.isinf(r_zero.acd[part]) and np.isinf(r_zero.fcd[part])
    others = [i for i in range(3) if i != part]
    np.testing.assert_allclose(r_zero.part_cd[others], r_nan.part_cd[others])
    assert np.isnan(r_zero.trans_err_pred[part]).all() and np.isnan(r_zero.trans_err_sim[part]).all()


def test_metric_functions_take_zero_quaternions_directly():
    gt = _truth()
    zero = _zero_quat(gt.trajectories, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        assert np.isfinite(shape_chamfer(POINTS, zero[:, -1], gt.trajectories[:, -1]))
        cd, _ = match_identical_parts(POINTS, zero[:, -1], gt.trajectories[:, -1], GROUPS)
        assert np.isinf(cd[2])
        C = trajectory_chamfers(POINTS, zero, gt.trajectories)
    assert np.isinf(C[2]).all() and np.isfinite(C[:2]).all()
    assert np.isnan(translation_errors(zero, gt.trajectories)[2]).all()


# ---------------------------------------------------------------- stale imports (content-keyed cache)

REPO = Path(__file__).resolve().parents[1]


def test_repairing_an_imported_mesh_in_place_rebuilds_it(tmp_path, monkeypatch, real_assemblies):
    from assemblybench.config import import_files
    from assemblybench.io import build

    folder = tmp_path / "imports" / "automate_00007"
    shutil.copytree(real_assemblies / "automate_00007", folder)
    source = build.Source(assembly_id="real_automate_00007", seed=0, path=str(folder))
    calls = []
    monkeypatch.setattr(build, "build_one", lambda src, *a: calls.append(src) or {"rejects": [], "n": len(calls)})
    out = tmp_path / "out"
    (out / "cache" / "d").mkdir(parents=True)
    args = (source, build.DatasetConfig(), None, None, out, "d")
    assert build._cached_build(args)["n"] == 1 and build._cached_build(args)["n"] == 1  # cached
    key = build.source_key(source)
    plug = folder / "asset_plug.obj"
    plug.write_bytes(plug.read_bytes() + b"\n# repaired\n")  # same name, new contents
    assert build.source_key(source) != key
    assert build._cached_build(args)["n"] == 2  # imported again
    # and the workflow's dataset rule depends on the file
    assert str(plug) in import_files([{"path": str(folder.parent)}])


# ---------------------------------------------------------------- bad config, found at start

@pytest.mark.parametrize("config,key", [
    ({"sedd": 1}, "sedd"),
    ({"dataset": {"n_assembly": 3}}, "n_assembly"),
    ({"bench": {"render_size": [64]}}, "render_size"),
    ({"dataset": {"imports": [{"path": "x", "lenght_unit": 0.001}]}}, "lenght_unit"),
    ({"dataset": {"splits": {"train": 0.8, "val": 0.1, "test": 0.1, "tset": 0.0}}}, "tset"),
])
def test_an_unknown_key_anywhere_is_an_error_naming_it(config, key):
    import json

    from assemblybench.config import ConfigError, load_config

    with pytest.raises(ConfigError, match=re.escape(repr(key))):
        load_config(json.dumps(config))


def test_split_fractions_not_summing_to_one_stop_before_any_assembly_is_planned(tmp_path, monkeypatch):
    from assemblybench.config import ConfigError
    from assemblybench.io import build

    monkeypatch.setattr(build, "build_one", lambda *a: pytest.fail("an assembly was built"))
    cfg = build.DatasetConfig(n_assemblies=2, splits={"train": 0.8, "val": 0.1, "test": 0.2}, workers=1)
    with pytest.raises(ConfigError, match=r"dataset.splits: .* sum to 1.1"):
        build.build_dataset(cfg, None, None, seed=0, out_dir=tmp_path)


HEADER = "name\tmodel\tlambda_p\tlambda_r\tmask_steps\tdescription"
GOOD = "assemblydyno\tassemblydyno\t20\t20\t0\tfull"


@pytest.mark.parametrize("row,column,message", [
    ("bad\tassemblydyno\tnan\t20\t0\tx", "lambda_p", "finite"),
    ("bad\tassemblydyno\t20\tinf\t0\tx", "lambda_r", "finite"),
    ("bad\tassemblydyno\t-1\t20\t0\tx", "lambda_p", "negative"),
    ("bad\tassemblydyno\t20\t20\t3\tx", "mask_steps", "features.mask_steps = 2"),
    ("bad\tassemblydyno\t20\t20\t-1\tx", "mask_steps", "negative"),
    ("\tassemblydyno\t20\t20\t0\tx", "name", "not a valid variant name"),
    ("z&touch PWNED&x\tassemblydyno\t20\t20\t0\tx", "name", "not a valid variant name"),
    ("bad\tassemblydyno\t20", None, "3 tab-separated cells, the header has 6"),
])
def test_every_variant_row_is_checked_when_the_table_is_read(tmp_path, row, column, message):
    from assemblybench.models.config import VariantTableError, load_variant, load_variants

    path = tmp_path / "variants.tsv"
    path.write_text("\n".join([HEADER, GOOD, row]) + "\n")
    where = re.escape(f"{path}: row 3")
    with pytest.raises(VariantTableError, match=where + (rf".*column {column}: " if column else ": ") + ".*" + re.escape(message)):
        load_variants(path, mask_steps=2)
    with pytest.raises(VariantTableError, match=where):  # reading one good row checks the whole table
        load_variant(path, "assemblydyno", mask_steps=2)


def _dry_run(tmp_path: Path, config: str, *targets: str) -> subprocess.CompletedProcess:
    cfg = tmp_path / "config.yaml"
    cfg.write_text(config)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    work = tmp_path / "work"
    work.mkdir(exist_ok=True)
    return subprocess.run([sys.executable, "-m", "snakemake", "-n", *targets, "--cores", "1", "-s", str(REPO / "Snakefile"),
                           "--directory", str(work), "--configfile", str(cfg)],
                          cwd=work, env=env, capture_output=True, text=True, timeout=300)


def _variants_without(tmp_path: Path, drop: str = "", rename: dict | None = None) -> Path:
    lines = (REPO / "config" / "variants_test.tsv").read_text().splitlines()
    rows = [line for line in lines if not line.startswith(drop + "\t")] if drop else lines
    text = "\n".join(rows) + "\n"
    for old, new in (rename or {}).items():
        text = text.replace(f"\n{old}\t", f"\n{new}\t")
    path = tmp_path / "variants.tsv"
    path.write_text(text)
    return path


def test_a_hostile_variant_name_is_refused_when_the_workflow_parses(tmp_path):
    variants = _variants_without(tmp_path, rename={"wo_text": "z&touch PWNED&x"})
    done = _dry_run(tmp_path, f"variants: {variants}\n")
    out = done.stdout + done.stderr
    assert done.returncode != 0
    assert "row 3 (variant 'z&touch PWNED&x'), column name: " in out and "not a valid variant name" in out
    assert not (tmp_path / "work" / "PWNED").exists()


def test_bad_splits_fail_when_the_workflow_parses(tmp_path):
    done = _dry_run(tmp_path, "dataset:\n  splits: {train: 0.8, val: 0.1, test: 0.2}\n")
    assert done.returncode != 0 and "sum to 1.1; they must be >= 0 and sum to 1" in done.stdout + done.stderr


def test_a_variants_table_without_assemblydyno_names_the_missing_row(tmp_path):
    variants = _variants_without(tmp_path, drop="assemblydyno")
    done = _dry_run(tmp_path, f"variants: {variants}\n")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "rule report_page:" in done.stdout and "rule classical_planning:" not in done.stdout  # reported as not run
    done = _dry_run(tmp_path, f"variants: {variants}\n", "classical_planning")
    assert done.returncode != 0
    assert "the variant 'assemblydyno', which" in done.stdout + done.stderr and "add that row" in done.stdout + done.stderr


def test_the_diagnosis_target_plans_its_cases_and_names_an_unknown_variant(tmp_path):
    done = _dry_run(tmp_path, "{}\n", "diagnosis")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    # three models and two oracles, each with its starts as predicted and backed out
    assert done.stdout.count("rule diagnosis_simulate:") == 20 and done.stdout.count("rule diagnosis_oracle:") == 2
    assert done.stdout.count("rule diagnosis_oracle_offset:") == 10  # the precision curve's displaced true poses, two motions
    assert "rule train_variant:" in done.stdout  # from a fresh folder it builds what the predictions need
    done = _dry_run(tmp_path, "diagnosis:\n  variants: [assemblydyno, not_a_variant]\n", "diagnosis")
    assert done.returncode != 0
    assert "config diagnosis.variants: ['not_a_variant'] are not learned variants" in done.stdout + done.stderr


# ---------------------------------------------------------------- bad import paths, nothing usable

def test_an_import_path_that_is_a_file_is_an_error_naming_it(tmp_path, real_assemblies):
    from assemblybench.config import ConfigError
    from assemblybench.io.build import DatasetConfig, list_sources

    obj = real_assemblies / "automate_00007" / "asset_plug.obj"
    with pytest.raises(ConfigError, match=re.escape(f"dataset.imports[0].path: {obj} is a file, not a folder")):
        list_sources(DatasetConfig(n_assemblies=0, imports=[{"path": str(obj)}]), seed=0)


def test_an_import_with_nothing_usable_stops_the_build(tmp_path, real_assemblies):
    from assemblybench.io.build import DatasetConfig, DatasetInputError, build_dataset
    from assemblybench.planning import PlannerConfig, TrajectoryConfig

    root = tmp_path / "imports"
    shutil.copytree(real_assemblies / "ikea_desk_alex", root / "ikea_desk_alex")  # open meshes: rejected
    (root / "empty").mkdir()  # an assembly folder without files
    cfg = DatasetConfig(n_assemblies=0, imports=[{"path": str(root)}], workers=1)
    with pytest.raises(DatasetInputError, match=r"dataset.imports\[0\].path: .* none of its 2 assemblies is usable") as err:
        build_dataset(cfg, PlannerConfig(), TrajectoryConfig(), seed=0, out_dir=tmp_path / "out")
    assert "real_empty: " in str(err.value) and "no .obj files" in str(err.value)
    assert "real_ikea_desk_alex/" in str(err.value) and "remove the entry" in str(err.value)


# ---------------------------------------------------------------- shell quoting of every rule

# fields that may stay unquoted: the thread count and the launcher prefix, built from integers
UNQUOTED_OK = {"threads", "TRAIN_LAUNCH"}


def test_every_shell_interpolation_is_quoted():
    field = re.compile(r"\{([^{}:]+)(?::([^{}]*))?\}")
    unquoted = []
    for path in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        for rule in path.read_text().split("\nrule ")[1:]:
            name, body = rule.split(":", 1)
            if "shell:" not in body:
                continue
            shell = body.split("shell:", 1)[1].split("\n\n", 1)[0]
            for m in field.finditer(shell):
                if m.group(1) not in UNQUOTED_OK and not (m.group(2) or "").endswith("q"):
                    unquoted.append(f"{path.name}:{name}:{m.group(0)}")
    assert not unquoted, f"unquoted shell interpolations: {unquoted}"


# ---------------------------------------------------------------- a seated part, not just a close one

def _box_corners(x: float, y: float, z: float) -> np.ndarray:
    return np.array([[sx * x / 2, sy * y / 2, sz * z / 2] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def _plug_in_socket(plug_final: np.ndarray) -> tuple[GroundTruth, np.ndarray]:
    """A 0.1 m socket (8 corner points) and a 20 x 20 x 40 mm plug; the plug's rollout ends at `plug_final`."""
    points = np.stack([_box_corners(0.1, 0.1, 0.05)[:8], _box_corners(0.02, 0.02, 0.04)])
    home = np.array([1.0, 0, 0, 0, 0, 0, 0])
    trajs = np.stack([np.tile(home, (T, 1)), np.tile(home, (T, 1))])
    gt = GroundTruth("plug", 10.0, ["socket", "plug"], np.array([0, 1]), ["stationary", "insertion"], points, trajs)
    executed = trajs.copy()
    executed[1, -1] = plug_final
    return gt, executed


@pytest.mark.parametrize("plug_final,seated", [
    ([1.0, 0, 0, 0, 0, 0, 0.003], False),  # stopped 3 mm (3 % of the assembly) above home: PA still counts it
    ([1.0, 0, 0, 0, 0, 0, 0.0005], True),  # 0.5 mm short: within 1 % of the 0.1 m assembly
    ([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4), 0, 0, 0], True),  # fully in, turned 90 deg about its own axis
])
def test_a_plug_stopped_above_its_socket_is_not_seated(plug_final, seated):
    from assemblybench.metrics.evaluation import metric_rows

    gt, executed = _plug_in_socket(np.array(plug_final))
    cfg = MetricsConfig()
    r = evaluate_assembly(gt, gt.trajectories, None, cfg, executed=executed, executed_failed=np.zeros(2, bool))
    # by hand, in normalised units (x 10): 3 mm up is 0.03, every corner 0.03 from its true place, so the
    # seat distance is 0.03 > 0.01 and the squared chamfer 0.03^2 + 0.03^2 = 0.0018 <= 0.01 (PA counts it)
    dz = 10 * plug_final[6]
    assert r.seat_dist[0] == 0 and r.seat_dist[1] == pytest.approx(dz, abs=1e-12)
    assert r.fcd[1] == pytest.approx(2 * dz**2, abs=1e-12) and r.fcd[1] <= cfg.pa_threshold
    assert r.sim_seated.tolist() == [True, seated]
    agg = metric_rows([r], cfg, "v", "gt_order")
    agg = dict(zip(agg[agg.assembly_id.isna() & agg.category.isna() & agg.step.isna() & agg.k.isna()].metric,
                   agg[agg.assembly_id.isna() & agg.category.isna() & agg.step.isna() & agg.k.isna()].value))
    assert agg["sim_pa"] == 1.0 and agg["sim_sr"] == 1.0
    assert agg["seated_pa"] == (1.0 if seated else 0.5) and agg["seated_sr"] == (1.0 if seated else 0.0)
    # quartiles of the two parts' seat distances (0 and dz), linear interpolation
    assert agg["seat_dist_q50"] == pytest.approx(dz / 2) and agg["seat_dist_q75"] == pytest.approx(0.75 * dz)


def test_a_failed_rollout_is_never_seated():
    gt, executed = _plug_in_socket(np.array([1.0, 0, 0, 0, 0, 0, 0]))
    r = evaluate_assembly(gt, gt.trajectories, None, MetricsConfig(), executed=executed,
                          executed_failed=np.array([False, True]))  # blown up, though it ended home
    assert r.seat_dist[1] == 0 and r.sim_seated.tolist() == [True, False] and np.isinf(r.sim_seat_dist[1])


def test_a_zero_quaternion_in_a_rollout_flags_it_failed():
    gt = _truth()
    executed = gt.trajectories.copy()
    executed[0, 1, :4] = 0.0  # one frame of the base's rollout, not its last; the rollout was not flagged
    with np.errstate(divide="ignore", invalid="ignore"):
        r = evaluate_assembly(gt, gt.trajectories, None, MetricsConfig(), executed=executed,
                              executed_failed=np.zeros(3, bool))
    assert r.sim_failed.tolist() == [True, False, False]
    assert np.isinf(r.acd[0]) and np.isinf(r.seat_dist[0]) and not r.sim_seated[0]


# ---------------------------------------------------------------- files under results/ never run code

class _RunsCode:
    """Unpickling this touches a file: what a hostile checkpoint could do instead."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def test_a_checkpoint_or_feature_cache_that_holds_code_is_refused_unrun(tmp_path):
    import torch

    from assemblybench.features.cache import cache_path, load_cached
    from assemblybench.models.checkpoint import load_model

    marker = tmp_path / "ran"
    torch.save({"spec": _RunsCode(marker), "model_state": {}}, tmp_path / "order.pt")
    with pytest.raises(ValueError, match="not a plain-tensor checkpoint.*rerun the train stage"):
        load_model(tmp_path / "order.pt")
    path = cache_path(tmp_path / "features", "a")
    path.parent.mkdir(parents=True)
    torch.save({"image": _RunsCode(marker)}, path)
    with pytest.raises(ValueError, match="not a plain-tensor feature cache.*rerun the features stage"):
        load_cached(tmp_path / "features", "a")
    # an older cache's numpy frame is refused the same way (the features stage encodes it afresh)
    torch.save({"manual_frame": np.zeros(4)}, path)
    with pytest.raises(ValueError, match="rerun the features stage"):
        load_cached(tmp_path / "features", "a")
    assert not marker.exists()


def test_training_over_a_last_checkpoint_that_holds_code_starts_afresh(tmp_path):
    import torch

    from assemblybench.models.config import Variant
    from assemblybench.training.loop import fit
    from test_models_training import MODEL, config, synthetic

    marker = tmp_path / "ran"
    (tmp_path / "m").mkdir()
    torch.save({"spec": _RunsCode(marker), "epoch": 0}, tmp_path / "m" / "trajectory_last.pt")
    train = [synthetic(i, 3) for i in range(3)]
    fit("trajectory", Variant("tiny"), MODEL, config(epochs=1), train, [], tmp_path / "m")
    assert not marker.exists()
    assert torch.load(tmp_path / "m" / "trajectory_last.pt", weights_only=True)["epoch"] == 0


class _OnAnotherDevice:
    """Stands in for the RNG state that map_location put on a GPU: torch.set_rng_state refuses it."""

    def __init__(self, state):
        self.state = state

    def cpu(self):
        return self.state


def test_a_run_resumes_from_a_checkpoint_mapped_to_another_device(tmp_path, monkeypatch, caplog):
    import logging

    import torch

    import assemblybench.training.loop as loop
    from assemblybench.models.config import Variant
    from test_models_training import MODEL, config, synthetic

    with pytest.raises(TypeError):
        torch.set_rng_state(_OnAnotherDevice(torch.get_rng_state()))  # what the resume used to do
    train = [synthetic(i, 3) for i in range(3)]
    loop.fit("trajectory", Variant("tiny"), MODEL, config(epochs=1), train, [], tmp_path)
    real = loop.load_checkpoint

    def mapped(path, map_location="cpu", stage="train"):
        ckpt = real(path, map_location)
        return {**ckpt, "rng": _OnAnotherDevice(ckpt["rng"])}

    monkeypatch.setattr(loop, "load_checkpoint", mapped)
    with caplog.at_level(logging.INFO, logger=loop.__name__):
        loop.fit("trajectory", Variant("tiny"), MODEL, config(epochs=2), train, [], tmp_path)
    assert "resuming after epoch 0" in caplog.text


@pytest.mark.skipif(not __import__("torch").cuda.is_available(), reason="needs a CUDA device")
def test_a_cuda_run_resumes(tmp_path):
    import torch

    from assemblybench.models.config import Variant
    from assemblybench.training.loop import fit
    from test_models_training import MODEL, config, synthetic

    train = [synthetic(i, 3) for i in range(3)]
    fit("trajectory", Variant("tiny"), MODEL, config(epochs=1, device="cuda"), train, [], tmp_path)
    fit("trajectory", Variant("tiny"), MODEL, config(epochs=2, device="cuda"), train, [], tmp_path)  # resumes
    assert torch.load(tmp_path / "trajectory_last.pt", weights_only=True)["epoch"] == 1


# ---------------------------------------------------------------- the LLM writer: plain http, retries

class _Status:
    """A loopback chat server answering each request with the next status code (200 answers a name)."""

    def __init__(self, codes):
        import json
        import threading
        from http.server import BaseHTTPRequestHandler, HTTPServer

        self.codes, self.seen = list(codes), []
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self):
                self.rfile.read(int(self.headers["Content-Length"]))
                code = outer.codes.pop(0)
                outer.seen.append(code)
                body = json.dumps({"choices": [{"message": {"content": '{"name": "Pin"}'}}]} if code == 200
                                  else {"error": {"message": f"status {code}"}}).encode()
                self.send_response(code)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):
                pass

        self.server = HTTPServer(("127.0.0.1", 0), Handler)
        threading.Thread(target=self.server.serve_forever, daemon=True).start()
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/v1"

    def close(self):
        self.server.shutdown()
        self.server.server_close()


@pytest.mark.parametrize("codes,answered", [
    ([429, 503, 200], True),  # rate limit and server error: asked again
    ([401, 200], False),  # a bad key: asking again cannot help, stop at once
    ([404, 200], False),
])
def test_the_chat_writer_retries_only_rate_limits_and_server_errors(codes, answered, monkeypatch):
    from assemblybench.manuals import writers

    monkeypatch.setattr(writers.time, "sleep", lambda s: None)
    server = _Status(codes)
    try:
        writer = writers.ChatCompletionsWriter(writers.ChatConfig(base_url=server.url, max_retries=2))
        if answered:
            assert "Pin" in writer.chat("name it", [])
            assert server.seen == codes
        else:
            with pytest.raises(RuntimeError, match=f"refused: HTTP {codes[0]}"):
                writer.chat("name it", [])
            assert server.seen == codes[:1]
    finally:
        server.close()


def test_the_chat_writer_warns_when_the_key_would_travel_over_plain_http(monkeypatch, caplog):
    import logging

    from assemblybench.manuals import writers

    monkeypatch.setenv("OPENAI_API_KEY", "secret")
    with caplog.at_level(logging.WARNING, logger=writers.__name__):
        writers.ChatCompletionsWriter(writers.ChatConfig(base_url="http://llm.example.org/v1"))
        assert "plain http" in caplog.text and "API key" in caplog.text and "secret" not in caplog.text
        caplog.clear()
        # https, or a server on this machine (nothing leaves the host): no warning
        for url in ("https://llm.example.org/v1", "http://127.0.0.1:8000/v1", "http://localhost:8000/v1", "http://[::1]:8000/v1"):
            writers.ChatCompletionsWriter(writers.ChatConfig(base_url=url))
        assert caplog.text == ""


# ---------------------------------------------------------------- a killed workflow leaves no job running

_JOB = """
import multiprocessing, os, time
from assemblybench.cli import die_with_parent
die_with_parent(0.2)
worker = multiprocessing.get_context("spawn").Process(target=time.sleep, args=(120,))
worker.start()
print(os.getpid(), worker.pid, flush=True)
time.sleep(120)
"""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("through_a_shell", [False, True])
def test_killing_the_workflow_stops_its_jobs_and_their_workers(tmp_path, through_a_shell):
    """A job (and its spawned pool worker) stops within seconds of a SIGKILL to Snakemake, also where
    the job's parent is the shell Snakemake started, which outlives it."""
    import signal
    import subprocess
    import sys
    import time

    (tmp_path / "job.py").write_text(_JOB)
    job = [sys.executable, str(tmp_path / "job.py")]
    command = ["bash", "-c", f"{' '.join(job)}; sleep 120"] if through_a_shell else job
    # a process called snakemake that starts the job and would outlive it
    (tmp_path / "snakemake").write_text(f"import subprocess, time\nsubprocess.Popen({command!r})\ntime.sleep(120)\n")
    top = subprocess.Popen([sys.executable, str(tmp_path / "snakemake")], stdout=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        job_pid, worker_pid = map(int, top.stdout.readline().split())
        assert _alive(job_pid) and _alive(worker_pid)
        top.send_signal(signal.SIGKILL)
        top.wait()
        deadline = time.monotonic() + 10
        while (_alive(job_pid) or _alive(worker_pid)) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(job_pid) and not _alive(worker_pid)
    finally:
        for pid in (locals().get("job_pid"), locals().get("worker_pid")):
            if pid and _alive(pid):
                os.kill(pid, signal.SIGKILL)
