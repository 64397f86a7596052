"""Every Parquet table of the workflow, with its explicit pyarrow schema.

One row per fact, long format. Poses are quaternion (w, x, y, z) + translation in
metres, world frame; a pose maps a part's canonical frame (see
``geometry.frames``) to the world. ``write_table`` refuses a frame whose columns
or types do not match, so a stage cannot silently change a contract.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

POSE_FIELDS = [
    pa.field("qw", pa.float64(), nullable=False),
    pa.field("qx", pa.float64(), nullable=False),
    pa.field("qy", pa.float64(), nullable=False),
    pa.field("qz", pa.float64(), nullable=False),
    pa.field("tx", pa.float64(), nullable=False),
    pa.field("ty", pa.float64(), nullable=False),
    pa.field("tz", pa.float64(), nullable=False),
]
POSE_COLUMNS = [f.name for f in POSE_FIELDS]

ASSEMBLIES = pa.schema(
    [
        pa.field("assembly_id", pa.string(), nullable=False),
        # "synthetic" or the importer's name ("ata", "asap", "automate")
        pa.field("source", pa.string(), nullable=False),
        # generator family, or the folder name for imported assemblies
        pa.field("family", pa.string(), nullable=False),
        pa.field("n_parts", pa.int32(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("seed", pa.int64(), nullable=False),
        # multiply metres by `scale` to get the normalised units metrics use
        # (longest side of the assembled bounding box = 1)
        pa.field("scale", pa.float64(), nullable=False),
        pa.field("plan_time_s", pa.float64(), nullable=False),
    ]
)

PARTS = pa.schema(
    [
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("part_id", pa.string(), nullable=False),
        # filled by the manuals stage; the dataset stage writes the kind's default
        pa.field("name", pa.string(), nullable=True),
        # generator part kind ("hex bolt", ...); null for imported parts
        pa.field("kind", pa.string(), nullable=True),
        # parts of one group are identical or near identical (same canonical extents)
        pa.field("group_id", pa.int32(), nullable=False),
        # mesh in the part's canonical frame, relative to the dataset folder
        pa.field("mesh_path", pa.string(), nullable=False),
        pa.field("extent_x", pa.float64(), nullable=False),
        pa.field("extent_y", pa.float64(), nullable=False),
        pa.field("extent_z", pa.float64(), nullable=False),
        pa.field("volume", pa.float64(), nullable=False),
        pa.field("n_points", pa.int32(), nullable=False),
    ]
)

POINTS = pa.schema(
    [
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("part_id", pa.string(), nullable=False),
        # n_points xyz triples in the part's canonical frame, metres
        pa.field("points", pa.list_(pa.list_(pa.float32(), 3)), nullable=False),
    ]
)

TRAJECTORIES = pa.schema(
    [
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("step", pa.int32(), nullable=False),  # assembly order, 0-based
        pa.field("k", pa.int32(), nullable=False),  # 0..T-1; k = T-1 is assembled
        pa.field("part_id", pa.string(), nullable=False),
        *POSE_FIELDS,
    ]
)

STEPS = pa.schema(
    [
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("step", pa.int32(), nullable=False),
        pa.field("part_id", pa.string(), nullable=False),
        # stationary, translational, rotational, insertion, insert+rotate
        pa.field("category", pa.string(), nullable=False),
        pa.field("text", pa.string(), nullable=True),
        pa.field("diagram_path", pa.string(), nullable=True),
        pa.field("segmentation_path", pa.string(), nullable=True),
        # why a step is suspect (part invisible in the chosen camera, ...); null if fine
        pa.field("flag", pa.string(), nullable=True),
    ]
)

REJECTS = pa.schema(
    [
        pa.field("stage", pa.string(), nullable=False),
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("part_id", pa.string(), nullable=True),
        pa.field("path", pa.string(), nullable=True),
        pa.field("reason", pa.string(), nullable=False),
    ]
)

PREDICTIONS = pa.schema(
    [
        pa.field("variant", pa.string(), nullable=False),
        pa.field("setting", pa.string(), nullable=False),  # "standard" or "gt_order"
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("step", pa.int32(), nullable=False),
        pa.field("k", pa.int32(), nullable=False),
        pa.field("part_id", pa.string(), nullable=False),
        *POSE_FIELDS,
    ]
)

ROLLOUTS = pa.schema(
    [
        pa.field("variant", pa.string(), nullable=False),
        pa.field("setting", pa.string(), nullable=False),
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("step", pa.int32(), nullable=False),
        pa.field("k", pa.int32(), nullable=False),
        pa.field("part_id", pa.string(), nullable=False),
        *POSE_FIELDS,
        pa.field("contact", pa.bool_(), nullable=False),
        # NaN or a pose far outside the scene: the step counts as failed
        pa.field("blown_up", pa.bool_(), nullable=False),
    ]
)

METRICS = pa.schema(
    [
        pa.field("variant", pa.string(), nullable=False),
        pa.field("setting", pa.string(), nullable=False),
        pa.field("metric", pa.string(), nullable=False),
        pa.field("value", pa.float64(), nullable=True),
        # aggregate rows leave these null; per-assembly / per-part rows fill them
        pa.field("assembly_id", pa.string(), nullable=True),
        pa.field("part_id", pa.string(), nullable=True),
        pa.field("step", pa.int32(), nullable=True),
        pa.field("k", pa.int32(), nullable=True),
        pa.field("category", pa.string(), nullable=True),
    ]
)


def write_table(frame: pd.DataFrame, path: str | Path, schema: pa.Schema) -> None:
    """Write `frame` as Parquet with exactly `schema`'s columns, in order.

    Raises ValueError naming the missing or extra columns, so a stage that
    drifts from the contract fails where it writes, not where it is read.
    """
    names = schema.names
    missing = [n for n in names if n not in frame.columns]
    extra = [c for c in frame.columns if c not in names]
    if missing or extra:
        raise ValueError(f"{path}: table does not match its schema; missing {missing}, unexpected {extra}")
    table = pa.Table.from_pandas(frame[names], schema=schema, preserve_index=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    pq.write_table(table, tmp)
    tmp.replace(path)  # atomic: a crash never leaves half a table behind


def read_table(path: str | Path, schema: pa.Schema | None = None) -> pd.DataFrame:
    """Read a Parquet table; with `schema`, check that it carries those columns."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: table not found; build it with snakemake first")
    table = pq.read_table(path)
    if schema is not None:
        missing = [n for n in schema.names if n not in table.schema.names]
        if missing:
            raise ValueError(f"{path}: missing columns {missing}; rebuild it with the current code")
    return table.to_pandas()

# written by the features stage: one row per assembly whose frozen features are cached
FEATURES_INDEX = pa.schema(
    [
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("n_steps", pa.int32(), nullable=False),
        # the cache file, relative to the features folder
        pa.field("path", pa.string(), nullable=False),
        pa.field("image_encoder", pa.string(), nullable=False),
        pa.field("text_encoder", pa.string(), nullable=False),
        pa.field("n_tokens", pa.int32(), nullable=False),  # K patches per step
        pa.field("image_dim", pa.int32(), nullable=False),  # C
        pa.field("text_dim", pa.int32(), nullable=False),
        # steps without a diagram or without text in the manual (encoded as absent)
        pa.field("missing_diagrams", pa.int32(), nullable=False),
        pa.field("missing_texts", pa.int32(), nullable=False),
    ]
)

# written by training: one row per epoch of one model
TRAINING_CURVE = pa.schema(
    [
        pa.field("variant", pa.string(), nullable=False),
        pa.field("model", pa.string(), nullable=False),  # "order" or "trajectory"
        pa.field("epoch", pa.int32(), nullable=False),
        pa.field("component", pa.string(), nullable=False),  # "total", "L_P", "L_T", ..., "val_total"
        pa.field("value", pa.float64(), nullable=False),
    ]
)

# written by `assemblybench evaluate-gt-sim`: true parts that fail when their
# true trajectory is executed in the simulator, with the reason
GT_SIM_EXCEPTIONS = pa.schema(
    [
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("step", pa.int32(), nullable=False),
        pa.field("part_id", pa.string(), nullable=False),
        pa.field("category", pa.string(), nullable=False),
        pa.field("acd", pa.float64(), nullable=False),  # normalised units; +inf if no usable rollout
        pa.field("fcd", pa.float64(), nullable=False),
        pa.field("reason", pa.string(), nullable=False),
    ]
)


# ---- written by the manuals stage

PART_NAMES = pa.schema(
    [
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("part_id", pa.string(), nullable=False),
        pa.field("step", pa.int32(), nullable=False),  # assembly order
        # similar parts (bounding-box extents within the tolerance) share a group and its name
        pa.field("group", pa.int32(), nullable=False),
        pa.field("name", pa.string(), nullable=False),
        # "kind" (generator part kind), "shape" (geometric classifier) or "vlm"
        pa.field("source", pa.string(), nullable=False),
    ]
)

CAMERA_RANKING = pa.schema(
    [
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("camera", pa.string(), nullable=False),
        pa.field("azimuth_deg", pa.float64(), nullable=False),
        pa.field("elevation_deg", pa.float64(), nullable=False),
        # S_c = sum over parts of the max-normalised visibility score
        pa.field("score", pa.float64(), nullable=False),
        pa.field("rank", pa.int32(), nullable=False),  # 0 = the manual's camera
    ]
)

# written by `assemblybench evaluate-text-effect`: median per-part chamfer gain of
# the full model over a no-text variant, per log-spaced bin of the no-text chamfer
TEXT_EFFECT = pa.schema(
    [
        pa.field("setting", pa.string(), nullable=False),
        pa.field("variant", pa.string(), nullable=False),  # the full model
        pa.field("ablation", pa.string(), nullable=False),  # the variant without text
        pa.field("bin_lo", pa.float64(), nullable=False),  # normalised chamfer units
        pa.field("bin_hi", pa.float64(), nullable=False),
        pa.field("bin_centre", pa.float64(), nullable=False),
        pa.field("n", pa.int64(), nullable=False),  # parts in the bin
        pa.field("median_diff", pa.float64(), nullable=False),  # median CD_ablation - CD_full
        pa.field("median_rel_diff", pa.float64(), nullable=False),  # median (CD_ablation - CD_full) / CD_ablation
    ]
)


# ---- written by the classical stage (appendix: classical motion planning)

# share of tasks a planner returned any exact path for within each time limit
# (steps for RRT / RRT-Connect, assemblies for our disassembly planner)
CLASSICAL_SUCCESS = pa.schema(
    [
        pa.field("algorithm", pa.string(), nullable=False),  # "RRT", "RRT-Connect", "Ours (disassembly planner)"
        pa.field("time_limit_s", pa.float64(), nullable=False),
        pa.field("success_rate", pa.float64(), nullable=True),  # share in [0, 1]
        pa.field("n", pa.int64(), nullable=False),  # tasks
    ]
)

# one row per (planned step, planner): why a step failed
CLASSICAL_STEPS = pa.schema(
    [
        pa.field("assembly_id", pa.string(), nullable=False),
        pa.field("step", pa.int32(), nullable=False),
        pa.field("part_id", pa.string(), nullable=False),
        pa.field("algorithm", pa.string(), nullable=False),
        pa.field("solved", pa.bool_(), nullable=False),  # exact path within the largest limit
        pa.field("time_s", pa.float64(), nullable=True),  # planner time (the first solution's); null if not run
        pa.field("goal_in_collision", pa.bool_(), nullable=True),  # predicted goal hits a fixed part; null: bad prediction
        pa.field("start_in_collision", pa.bool_(), nullable=True),
        # the dataset's assembled pose among the earlier parts' assembled poses hits (CAD contact)
        pa.field("true_goal_in_collision", pa.bool_(), nullable=True),
        # the predicted start hit a fixed part and was pulled back along its approach until free
        pa.field("start_moved", pa.bool_(), nullable=False),
        pa.field("status", pa.string(), nullable=False),  # OMPL's planner status, or why it was not run
        pa.field("n_checks", pa.int64(), nullable=False),  # state validity checks
    ]
)
