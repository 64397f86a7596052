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
